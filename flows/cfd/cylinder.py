"""The wake of a fixed circular cylinder: a pylbm element (interpolated bounce-back), or the
cells inside it under XLB (halfway bounce-back; ``options.solver``).

The cylinder ran stably up to Re 5000 at 20 cells per diameter but sheds periodically (as the
frames need) only up to Re 500 (measured on box [-5, 1.6] x [-2, 2]).
"""

from __future__ import annotations

import time

import numpy as np

from trailtrack.flows.cfd.frames import WakeFrames
from trailtrack.flows.cfd.lattice import Lattice, require_pylbm, symbols
from trailtrack.flows.cfd.options import WakeOptions
from trailtrack.flows.cfd.sampling import run, wake_frames
from trailtrack.flows.cfd.xlb_lattice import XlbLattice

__all__ = ["DEFAULT_OPTIONS", "simulate_cylinder"]

DEFAULT_OPTIONS = WakeOptions(reynolds=200.0, cells_per_length=20)
"""The cylinder's defaults: Re 200 at 20 cells per diameter, the rest :class:`WakeOptions`'."""

RADIUS = 0.5
CENTRE = (0.5, 0.0)
FORCE_BOX = (-0.5, 1.5, -1.0, 1.0)
"""The control volume of the cylinder's force (reference frame): half a diameter around it."""


def _potential_flow(xl: np.ndarray, yl: np.ndarray, kick: float, mach: float):
    """The potential flow past the cylinder with circulation ``kick`` (in U L) at the mirrored
    frame's points ``xl, yl`` (free stream ``+1``): ``rho, ux, uy``, the density from Bernoulli
    (``rho - 1 = p / cs^2``, ``p = (1 - |u|^2) / 2``, ``cs = 1 / mach``); at rest inside."""
    xr, yr = xl + CENTRE[0], yl - CENTRE[1]  # the centre sits at x_l = -0.5
    r2 = np.maximum(xr**2 + yr**2, RADIUS**2)
    a2 = RADIUS**2
    inside = xr**2 + yr**2 < a2
    ux = np.where(inside, 0.0, 1.0 - a2 * (xr**2 - yr**2) / r2**2
                  + kick / (2 * np.pi) * yr / r2)
    uy = np.where(inside, 0.0, -2.0 * a2 * xr * yr / r2**2 - kick / (2 * np.pi) * xr / r2)
    cs2 = 1.0 / mach**2
    rho = 1.0 + 0.5 * (1.0 - (ux**2 + uy**2)) / cs2
    return rho, ux, uy


def _pylbm_lattice(options: WakeOptions, kick: float) -> Lattice:
    """pylbm's lattice: the cylinder a pylbm element (interpolated bounce-back), started from
    the potential flow."""
    pylbm, _ = require_pylbm()
    _, _, RHO, QX, QY, _, _ = symbols()

    def moment(k: int):
        def value(x, y):
            rho, ux, uy = _potential_flow(x, y, kick, options.mach)
            return (rho, rho * ux, rho * uy)[k]
        return value

    return Lattice(options, elements=[pylbm.Circle([-CENTRE[0], CENTRE[1]], RADIUS, label=2)],
                   init={RHO: moment(0), QX: moment(1), QY: moment(2)})


def _xlb_lattice(options: WakeOptions, kick: float) -> XlbLattice:
    """XLB's lattice: the cylinder the cells whose centres lie inside it (halfway
    bounce-back), started from the potential flow."""
    def solid(x, y):
        return (x + CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2 < RADIUS**2

    return XlbLattice(options, solid=solid,
                      init=lambda x, y: _potential_flow(x, y, kick, options.mach))


def simulate_cylinder(options: WakeOptions = DEFAULT_OPTIONS, *, kick: float = 0.5,
                      progress: bool = True) -> WakeFrames:
    """The wake of a circular cylinder (diameter ``L = 1``) at ``options.reynolds``.

    The centre sits at ``(0.5, 0)``, so the rear (downstream) point, the swimmers' goal and the
    ``trailing_edge`` of the metadata, is the origin. The odor is released at
    ``options.odor_rate`` per unit time in a Gaussian patch (width 0.075 L) centred 0.15 L
    behind the rear point, in the recirculation bubble; its diffusivity is ``1 / peclet`` (or
    ``1 / (schmidt * reynolds)`` when ``schmidt`` is given; Pe 1000 by default, see
    :mod:`flows.cfd.lattice` on the far-field odor noise at higher Pe). Shedding is started by
    an initial potential flow with circulation ``kick`` (in U L), which brings the shedding to
    saturation by t = 15; ``options.transient`` (L/U) defaults to that plus about 1.6 times the
    time the street needs to cross the box (it moves at about 0.9 U): ``15 + 1.8 |xmin|``
    (with ``15 + 1.3 |xmin|`` the default frames were periodic to only 3 %, against 0.4 %).
    The frames span ``options.cycles`` shedding periods. ``options.solver`` picks the lattice:
    pylbm's (:mod:`flows.cfd.lattice`) or XLB's (:mod:`flows.cfd.xlb_lattice`, no odor).

    Returns :class:`WakeFrames` (None on the processes but the first under MPI:
    :mod:`flows.cfd.lattice`); ``metadata`` records the measured Strouhal number, Pe, the
    lattice parameters and diagnostics (period measured during sampling, periodicity error,
    wall time).
    """
    t_wall = time.perf_counter()
    reynolds, peclet, periods = options.reynolds, options.odor_peclet, options.cycles
    transient = options.default_transient(15.0, 1.8)
    source_xy = (CENTRE[0] - RADIUS - 0.15, 0.0)
    if options.solver == "xlb":
        lat = _xlb_lattice(options, kick)
    else:
        lat = _pylbm_lattice(options, kick)
        lat.set_source(*source_xy, 0.075, options.odor_rate)
    sampled = run(
        lat, probe_xy=(-3.0, 0.0), force_box=FORCE_BOX, transient=transient,
        frames_per_period=options.frames_per_period, periods=periods, progress=progress,
        dtype=options.dtype, desc=f"cylinder Re {reynolds:g}")
    if sampled is None:  # a process other than the first, under MPI
        return None
    x, y, period, frame_dt, out, diag = sampled
    return wake_frames(x, y, period, frame_dt, out, lat, diag, t_wall, periods=periods,
                       frames_per_period=options.frames_per_period, reynolds=reynolds,
                       peclet=peclet, trailing_edge=[0.0, 0.0], specific={
        "source": "cylinder",
        "geometry": {"diameter": 1.0, "centre": list(CENTRE),
                     "placement": "centre at x = 0.5 so that the rear point is the origin"},
        "strouhal": 1.0 / period,
        **({} if lat.scalar is None else {"odor_source": {
            "kind": "gaussian release", "centre": list(source_xy), "width": 0.075,
            "rate": options.odor_rate}}),
        "kick_circulation": kick,
    })
