"""Two-dimensional wakes from lattice-Boltzmann simulations with ``pylbm``.

Install: ``pip install mpich`` (an MPI for mpi4py), then ``pip install pylbm``; a C compiler
is needed: pylbm's cython generator compiles each configuration (about 9 s here, 20 s when the
other core is busy).

The flow is a D2Q9 multiple-relaxation-time scheme of d'Humieres (weakly compressible
Navier-Stokes, pressure ``p = (rho - 1) lambda^2 / 3`` with ``lambda = sqrt(3) U / Mach`` the
lattice velocity; shear rate from ``nu = 1 / Re``, the energy, fourth-order and flux moments
relaxed as for a bulk viscosity of ``10 nu``). Its moments scale as powers of ``lambda`` and so
do their equilibria: pylbm's demo writes ``rho lambda^2`` for the fourth-order one, which is
right only at ``lambda = 1``; with it the equilibrium had negative diagonal weights, the
cylinder shed at St 0.203 instead of 0.200 and a penalized (moving) body diverged at once.
The odor is a passive scalar carried by a coupled D2Q5 scheme whose equilibrium flux is
``c q`` (``q = rho u`` the momentum, not ``q / rho``: pylbm leaves the density 0 inside its
bodies), diffusivity ``1 / Pe``, even moments relaxed at 1.9.

Peclet number: at 20 cells per L and Mach 0.05 the scalar's flux moments relax at ``2 - 6e-4``
for Pe 1e4, stable (up to Pe 1e5 at least) but with weakly damped lattice modes that carry
noise at the lattice speed ``lambda`` (35 U) across the whole box: on a small box, far-field
odor gradients of 2.6 % (Pe 3000) and 18 % (Pe 1e4) of the wake's. At Pe 1000 the same box
gave 4e-4, and the default box 2e-7 (values ~1e-6 of the peak concentration), so Pe 1000 is
the default; the undershoot near the source is then 5 % of the peak. ``peclet`` (or
``schmidt``) sets it.

Speed: pylbm's Bouzidi conditions copy all the distributions every step (40 % of the step on
a 0.3 M-cell lattice); the subclasses here skip the copy, with bit-identical results. The
default cylinder (box [-24, 8] x [-8, 8] plus sponges, 20 cells per L, Mach 0.05: 720 x 380
cells, 693 steps per L/U, 58 L/U of transient and one period of frames) takes about 280 s on
one core of this project's machine.

Frames and units (SPEC section 1): lengths in the body length ``L`` (cylinder: its diameter),
velocities in the free-stream speed ``U``, times in ``L / U``, pressure in ``rho U^2``. The free
stream runs toward ``-x``; the wake lies at ``x < 0``. pylbm is run in a mirrored frame,
``x_lattice = -x``, with the inflow on its left; the frames are mirrored back (``u -> -u``,
vorticity ``-> -vorticity``) before they are returned.

Boundaries of the lattice box: the stored box is surrounded by sponge layers (inflow, outflow and
both sides) in which the D2Q9 distributions are blended toward the free-stream equilibrium
(``rho = 1``, ``u = U``) at a rate that rises quadratically from 0 at the stored box to its
maximum at the lattice edge. They damp the wake before it reaches the outflow and, above all,
the acoustic modes of the box that the oscillating lift and drag would otherwise ring up (the
swimmers act on the sign of tiny far-field gradients). Beyond the sponges: a velocity inflow
(Bouzidi bounce-back at ``U``), walls moving at ``U`` on both sides (periodic sides slosh under
the oscillating lift) and a Neumann outflow. The scalar has ``c = 0`` at the inflow, zero flux at
walls and bodies and a Neumann outflow.

Time sampling: the shedding period ``T`` is measured from the transverse velocity at a probe on
the wake centreline (zero crossings, with linear interpolation between lattice steps, over the
last periods of the transient). Frames are then taken at exactly ``t_k = k T / n`` (``n``
frames per period) by linear interpolation between the two lattice steps that bracket ``t_k``:
the lattice step is ~1e-3 of a period, so the interpolation error is ~1e-6 of the signal, and
the stored cycle is exactly ``periods * T``. The frame one step past the last (``t = periods T``)
is computed as well, compared with the first and discarded: its difference is the periodicity
error recorded in ``metadata["periodicity_error"]``. A forced source (the foil) uses its
forcing period instead, and the frames start at a whole number of forcing periods.

Moving bodies (the pitching foil): pylbm cannot move its elements, and writing ``sol.m`` does
nothing (the step works on the distributions ``sol.container.F``, whose buffers swap every
step). After each step, inside a box around the foil's reach, the D2Q9 distributions are
blended toward the equilibrium at the rigid-body velocity with a smoothed solid fraction. The
foil's motion (:class:`FoilMotion`) may pitch continuously, in bursts (burst and coast) or
along a course that turns left and right; the frames then span the whole cycle.

Resolution and stability (measured on box [-5, 1.6] x [-2, 2]): the foil needs 50 cells per
chord. At 25 the Re 2000 street did not lock to the forcing (probe period 0.775 for 0.8) and
smeared within three chords; at 40 it locked, with a centreline jet of -1.12 U at x = -2, and
at 50 the jet was -1.19 U (Re 5000: -1.37 at 40, -1.45 at 50, -1.62 after 30 L/U). Re 5000 at
50 cells per chord and Mach 0.05 ran stably for 30 L/U (the upper end of the SPEC's range);
the cylinder ran stably up to Re 5000 at 20 cells per diameter but sheds periodically (as the
frames need) only up to Re 500. At 50 cells per chord a full-box foil wake (1800 x 950 cells,
1732 steps per L/U) costs about 90 s of one core per L/U, about an hour in all.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from trailtrack.core.validation import ParameterError
from trailtrack.flows.gridded import GriddedWake, centreline_wavelength

__all__ = [
    "WakeFrames",
    "far_field_noise",
    "joukowski_section",
    "simulate_cylinder",
    "simulate_foil",
    "street_wavelength",
]


# --------------------------------------------------------------------------------------------
# Result container
# --------------------------------------------------------------------------------------------


@dataclass
class WakeFrames:
    """Gridded, time-periodic frames of a wake in the SPEC frame.

    ``x`` (nx,) and ``y`` (ny,) are lattice cell centres, evenly spaced and increasing; ``t``
    (nt,) the frame times ``0, T/n, ...``, evenly spaced, covering ``cycle = nt * (t[1] - t[0])``
    (a whole number of shedding periods ``period``). The fields are (nt, ny, nx) arrays: velocity
    ``u``, ``v`` (free stream ``(-U, 0)``), pressure ``p`` (relative to the upstream far field),
    signed vorticity ``dv/dx - du/dy`` and odor concentration. Inside the cylinder ``u = v =
    0`` and ``p``, ``odor`` hold the value of the nearest fluid cell; inside the (penalized)
    foil the velocity is the rigid-body velocity. ``metadata`` holds at least ``period``,
    ``cycle``, ``wavelength`` and ``trailing_edge`` (the keys :mod:`flows.gridded` needs).
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    period: float
    u: np.ndarray
    v: np.ndarray
    p: np.ndarray
    vorticity: np.ndarray
    odor: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def cycle(self) -> float:
        """Time the frames span before they repeat (a whole number of periods)."""
        return float(self.t.size * (self.t[1] - self.t[0]))

    @property
    def trailing_edge(self) -> tuple[float, float]:
        edge = self.metadata["trailing_edge"]
        return float(edge[0]), float(edge[1])

    def fields(self) -> dict[str, np.ndarray]:
        return {"u": self.u, "v": self.v, "p": self.p, "vorticity": self.vorticity,
                "odor": self.odor}

    def to_wake(self) -> GriddedWake:
        """The frames as a :class:`flows.gridded.GriddedWake`."""
        meta = dict(self.metadata)
        wavelength = meta.pop("wavelength", None)
        if wavelength is not None and not math.isfinite(wavelength):
            wavelength = None  # let flows.gridded measure it (or refuse)
        return GriddedWake.from_arrays(
            self.x, self.y, self.t, self.u, self.v, p=self.p, vorticity=self.vorticity,
            odor=self.odor, cycle=self.cycle, period=self.period, wavelength=wavelength,
            trailing_edge=self.trailing_edge, metadata=meta)


# --------------------------------------------------------------------------------------------
# Compiled helpers working on pylbm's distributions, stored (nx, ny, nv) in C order
# --------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _relax_toward(f, ii, jj, rate, feq, nq):
    """``f[i, j, :nq] += rate * (feq - f[i, j, :nq])`` at the listed cells."""
    for n in range(ii.size):
        i, j, r = ii[n], jj[n], rate[n]
        for k in range(nq):
            f[i, j, k] += r * (feq[k] - f[i, j, k])


@nb.njit(cache=True)
def _add_scalar(f, ii, jj, amount, weights, k0):
    """Add ``amount[n]`` of scalar at the listed cells, spread on the D2Q5 rest equilibrium."""
    for n in range(ii.size):
        i, j, a = ii[n], jj[n], amount[n]
        for k in range(weights.size):
            f[i, j, k0 + k] += a * weights[k]


@nb.njit(cache=True)
def _feq9(coef, rho, qx, qy, out):
    """D2Q9 equilibrium, a quadratic polynomial in (rho, qx, qy) with coefficients ``coef``
    (6, 9) for ``rho, qx, qy, qx^2, qy^2, qx qy``: the scheme's equilibrium has no 1/rho."""
    for k in range(9):
        out[k] = (coef[0, k] * rho + coef[1, k] * qx + coef[2, k] * qy + coef[3, k] * qx * qx
                  + coef[4, k] * qy * qy + coef[5, k] * qx * qy)


@nb.njit(cache=True)
def _blend_rigid_body(f, xl, yl, i0, i1, j0, j1, halo, dist, d_x0, d_y0, d_h, xp, yp, vx, vy,
                      angle, rate, dx, coef):
    """Penalize a rigid section with its pivot at ``(xp, yp)`` moving at ``(vx, vy)``, turned
    by ``angle`` and turning at ``rate`` (SPEC frame): ``f = (1 - chi) f + chi feq(rho, rho
    u_body)`` with the smoothed solid fraction ``chi = clip(0.5 - d / dx, 0, 1)``, ``d`` the
    signed distance (negative inside) interpolated from the body-frame table ``dist`` (origin
    ``d_x0, d_y0``, spacing ``d_h``). Lattice cells are mirrored: x = -x_l, u = -u_l. Returns
    the solid area (in cells)."""
    ca, sa = math.cos(angle), math.sin(angle)
    nxd, nyd = dist.shape
    feq = np.empty(9)
    area = 0.0
    for i in range(i0, i1):
        x = -xl[i] - xp
        for j in range(j0, j1):
            y = yl[j] - yp
            xb = ca * x + sa * y
            yb = -sa * x + ca * y
            sx = (xb - d_x0) / d_h
            sy = (yb - d_y0) / d_h
            if sx < 0.0 or sy < 0.0 or sx >= nxd - 1 or sy >= nyd - 1:
                continue
            ix = int(sx)
            iy = int(sy)
            wx = sx - ix
            wy = sy - iy
            d = ((1 - wx) * (1 - wy) * dist[ix, iy] + wx * (1 - wy) * dist[ix + 1, iy]
                 + (1 - wx) * wy * dist[ix, iy + 1] + wx * wy * dist[ix + 1, iy + 1])
            chi = 0.5 - d / dx
            if chi <= 0.0:
                continue
            if chi > 1.0:
                chi = 1.0
            area += chi
            ii = i + halo
            jj = j + halo
            rho = 0.0
            for k in range(9):
                rho += f[ii, jj, k]
            # rigid motion: u = v_pivot + rate z x (r - r_pivot); mirrored lattice: u_l = -u
            ub = -(vx - rate * y)
            vb = vy + rate * x
            _feq9(coef, rho, rho * ub, rho * vb, feq)
            for k in range(9):
                f[ii, jj, k] = (1.0 - chi) * f[ii, jj, k] + chi * feq[k]
    return area


@nb.njit(cache=True)
def _moving_source(f, xl, yl, i0, i1, j0, j1, halo, x0, y0, width, amount, weights, k0):
    """Add ``amount`` of scalar (concentration times cell area) in a Gaussian of ``width``
    around the SPEC point ``(x0, y0)``, over the cells ``[i0, i1) x [j0, j1)``."""
    total = 0.0
    for i in range(i0, i1):
        for j in range(j0, j1):
            total += math.exp(-((-xl[i] - x0) ** 2 + (yl[j] - y0) ** 2) / (2 * width**2))
    if total <= 0.0:
        return
    for i in range(i0, i1):
        for j in range(j0, j1):
            g = math.exp(-((-xl[i] - x0) ** 2 + (yl[j] - y0) ** 2) / (2 * width**2))
            a = amount * g / total
            for k in range(weights.size):
                f[i + halo, j + halo, k0 + k] += a * weights[k]


@nb.njit(cache=True)
def _probe(f, i, j, cy):
    rho = 0.0
    qy = 0.0
    for k in range(cy.size):
        rho += f[i, j, k]
        qy += f[i, j, k] * cy[k]
    return qy / rho


# --------------------------------------------------------------------------------------------
# The lattice
# --------------------------------------------------------------------------------------------


def _no_copy_args(method, ff):
    """Arguments of a Bouzidi condition's generated function without pylbm's full copy of the
    distributions (``fcopy``): the condition writes only at solid or halo points and reads only
    at fluid points one or two links away from them, which it never writes, so the copy (about
    40 % of the step on a 0.3 M-cell lattice) changes nothing here (checked bit for bit)."""
    args = {"nx": ff.nspace[0], "ny": ff.nspace[1], "f": ff.array, "fcopy": ff.array,
            "istore": method.istore, "rhs": method.rhs, "dist": method.s,
            "ncond": method.istore.shape[0]}
    for i, iload in enumerate(method.iload):
        args[f"iload{i}"] = iload
    return args


def _bouzidi_classes():
    """pylbm's Bouzidi bounce-back and anti-bounce-back, without the per-step copy."""
    global _BOUZIDI
    if _BOUZIDI is None:
        pylbm, _ = _require_pylbm()

        class BouzidiBounceBack(pylbm.bc.BouzidiBounceBack):
            _get_args = _no_copy_args

        class BouzidiAntiBounceBack(pylbm.bc.BouzidiAntiBounceBack):
            _get_args = _no_copy_args

        _BOUZIDI = (BouzidiBounceBack, BouzidiAntiBounceBack)
    return _BOUZIDI


_BOUZIDI = None


def _require_pylbm():
    try:
        import pylbm
        import sympy
    except ImportError:  # pragma: no cover - depends on the environment
        raise ParameterError(
            "generating wakes needs pylbm: pip install 'trailtrack[cfd]' (and a C compiler)"
        ) from None
    return pylbm, sympy


def _symbols():
    _, sp = _require_pylbm()
    return (*sp.symbols("X, Y"), *sp.symbols("rho, qx, qy, c"),
            sp.symbols("lambda", constants=True))


class _Lattice:
    """A pylbm simulation of the flow and scalar in the mirrored frame, plus sponge layers.

    ``box`` is the stored region ``(xmin, xmax, ymin, ymax)`` in the SPEC frame; ``pad`` the
    sponge thickness ``(inflow, outflow, sides)`` in L, added outside it.
    """

    def __init__(self, *, reynolds, cells_per_length, box, mach, peclet, pad, sponge_rate,
                 elements=(), init=None, scalar_a=0.0, scalar_even=1.9, copy_bc=False):
        pylbm, sp = _require_pylbm()
        if copy_bc:
            bounce, anti_bounce = pylbm.bc.BouzidiBounceBack, pylbm.bc.BouzidiAntiBounceBack
        else:
            bounce, anti_bounce = _bouzidi_classes()
        X, Y, RHO, QX, QY, C, LA = _symbols()
        self.dx = dx = 1.0 / cells_per_length
        self.la = la = math.sqrt(3.0) / mach  # sound speed la / sqrt(3) = U / mach
        self.dt = dx / la
        self.reynolds, self.mach, self.peclet = reynolds, mach, peclet
        nu = 1.0 / reynolds
        kappa = 1.0 / peclet
        sigma_nu = 3.0 * nu / (la * dx)
        s_nu = 1.0 / (0.5 + sigma_nu)
        s_other = 1.0 / (0.5 + 10.0 * sigma_nu)  # energy and fluxes: bulk viscosity 10 nu
        c2 = (4.0 + scalar_a) / 10.0  # D2Q5: sum c_x^2 feq = c2 la^2 C
        lam_j = kappa / (la * dx * c2)  # 1/s_j - 1/2
        s_j = 1.0 / (0.5 + lam_j)
        # even moments of the scalar: the TRT "magic" product 1/4 sends this rate to ~0 at
        # high Pe and went unstable; 1.5-1.9 stayed stable up to Pe 1e5 at 20 cells per L
        s_even = scalar_even
        self.rates = {"flow": [0.0, 0.0, 0.0, s_other, s_other, s_other, s_other, s_nu, s_nu],
                      "scalar": [0.0, s_j, s_j, s_even, s_even]}
        self.nu, self.kappa = nu, kappa

        xmin, xmax, ymin, ymax = box
        for name, length in (("x", xmax - xmin), ("y", ymax - ymin)):
            cells = length * cells_per_length
            if length <= 0 or abs(cells - round(cells)) > 1e-6:
                raise ValueError(f"the box's {name} length ({length:g}) must be a positive "
                                 f"multiple of the cell size 1/{cells_per_length}")
        p_in, p_out, p_side = (round(p * cells_per_length) * dx for p in pad)
        self.box = box
        self.pad = (p_in, p_out, p_side)
        # mirrored frame: x_l = -x; inflow at x_l = -xmax - p_in
        lx = (-xmax - p_in, -xmin + p_out)
        ly = (ymin - p_side, ymax + p_side)

        def bc_free(f, m, x, y):
            m[RHO] = 1.0
            m[QX] = 1.0
            m[QY] = 0.0
            m[C] = 0.0

        def bc_body(f, m, x, y):
            m[RHO] = 1.0
            m[QX] = 0.0
            m[QY] = 0.0
            m[C] = 0.0

        r2 = X**2 + Y**2
        flow_scheme = {
            "velocities": list(range(9)),
            "conserved_moments": [RHO, QX, QY],
            "polynomials": [1, X, Y, 3 * r2 - 4 * LA**2,
                            sp.Rational(1, 2) * (9 * r2**2 - 21 * r2 * LA**2 + 8 * LA**4),
                            3 * X * r2 - 5 * X * LA**2, 3 * Y * r2 - 5 * Y * LA**2,
                            X**2 - Y**2, X * Y],
            "relaxation_parameters": self.rates["flow"],
            # the moments scale as powers of lambda, and so do their equilibria (pylbm's
            # demo has rho lambda^2 for the fourth-order one, right only at lambda = 1)
            "equilibrium": [RHO, QX, QY, -2 * RHO * LA**2 + 3 * (QX**2 + QY**2),
                            RHO * LA**4 - 3 * (QX**2 + QY**2) * LA**2,
                            -QX * LA**2, -QY * LA**2, QX**2 - QY**2, QX * QY],
        }
        scalar_scheme = {
            "velocities": list(range(5)),
            "conserved_moments": C,
            "polynomials": [1, X, Y, 5 * r2 - 4 * LA**2, X**2 - Y**2],
            "equilibrium": [C, C * QX, C * QY, scalar_a * C * LA**2, 0],
            "relaxation_parameters": self.rates["scalar"],
        }
        init = init or {RHO: 1.0, QX: 1.0, QY: 0.0}
        config = {
            "box": {"x": list(lx), "y": list(ly), "label": [0, 1, 3, 3]},
            "space_step": dx,
            "scheme_velocity": LA,
            "schemes": [flow_scheme, scalar_scheme],
            "init": {**init, C: 0.0},
            "parameters": {LA: la},
            "boundary_conditions": {
                0: {"method": {0: bounce, 1: anti_bounce}, "value": bc_free},
                1: {"method": {0: pylbm.bc.NeumannX, 1: pylbm.bc.NeumannX}},
                2: {"method": {0: bounce, 1: bounce}, "value": bc_body},
                3: {"method": {0: bounce, 1: bounce}, "value": bc_free},
            },
            "generator": "cython",
        }
        if elements:
            config["elements"] = list(elements)
        t0 = time.perf_counter()
        self.sim = pylbm.Simulation(config)
        self.build_s = time.perf_counter() - t0
        dom = self.sim.domain
        self.xl = np.asarray(dom.x, dtype=np.float64)  # interior cell centres (mirrored frame)
        self.yl = np.asarray(dom.y, dtype=np.float64)
        self.halo = 1
        velocities = self.sim.scheme.stencil.get_all_velocities()
        self.cx = velocities[:9, 0].astype(np.float64) * la
        self.cy = velocities[:9, 1].astype(np.float64) * la
        self.solid = np.asarray(dom.in_or_out[1:-1, 1:-1] == dom.valout)

        # equilibria from the scheme's own matrices
        subs = [(LA, la)]
        inv_m = np.array(self.sim.scheme.invM.subs(subs), dtype=np.float64)
        eq = self.sim.scheme.EQ.subs(subs)
        self._feq = sp.lambdify((RHO, QX, QY, C), inv_m @ sp.Matrix(eq), "numpy")
        self.feq_free = np.asarray(self._feq(1.0, 1.0, 0.0, 0.0), dtype=np.float64).ravel()
        self.scalar_weights = np.asarray(self._feq(0.0, 0.0, 0.0, 1.0),
                                         dtype=np.float64).ravel()[9:]
        self.feq_coef = self._quadratic_feq_coefficients()

        # stored window and sponge
        inside_x = (self.xl >= -xmax - 1e-9) & (self.xl <= -xmin + 1e-9)
        inside_y = (self.yl >= ymin - 1e-9) & (self.yl <= ymax + 1e-9)
        self.ix = np.flatnonzero(inside_x)
        self.iy = np.flatnonzero(inside_y)
        depth_x = np.maximum.reduce([np.zeros_like(self.xl), (-xmax - self.xl) / max(p_in, dx),
                                     (self.xl + xmin) / max(p_out, dx)])
        depth_y = np.maximum.reduce([np.zeros_like(self.yl), (ymin - self.yl) / max(p_side, dx),
                                     (self.yl - ymax) / max(p_side, dx)])
        depth = np.maximum(depth_x[:, None], depth_y[None, :])
        rate = sponge_rate * self.dt * np.clip(depth, 0.0, 1.0) ** 2
        ii, jj = np.nonzero(rate > 0)
        self.sponge_i = (ii + self.halo).astype(np.int64)
        self.sponge_j = (jj + self.halo).astype(np.int64)
        self.sponge_rate = rate[ii, jj].astype(np.float64)
        self.source_i = np.zeros(0, np.int64)
        self.source_j = np.zeros(0, np.int64)
        self.source_amount = np.zeros(0, np.float64)
        self.hooks: list[Callable[[_Lattice], None]] = []

    def _quadratic_feq_coefficients(self) -> np.ndarray:
        """Coefficients of the D2Q9 equilibrium as a polynomial in ``rho, qx, qy, qx^2, qy^2,
        qx qy`` (exact for this scheme, whose equilibrium is quadratic with no 1/rho)."""

        def feq(rho, qx, qy):
            return np.asarray(self._feq(rho, qx, qy, 0.0), dtype=np.float64).ravel()[:9]

        a = feq(1.0, 0.0, 0.0)
        px, mx = feq(0.0, 1.0, 0.0), feq(0.0, -1.0, 0.0)
        py, my = feq(0.0, 0.0, 1.0), feq(0.0, 0.0, -1.0)
        b, d = (px - mx) / 2, (px + mx) / 2
        c, e = (py - my) / 2, (py + my) / 2
        g = feq(0.0, 1.0, 1.0) - b - c - d - e
        coef = np.array([a, b, c, d, e, g])
        rng = np.random.default_rng(0)
        for rho, qx, qy in rng.normal(1.0, 0.3, size=(4, 3)):
            out = np.empty(9)
            _feq9(coef, rho, qx, qy, out)
            if not np.allclose(out, feq(rho, qx, qy), rtol=1e-10, atol=1e-12):
                raise RuntimeError("the D2Q9 equilibrium is not quadratic in (rho, q)")
        return coef

    # --- geometry helpers -------------------------------------------------------------------

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """Array indices (with halo) of the cell nearest the SPEC point ``(x, y)``."""
        i = int(np.argmin(np.abs(self.xl + x)))
        j = int(np.argmin(np.abs(self.yl - y)))
        return i + self.halo, j + self.halo

    def set_source(self, x0: float, y0: float, radius: float, rate: float) -> None:
        """Release ``rate`` units of scalar per unit time in a Gaussian of width ``radius``
        around the SPEC point ``(x0, y0)``, restricted to fluid cells."""
        xx, yy = -self.xl[:, None], self.yl[None, :]
        g = np.exp(-((xx - x0) ** 2 + (yy - y0) ** 2) / (2 * radius**2))
        g[self.solid] = 0.0
        g[g < 1e-3 * g.max()] = 0.0
        ii, jj = np.nonzero(g)
        weight = g[ii, jj] / g[ii, jj].sum()
        self.source_i = (ii + self.halo).astype(np.int64)
        self.source_j = (jj + self.halo).astype(np.int64)
        # concentration added per step: released amount over the cell area dx^2
        self.source_amount = rate * self.dt * weight / self.dx**2

    # --- stepping ----------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.sim.nt * self.dt

    def step(self) -> None:
        self.sim.one_time_step()
        f = self.sim.container.F.array  # buffers swap every step: fetch it again
        if self.sponge_i.size:
            _relax_toward(f, self.sponge_i, self.sponge_j, self.sponge_rate, self.feq_free, 9)
        if self.source_i.size:
            _add_scalar(f, self.source_i, self.source_j, self.source_amount,
                        self.scalar_weights, 9)
        for hook in self.hooks:
            hook(self)

    def probe_v(self, i: int, j: int) -> float:
        """Transverse velocity (SPEC frame) at the array cell ``(i, j)``."""
        return float(_probe(self.sim.container.F.array, i, j, self.cy))

    def fields(self, stride: int = 1) -> dict[str, np.ndarray]:
        """Macroscopic fields on the stored window, SPEC frame, arrays (ny, nx), x increasing,
        every ``stride``-th cell; the vorticity from the full lattice."""
        f = self.sim.container.F.array
        h = self.halo
        sub = f[h + self.ix[0]:h + self.ix[-1] + 1, h + self.iy[0]:h + self.iy[-1] + 1]
        flow = sub[..., :9]
        rho = flow.sum(axis=-1)
        qx = flow @ self.cx
        qy = flow @ self.cy
        c = sub[..., 9:14].sum(axis=-1)
        solid = self.solid[self.ix[0]:self.ix[-1] + 1, self.iy[0]:self.iy[-1] + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            ux = np.where(solid, 0.0, qx / rho)
            uy = np.where(solid, 0.0, qy / rho)
        p = (rho - 1.0) * self.la**2 / 3.0
        # mirror back: x = -x_l (flip the x axis), u = -u_l; arrays (ny, nx)
        out = {"u": -ux[::-1].T, "v": uy[::-1].T, "p": p[::-1].T, "odor": c[::-1].T}
        x, y = self.grid()
        out["vorticity"] = _vorticity(out["u"], out["v"], x, y)
        return {k: np.ascontiguousarray(a[::stride, ::stride]) for k, a in out.items()}

    def grid(self, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
        return -self.xl[self.ix][::-1][::stride].copy(), self.yl[self.iy][::stride].copy()

    def stored_solid(self, stride: int = 1) -> np.ndarray:
        s = self.solid[self.ix[0]:self.ix[-1] + 1, self.iy[0]:self.iy[-1] + 1]
        return np.ascontiguousarray(s[::-1].T[::stride, ::stride])


# --------------------------------------------------------------------------------------------
# Analysis helpers
# --------------------------------------------------------------------------------------------


def _period_from_crossings(times: np.ndarray, signal: np.ndarray, n_last: int = 6):
    """Mean period over the last ``n_last`` upward zero crossings of ``signal - mean``, and
    the relative spread of those periods (a convergence indicator)."""
    s = signal - signal[signal.size // 2:].mean()
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    if up.size < 3:
        return math.nan, math.inf, 0.0
    tc = times[up] - s[up] * (times[up + 1] - times[up]) / (s[up + 1] - s[up])
    periods = np.diff(tc)[-n_last:]
    amplitude = 0.5 * float(np.ptp(signal[up[-2]:]))
    return float(periods.mean()), float(periods.std() / periods.mean()), amplitude


def street_wavelength(x: np.ndarray, y: np.ndarray, signal: np.ndarray, period: float,
                      frame_dt: float, harmonic: int = 1,
                      x_range: tuple[float, float] = (-20.0, -2.0), y_line: float = 0.0):
    """Wavelength and phase speed of a periodic wake signal along ``y = y_line`` in ``x_range``
    (see :func:`flows.gridded.centreline_wavelength`); NaN where the signal is too weak."""
    try:
        wavelength = centreline_wavelength(x, y, signal, frame_dt, period, y_line, harmonic,
                                           x_range)
    except ParameterError:
        return math.nan, math.nan
    return wavelength, wavelength * harmonic / period


def far_field_noise(frames: WakeFrames, far: tuple[float, float, float, float] | None = None,
                    wake: tuple[float, float, float, float] = (-10.0, -1.0, -1.6, 1.6)):
    """RMS of the gradient magnitude of speed, pressure, vorticity and odor in a far-field
    region against the same in the wake region (each ``(xmin, xmax, ymin, ymax)``), over all
    frames. The far field defaults to the two lateral bands ``|y| > 0.75 ymax`` upstream of
    ``x = -4``... i.e. beside the body, where the wake has not spread."""
    x, y = frames.x, frames.y
    speed = np.hypot(frames.u, frames.v)
    quantities = {"speed": speed, "pressure": frames.p, "vorticity": np.abs(frames.vorticity),
                  "odor": frames.odor}

    def region(box):
        return (((x >= box[0]) & (x <= box[1]))[None, :]
                & ((np.abs(y) >= box[2]) & (np.abs(y) <= box[3]))[:, None])

    if far is None:
        far = (-4.0, x.max() - 0.5, 0.75 * y.max(), y.max() - 0.2)
    far_mask = region(far)
    wake_mask = (((x >= wake[0]) & (x <= wake[1]))[None, :]
                 & ((y >= wake[2]) & (y <= wake[3]))[:, None])
    out = {}
    for name, q in quantities.items():
        gy, gx = np.gradient(q, y, x, axis=(1, 2))
        g = np.hypot(gx, gy)
        gt = np.gradient(q, axis=0)  # temporal fluctuation per frame
        out[name] = {
            "far_rms_gradient": float(np.sqrt(np.mean(g[:, far_mask] ** 2))),
            "wake_rms_gradient": float(np.sqrt(np.mean(g[:, wake_mask] ** 2))),
            "far_rms_change_per_frame": float(np.sqrt(np.mean(gt[:, far_mask] ** 2))),
            "wake_rms_change_per_frame": float(np.sqrt(np.mean(gt[:, wake_mask] ** 2))),
        }
        out[name]["ratio"] = out[name]["far_rms_gradient"] / max(
            out[name]["wake_rms_gradient"], 1e-300)
    out["far_region"] = list(far)
    out["wake_region"] = list(wake)
    return out


def _fill_solid(a: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """Replace the values at solid cells by those of the nearest fluid cell (last two axes)."""
    if not solid.any():
        return a
    from scipy.ndimage import distance_transform_edt

    _, (jj, ii) = distance_transform_edt(solid, return_indices=True)
    return a[..., jj, ii]


def _vorticity(u: np.ndarray, v: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Signed vorticity ``dv/dx - du/dy`` by central differences (one-sided at the edges)."""
    return np.gradient(v, x, axis=-1) - np.gradient(u, y, axis=-2)


def _progress(total: float, enabled: bool, desc: str):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="L/U",
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} L/U [{elapsed}<{remaining}]")


def _advance(bar, step: float) -> None:
    """Move ``bar`` on by ``step`` L/U, never past its end (sums of float steps overshoot)."""
    if bar is not None:
        bar.update(min(step, bar.total - bar.n))


# --------------------------------------------------------------------------------------------
# Driver shared by the sources
# --------------------------------------------------------------------------------------------


def _run(lat: _Lattice, *, probe_xy, transient, frames_per_period, periods, progress,
         dtype, desc, forced_period=None, align=None, store_stride=1):
    """Run the transient, measure the period at the probe, then sample the frames (every
    ``store_stride``-th cell).

    With ``forced_period`` (a forced source) the frames use that period, start at a whole
    number of forcing cycles ``align`` (default: one period; so frame time ``t`` is the
    forcing phase) and the measured period is only recorded."""
    t_wall = time.perf_counter()
    pi, pj = lat.cell(*probe_xy)
    n_transient = round(transient / lat.dt)
    times = np.empty(n_transient + 1)
    probe = np.empty(n_transient + 1)
    bar = _progress(transient, progress, desc)
    every = max(1, round(0.5 / lat.dt))
    for n in range(n_transient):
        lat.step()
        times[n] = lat.t
        probe[n] = lat.probe_v(pi, pj)
        if (n + 1) % every == 0:
            _advance(bar, every * lat.dt)
    if not np.isfinite(probe[n_transient - 1]):
        raise FloatingPointError(f"{desc}: the lattice diverged (NaN) during the transient; "
                                 "lower the Reynolds number or refine the grid")
    # the period from the second half of the transient
    half = n_transient // 2
    period, spread, amplitude = _period_from_crossings(times[half:n_transient],
                                                       probe[half:n_transient])
    measured = period
    if forced_period is not None:
        period = forced_period
    if forced_period is None and not (math.isfinite(measured) and spread < 0.05):
        raise RuntimeError(f"{desc}: no steady periodic shedding after {transient} L/U "
                           f"(probe period {period:.4g}, spread {spread:.3g}); lengthen the "
                           "transient")
    if bar is not None:
        bar.close()

    nt = frames_per_period * periods
    frame_dt = period / frames_per_period
    t_start = lat.t
    if forced_period is not None:
        align = align or forced_period
        t_start = math.ceil(lat.t / align - 1e-9) * align
    x, y = lat.grid(store_stride)
    shape = (nt, y.size, x.size)
    out = {k: np.empty(shape, dtype=dtype) for k in ("u", "v", "p", "vorticity", "odor")}
    last = None
    sample_times, sample_probe = [], []
    # the bar counts from now: up to a whole cycle may pass before the first frame is due
    reached = lat.t
    bar = _progress(t_start + nt * frame_dt - reached, progress, f"{desc} frames")
    for k in range(nt + 1):
        target = t_start + k * frame_dt
        while lat.t + lat.dt <= target + 1e-12 * lat.dt:
            lat.step()
            sample_times.append(lat.t)
            sample_probe.append(lat.probe_v(pi, pj))
        a = lat.fields(store_stride)
        t_a = lat.t
        lat.step()
        sample_times.append(lat.t)
        sample_probe.append(lat.probe_v(pi, pj))
        b = lat.fields(store_stride)
        w = (target - t_a) / lat.dt
        frame = {q: (1 - w) * a[q] + w * b[q] for q in a}
        if k < nt:
            for q in out:
                out[q][k] = frame[q]
        else:
            last = frame
        _advance(bar, target - reached)
        reached = target
    if bar is not None:
        bar.close()
    if not np.all(np.isfinite(out["u"])):
        raise FloatingPointError(f"{desc}: the lattice diverged (NaN) while sampling")

    solid = lat.stored_solid(store_stride)
    for q in ("p", "odor"):
        out[q] = _fill_solid(out[q], solid)
    last = {q: _fill_solid(last[q], solid) if q in ("p", "odor") else last[q] for q in last}
    # pressure relative to the upstream far field (time mean over the cycle at x max, |y|<1)
    ref_rows = np.abs(y) <= 1.0
    p_ref = float(out["p"][:, ref_rows, -1].mean())
    out["p"] -= p_ref
    last["p"] = last["p"] - p_ref
    # diagnostics
    all_t = np.concatenate([times[:n_transient], sample_times])
    all_v = np.concatenate([probe[:n_transient], sample_probe])
    tail = all_t >= all_t[-1] - max(4.0 * period, periods * period + 2.0 * period)
    period_sampled, _, _ = _period_from_crossings(all_t[tail], all_v[tail], n_last=3)
    stride = max(1, round(0.05 / lat.dt))
    scale = {q: float(np.sqrt(np.mean((out[q] - out[q].mean(axis=0)) ** 2))) for q in
             ("u", "v", "p", "odor")}
    periodicity = {q: float(np.sqrt(np.mean((last[q] - out[q][0]) ** 2)) / max(scale[q], 1e-300))
                   for q in scale}
    # the same without the (gradient-free) drift of the mean pressure level, and by x band
    dp = last["p"] - out["p"][0]
    periodicity["p_minus_mean"] = float(np.sqrt(np.mean((dp - dp.mean()) ** 2)) / scale["p"])
    bands = {}
    edges = np.linspace(x[0], x[-1], 5)
    for a, b in itertools.pairwise(edges):
        cols = (x >= a) & (x <= b)
        bands[f"{a:.0f}..{b:.0f}"] = {
            q: float(np.sqrt(np.mean((last[q][:, cols] - out[q][0][:, cols]) ** 2))
                     / max(scale[q], 1e-300)) for q in ("u", "v")}
    periodicity["by_x_band"] = bands
    wall = time.perf_counter() - t_wall
    diagnostics = {
        "frames_start_lattice_time": t_start,
        "period_transient_probe": measured,
        "period_spread_transient": spread,
        "period_end_of_run": period_sampled,
        "probe_amplitude_v": amplitude,
        "probe": list(probe_xy),
        "probe_trace": {"t": all_t[::stride].round(4).tolist(),
                        "v": all_v[::stride].round(5).tolist()},
        "periodicity_error": periodicity,
        "p_reference": p_ref,
        "run_wall_time_s": wall,
        "transient": transient,
        "lattice_steps": int(lat.sim.nt),
    }
    return x, y, period, frame_dt, out, diagnostics


def _lattice_metadata(lat: _Lattice) -> dict[str, Any]:
    return {
        "solver": "pylbm",
        "flow_scheme": "D2Q9 MRT (d'Humieres)",
        "scalar_scheme": "D2Q5 MRT, equilibrium flux c q",
        "cells_per_length": round(1.0 / lat.dx),
        "dx": lat.dx,
        "dt": lat.dt,
        "lattice_velocity": lat.la,
        "mach": lat.mach,
        "nu": lat.nu,
        "kappa": lat.kappa,
        "relaxation_rates": lat.rates,
        "sponge": {"thickness_in_out_side": list(lat.pad),
                   "max_rate_per_step": float(lat.sponge_rate.max(initial=0.0))},
        "lattice_box_mirrored": [float(lat.xl[0] - lat.dx / 2), float(lat.xl[-1] + lat.dx / 2),
                                 float(lat.yl[0] - lat.dx / 2), float(lat.yl[-1] + lat.dx / 2)],
        "lattice_cells": [int(lat.xl.size), int(lat.yl.size)],
        "build_time_s": lat.build_s,
        "pressure": "(rho - 1) lambda^2 / 3 minus its upstream mean (p_reference)",
    }


def _frames(x, y, period, frame_dt, out, lat, diag, t_wall, *, periods, frames_per_period,
            reynolds, peclet, trailing_edge, specific) -> WakeFrames:
    """The sampled frames with the metadata every source shares: scales, sampling, the measured
    wavelengths (of v, and of the speed's second harmonic), lattice and diagnostics."""
    wavelength, phase_speed = street_wavelength(x, y, out["v"], period, frame_dt)
    wavelength2, _ = street_wavelength(x, y, np.hypot(out["u"], out["v"]), period, frame_dt,
                                       harmonic=2)
    meta = {
        **specific,
        "reynolds": reynolds,
        "U": 1.0,
        "L": 1.0,
        "peclet": peclet,
        "schmidt": peclet / reynolds,
        "trailing_edge": trailing_edge,
        "period": period,
        "cycle": periods * period,
        "periods": periods,
        "frames_per_period": frames_per_period,
        "wavelength": wavelength,
        "phase_speed": phase_speed,
        "wavelength_second_harmonic_speed": wavelength2,
        **_lattice_metadata(lat),
        **diag,
        "wall_time_s": time.perf_counter() - t_wall,
    }
    t = np.arange(frames_per_period * periods) * frame_dt
    return WakeFrames(x=x, y=y, t=t, period=period, u=out["u"], v=out["v"], p=out["p"],
                      vorticity=out["vorticity"], odor=out["odor"], metadata=meta)


# --------------------------------------------------------------------------------------------
# The cylinder
# --------------------------------------------------------------------------------------------


def simulate_cylinder(reynolds: float = 200.0, cells_per_length: int = 20,
                      box: tuple[float, float, float, float] = (-24.0, 8.0, -8.0, 8.0),
                      mach: float = 0.05, schmidt: float | None = None,
                      transient: float | None = None, frames_per_period: int = 40,
                      periods: int = 1, progress: bool = True, *, peclet: float = 1000.0,
                      sponge: tuple[float, float, float] = (1.0, 3.0, 1.5),
                      sponge_rate: float = 20.0, odor_rate: float = 1.0,
                      kick: float = 0.5, dtype=np.float32) -> WakeFrames:
    """The wake of a circular cylinder (diameter ``L = 1``) at Reynolds number ``reynolds``.

    The centre sits at ``(0.5, 0)``, so the rear (downstream) point, the swimmers' goal and the
    ``trailing_edge`` of the metadata, is the origin. The odor is released at ``odor_rate`` per
    unit time in a Gaussian patch (width 0.075 L) centred 0.15 L behind the rear point, in the
    recirculation bubble; its diffusivity is ``1 / peclet`` (or ``1 / (schmidt * reynolds)``
    when ``schmidt`` is given; Pe 1000 by default, see the module notes on the far-field odor
    noise at higher Pe). Shedding is started by an initial potential flow with circulation
    ``kick`` (in U L), which brings the shedding to saturation by t = 15; ``transient`` (L/U)
    defaults to that plus about 1.6 times the time the street needs to cross the box (it
    moves at about 0.9 U): ``15 + 1.8 |xmin|`` (with ``15 + 1.3 |xmin|`` the default frames
    were periodic to only 3 %, against 0.4 %).

    ``sponge`` is the thickness (inflow, outflow, sides) of the absorbing layers outside ``box``
    and ``sponge_rate`` their maximum relaxation rate per unit time. Returns
    :class:`WakeFrames`; ``metadata`` records the measured Strouhal number, Pe, the lattice
    parameters and diagnostics (period measured during sampling, periodicity error, wall time).
    """
    t_wall = time.perf_counter()
    pylbm, _ = _require_pylbm()
    _, _, RHO, QX, QY, _, _ = _symbols()
    if schmidt is not None:
        peclet = schmidt * reynolds
    if transient is None:
        transient = 15.0 + 1.8 * abs(box[0])
    radius = 0.5
    centre = (0.5, 0.0)
    xc_l = -centre[0]  # mirrored frame

    def potential(x, y, component):
        # potential flow past the cylinder with circulation ``kick`` (mirrored frame, U = +1)
        xr, yr = x - xc_l, y - centre[1]
        r2 = np.maximum(xr**2 + yr**2, radius**2)
        a2 = radius**2
        u = 1.0 - a2 * (xr**2 - yr**2) / r2**2 + kick / (2 * np.pi) * yr / r2
        v = -2.0 * a2 * xr * yr / r2**2 - kick / (2 * np.pi) * xr / r2
        inside = xr**2 + yr**2 < a2
        return np.where(inside, 0.0, u if component == "u" else v)

    # Bernoulli: rho - 1 = p / cs^2, p = (1 - |u|^2) / 2, cs^2 = lambda^2 / 3 = 1 / mach^2
    cs2 = 1.0 / mach**2

    def init_rho(x, y):
        u, v = potential(x, y, "u"), potential(x, y, "v")
        return 1.0 + 0.5 * (1.0 - (u**2 + v**2)) / cs2

    def init_qx(x, y):
        return init_rho(x, y) * potential(x, y, "u")

    def init_qy(x, y):
        return init_rho(x, y) * potential(x, y, "v")

    lat = _Lattice(
        reynolds=reynolds, cells_per_length=cells_per_length, box=box, mach=mach,
        peclet=peclet, pad=sponge, sponge_rate=sponge_rate,
        elements=[pylbm.Circle([xc_l, centre[1]], radius, label=2)],
        init={RHO: init_rho, QX: init_qx, QY: init_qy})
    source_xy = (centre[0] - radius - 0.15, 0.0)
    lat.set_source(*source_xy, 0.075, odor_rate)
    x, y, period, frame_dt, out, diag = _run(
        lat, probe_xy=(-3.0, 0.0), transient=transient, frames_per_period=frames_per_period,
        periods=periods, progress=progress, dtype=dtype,
        desc=f"cylinder Re {reynolds:g}")
    return _frames(x, y, period, frame_dt, out, lat, diag, t_wall, periods=periods,
                   frames_per_period=frames_per_period, reynolds=reynolds, peclet=peclet,
                   trailing_edge=[0.0, 0.0], specific={
        "source": "cylinder",
        "geometry": {"diameter": 1.0, "centre": list(centre),
                     "placement": "centre at x = 0.5 so that the rear point is the origin"},
        "strouhal": 1.0 / period,
        "odor_source": {"kind": "gaussian release", "centre": list(source_xy),
                        "width": 0.075, "rate": odor_rate},
        "kick_circulation": kick,
    })


# --------------------------------------------------------------------------------------------
# The pitching foil
# --------------------------------------------------------------------------------------------


def joukowski_section(thickness: float = 0.12, chord: float = 1.0, pivot: float = 0.25,
                      n: int = 400) -> np.ndarray:
    """A symmetric Joukowski section as a closed polygon (n, 2) in the SPEC frame at zero
    pitch: leading edge at ``x = pivot``, trailing edge (the cusp) at ``x = pivot - chord``,
    maximum thickness ``thickness`` (in units of the chord), pivot at the origin."""

    def shape(eps):
        theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        zeta = -eps + (1.0 + eps) * np.exp(1j * theta)
        z = zeta + 1.0 / zeta
        x_te, x_le = z.real.max(), z.real.min()
        s = (z.real - x_le) / (x_te - x_le)  # 0 at the leading edge, 1 at the trailing edge
        return np.column_stack([pivot - s * chord, z.imag / (x_te - x_le) * chord])

    lo, hi = 1e-4, 0.5
    for _ in range(60):  # bisection on the Joukowski parameter for the thickness
        mid = 0.5 * (lo + hi)
        if 2.0 * shape(mid)[:, 1].max() / chord < thickness:
            lo = mid
        else:
            hi = mid
    return shape(0.5 * (lo + hi))


@dataclass(frozen=True)
class FoilMotion:
    """Rigid kinematics of the foil in the SPEC frame (free stream ``-U e_x``, ``U = 1``).

    Pitch ``alpha(t) = alpha0 sin(2 pi f t)`` about the pivot, ``alpha0 = asin(A / (2 (1 -
    pivot)))`` so that ``amplitude`` is the trailing edge's peak-to-peak excursion ``A``
    (SPEC section 1). A cycle spans ``cycle_periods`` pitching periods ``T = 1 / f``:

    - burst and coast (``duty < 1``): the foil pitches during the first ``duty`` of each cycle
      and is held at ``alpha = 0`` for the rest (``duty * cycle_periods`` must be whole, so the
      angle is continuous);
    - a turning source (``turn > 0``): the source swims through still water at speed ``U_s``
      along a course that swings left and right, ``beta(t) = turn sin(2 pi t / cycle)``, and
      pitches about it (foil angle ``beta + alpha``). Seen from the frame that moves with the
      source's mean velocity, where the water streams at ``U = 1`` toward ``-x``, the pivot
      moves at ``U_s (cos beta - J0(turn), sin beta)`` with ``U_s = 1 / J0(turn)``; its position
      (zero mean over the cycle) has the exact Fourier-Bessel series used here.
    """

    frequency: float = 1.25
    amplitude: float = 0.2
    pivot: float = 0.25
    duty: float = 1.0
    cycle_periods: int = 1
    turn: float = 0.0

    def __post_init__(self) -> None:
        arm = 1.0 - self.pivot
        if not self.frequency > 0:
            raise ParameterError(f"pitching frequency must be positive (got {self.frequency})")
        if not 0.0 <= self.amplitude < 2.0 * arm:
            raise ParameterError(f"amplitude must lie in [0, {2 * arm:g}) (got {self.amplitude})")
        if int(self.cycle_periods) != self.cycle_periods or self.cycle_periods < 1:
            raise ParameterError("cycle_periods must be a whole number >= 1 "
                                 f"(got {self.cycle_periods})")
        if not 0.0 < self.duty <= 1.0:
            raise ParameterError(f"duty cycle must lie in (0, 1] (got {self.duty})")
        burst = self.duty * self.cycle_periods
        if abs(burst - round(burst)) > 1e-9:
            raise ParameterError(f"duty x cycle_periods must be a whole number of pitching "
                                 f"periods (got {self.duty} x {self.cycle_periods})")
        if not 0.0 <= self.turn < 1.0:
            raise ParameterError(f"turn (peak course angle, rad) must lie in [0, 1) "
                                 f"(got {self.turn})")

    @property
    def alpha0(self) -> float:
        return math.asin(self.amplitude / (2.0 * (1.0 - self.pivot)))

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    @property
    def cycle(self) -> float:
        return self.cycle_periods * self.period

    @property
    def source_speed(self) -> float:
        """``U_s``: the source's speed through the water."""
        from scipy.special import j0

        return 1.0 / float(j0(self.turn)) if self.turn else 1.0

    def _course_terms(self) -> tuple[np.ndarray, np.ndarray]:
        from scipy.special import jv

        k = np.arange(1, 25)
        return k, 2.0 * jv(k, self.turn)

    def state(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(xp, yp, vx, vy, angle, rate)``: pivot position and velocity, foil angle
        (counterclockwise from +x) and its rate at time ``t``."""
        w = 2.0 * math.pi * self.frequency
        alpha = self.alpha0 * math.sin(w * t)
        rate = self.alpha0 * w * math.cos(w * t)
        if self.duty < 1.0 and (t % self.cycle) >= self.duty * self.cycle - 1e-12:
            alpha = rate = 0.0
        if not self.turn:
            return 0.0, 0.0, 0.0, 0.0, alpha, rate
        us = self.source_speed
        big = 2.0 * math.pi / self.cycle
        phi = big * t
        beta = self.turn * math.sin(phi)
        beta_rate = self.turn * big * math.cos(phi)
        # cos(b sin phi) = J0 + sum_even 2 Jk cos(k phi), sin(b sin phi) = sum_odd 2 Jk sin(k phi)
        k, c = self._course_terms()
        odd, even = k % 2 == 1, k % 2 == 0
        xp = us / big * float(np.sum(c[even] * np.sin(k[even] * phi) / k[even]))
        yp = -us / big * float(np.sum(c[odd] * np.cos(k[odd] * phi) / k[odd]))
        vx = us * (math.cos(beta) - 1.0 / us)
        vy = us * math.sin(beta)
        return xp, yp, vx, vy, beta + alpha, beta_rate + rate

    def trailing_edge(self, t: float) -> tuple[float, float]:
        xp, yp, _, _, angle, _ = self.state(t)
        arm = 1.0 - self.pivot
        return xp - arm * math.cos(angle), yp - arm * math.sin(angle)

    def describe(self) -> dict[str, Any]:
        return {"alpha": "alpha0 sin(2 pi f t), counterclockwise positive",
                "alpha0_rad": self.alpha0, "frequency": self.frequency,
                "amplitude_peak_to_peak": self.amplitude, "pivot_from_leading_edge": self.pivot,
                "cycle_periods": self.cycle_periods, "duty": self.duty,
                "turn_rad": self.turn, "course": "beta = turn sin(2 pi t / cycle)",
                "source_speed_through_water": self.source_speed}


def _signed_distance_table(polygon: np.ndarray, margin: float, h: float):
    """Signed distance (negative inside) to ``polygon`` on a regular grid of spacing ``h``
    around it; returns the table (nx, ny) and its origin."""
    from matplotlib.path import Path

    x0, y0 = polygon.min(axis=0) - margin
    x1, y1 = polygon.max(axis=0) + margin
    gx = np.arange(x0, x1 + h, h)
    gy = np.arange(y0, y1 + h, h)
    px, py = np.meshgrid(gx, gy, indexing="ij")
    pts = np.column_stack([px.ravel(), py.ravel()])
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    best = np.full(pts.shape[0], np.inf)
    for start in range(0, a.shape[0], 50):  # chunks of segments, to bound the memory
        sa, sb = a[start:start + 50], b[start:start + 50]
        ab = sb - sa
        ap = pts[:, None, :] - sa[None, :, :]
        w = np.clip((ap * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        d = np.linalg.norm(ap - w[..., None] * ab, axis=-1).min(axis=1)
        best = np.minimum(best, d)
    inside = Path(polygon).contains_points(pts)
    dist = np.where(inside, -best, best).reshape(px.shape)
    return np.ascontiguousarray(dist), float(gx[0]), float(gy[0])


def simulate_foil(reynolds: float = 500.0, frequency: float = 1.25, amplitude: float = 0.2,
                  cells_per_length: int = 50,
                  box: tuple[float, float, float, float] = (-24.0, 8.0, -8.0, 8.0),
                  mach: float = 0.05, schmidt: float | None = None,
                  transient: float | None = None, frames_per_period: int = 40,
                  cycles: int = 1, progress: bool = True, *, duty: float = 1.0,
                  cycle_periods: int = 1, turn: float = 0.0, store_stride: int = 1,
                  peclet: float = 1000.0, thickness: float = 0.12, pivot: float = 0.25,
                  sponge: tuple[float, float, float] = (1.0, 3.0, 1.5),
                  sponge_rate: float = 20.0, odor_rate: float = 1.0,
                  dtype=np.float32) -> WakeFrames:
    """The wake of a Joukowski foil (chord ``L = 1``) pitching about the origin (SPEC section 1).

    Leading edge at ``x = pivot = 0.25``, trailing edge at ``x = -0.75``; the motion is a
    :class:`FoilMotion` (pitch of peak-to-peak trailing-edge excursion ``amplitude`` at
    ``frequency``, so ``St = f A / U``; optionally in bursts, ``duty < 1``, or along a course
    that turns, ``turn > 0``, over a cycle of ``cycle_periods`` pitching periods). Frame time
    ``t`` is the forcing phase (``t = 0``: start of a cycle, ``alpha = 0``, pitching up);
    ``amplitude = 0`` holds the foil still.

    pylbm cannot move a body: after every lattice step the D2Q9 distributions around the foil
    are blended toward the equilibrium at the rigid-body velocity, ``f = (1 - chi) f + chi
    feq(rho, rho u_body)``, with the smoothed solid fraction ``chi = clip(0.5 - d / dx, 0, 1)``
    of the moving section (``d`` its signed distance). The odor is released at ``odor_rate``
    in a Gaussian (width 0.05 L, at least one cell) centred 0.05 L behind the moving
    trailing edge. Frames span ``cycles`` whole cycles of the forcing; the period measured at
    a wake probe is recorded. ``transient`` defaults to ``10 + 1.2 |xmin|`` (the street moves
    at about 0.9 U; the measured periodicity error is recorded) and the frames start at the
    first whole cycle after it; ``store_stride`` keeps every n-th lattice cell in the frames
    (vorticity is computed on the full lattice first).
    """
    t_wall = time.perf_counter()
    _require_pylbm()
    if schmidt is not None:
        peclet = schmidt * reynolds
    motion = FoilMotion(frequency=frequency, amplitude=amplitude, pivot=pivot, duty=duty,
                        cycle_periods=cycle_periods, turn=turn)
    if transient is None:
        transient = 10.0 + 1.2 * abs(box[0])
    arm = 1.0 - pivot  # pivot to trailing edge

    lat = _Lattice(reynolds=reynolds, cells_per_length=cells_per_length, box=box, mach=mach,
                   peclet=peclet, pad=sponge, sponge_rate=sponge_rate)
    polygon = joukowski_section(thickness, 1.0, pivot)
    d_h = min(lat.dx / 4, 0.005)
    dist, d_x0, d_y0 = _signed_distance_table(polygon, max(0.1, 2 * lat.dx), d_h)
    # the cells that the moving table can reach over a cycle (lattice indices, mirrored x)
    ex = d_x0 + d_h * (dist.shape[0] - 1)
    ey = d_y0 + d_h * (dist.shape[1] - 1)
    corners = np.array([[d_x0, d_y0], [ex, d_y0], [d_x0, ey], [ex, ey]])
    reach = []
    for t in np.linspace(0.0, motion.cycle, 64 * motion.cycle_periods + 1):
        xp, yp, _, _, a, _ = motion.state(float(t))
        ca, sa = math.cos(a), math.sin(a)
        reach.append(corners @ np.array([[ca, sa], [-sa, ca]]) + [xp, yp])
    reach = np.concatenate(reach)
    margin = 0.2  # covers the rotation between the sampled states
    xs, ys = -reach[:, 0], reach[:, 1]
    i0 = max(int(np.searchsorted(lat.xl, xs.min() - margin)), 0)
    i1 = min(int(np.searchsorted(lat.xl, xs.max() + margin)), lat.xl.size)
    j0 = max(int(np.searchsorted(lat.yl, ys.min() - margin)), 0)
    j1 = min(int(np.searchsorted(lat.yl, ys.max() + margin)), lat.yl.size)
    width = max(0.05, lat.dx)
    offset = 0.05 + width  # from the trailing edge, along the chord, downstream
    src = math.ceil(4 * width / lat.dx) + 1
    amount = odor_rate * lat.dt / lat.dx**2
    state = {"area": 0.0}

    def rigid_body(lattice: _Lattice) -> None:
        xp, yp, vx, vy, angle, rate = motion.state(lattice.t)
        f = lattice.sim.container.F.array
        state["area"] = _blend_rigid_body(f, lattice.xl, lattice.yl, i0, i1, j0, j1,
                                          lattice.halo, dist, d_x0, d_y0, d_h, xp, yp, vx, vy,
                                          angle, rate, lattice.dx, lattice.feq_coef)
        # odor just behind the moving trailing edge
        r = arm + offset
        xe, ye = xp - r * math.cos(angle), yp - r * math.sin(angle)
        ic = int(np.argmin(np.abs(lattice.xl + xe)))
        jc = int(np.argmin(np.abs(lattice.yl - ye)))
        _moving_source(f, lattice.xl, lattice.yl, max(ic - src, 0),
                       min(ic + src + 1, lattice.xl.size), max(jc - src, 0),
                       min(jc + src + 1, lattice.yl.size), lattice.halo, xe, ye, width,
                       amount, lattice.scalar_weights, 9)

    lat.hooks.append(rigid_body)
    rigid_body(lat)  # the body at t = 0
    kind = "turning " if turn else "intermittent " if duty < 1 else ""
    x, y, period, frame_dt, out, diag = _run(
        lat, probe_xy=(-2.75, 0.0), transient=transient, frames_per_period=frames_per_period,
        periods=cycles * motion.cycle_periods, progress=progress, dtype=dtype,
        desc=f"{kind}foil Re {reynolds:g} f {frequency:g}", forced_period=motion.period,
        align=motion.cycle, store_stride=store_stride)
    edges = np.array([motion.trailing_edge(float(t)) for t in
                      np.arange(64 * motion.cycle_periods) * motion.cycle
                      / (64 * motion.cycle_periods)])
    variant = ("turning" if turn else "intermittent" if duty < 1 else
               "pitching" if amplitude else "held still")
    specific = {
        "source": "foil",
        "variant": variant,
        "geometry": {"section": "symmetric Joukowski", "chord": 1.0, "thickness": thickness,
                     "pivot_from_leading_edge": pivot, "leading_edge": [pivot, 0.0],
                     "trailing_edge_at_rest": [pivot - 1.0, 0.0],
                     "body": "penalized (smoothed solid fraction), not a pylbm element",
                     "solid_area_cells_last_step": state["area"]},
        "kinematics": motion.describe(),
        "trailing_edge_mean": edges.mean(axis=0).round(6).tolist(),
        "trailing_edge_excursion": np.ptp(edges, axis=0).round(6).tolist(),
        "strouhal": frequency * amplitude,
        "strouhal_definition": "f A / U",
        "store_stride": store_stride,
        "odor_source": {"kind": "gaussian release behind the moving trailing edge",
                        "offset": offset, "width": width, "rate": odor_rate},
    }
    return _frames(x, y, period, frame_dt, out, lat, diag, t_wall,
                   periods=cycles * motion.cycle_periods, frames_per_period=frames_per_period,
                   reynolds=reynolds, peclet=peclet, trailing_edge=[pivot - 1.0, 0.0],
                   specific=specific)
