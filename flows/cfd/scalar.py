"""Odor carried by a wake's stored velocity frames, at any Peclet number (docs/science.md
section 1.5).

A passive scalar does not act on the flow, so it can be computed after the flow, on the
periodic frames a wake file stores, instead of on the lattice beside the flow (whose D2Q5
scheme fills the box with noise at high Peclet numbers). This module solves

    dc/dt + div(u c) = D lap c + s(x),     D = U L / Pe,

by finite volumes on the wake's own grid: cell-centred ``c``; face velocities the mean of the
two cells' (linear in time between frames, periodic over the cycle); the advective flux
upwinded from a MUSCL reconstruction with the van Leer limiter, which is total-variation
diminishing, so no oscillations appear at any Peclet number; central diffusive fluxes; two-stage
strong-stability-preserving Runge-Kutta steps (Shu and Osher 1988) within the advective and
diffusive stability limits. Boundaries: nothing enters with the flow (``c = 0`` upstream,
outflow downstream), and no diffusive flux crosses an edge. The release ``s`` is the
lattice generator's Gaussian (the same centre, width and rate, from the wake's metadata), held
where the generator placed it; the foil's, which follows the moving trailing edge there, is held
at the edge's mean position here.

The scalar is run from zero until the odor released first has been carried past the grid's far
end (``spinup`` cycles), then one more cycle is stored at the frame times; its change over that
cycle is recorded as its periodicity error. Within a frame interval the velocity is held at the
interval's mean.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from tqdm.auto import tqdm

from trailtrack.core.memory import check_memory
from trailtrack.core.validation import ParameterError, positive
from trailtrack.flows.gridded import GriddedWake

CFL = 0.4
"""Largest advective Courant number ``dt (|u|/dx + |v|/dy)`` of a step."""


@nb.njit(cache=True, error_model="numpy")
def _van_leer(a, b):
    """Limited slope from the differences on either side (0 at an extremum)."""
    if a * b <= 0.0:
        return 0.0
    return 2.0 * a * b / (a + b)


@nb.njit(cache=True, error_model="numpy")
def _face_value(c_m, c_0, c_1, c_2, velocity):
    """The upwind MUSCL value at the face between cells ``0`` and ``1`` (``m`` and ``2`` their
    outer neighbours)."""
    if velocity >= 0.0:
        return c_0 + 0.5 * _van_leer(c_0 - c_m, c_1 - c_0)
    return c_1 - 0.5 * _van_leer(c_1 - c_0, c_2 - c_1)


@nb.njit(cache=True, error_model="numpy")
def _at(c, j, i):
    """``c[j, i]`` with zero-gradient ghost cells outside the grid."""
    ny, nx = c.shape
    jj, ii = np.int64(j), np.int64(i)  # a prange index may be unsigned
    return c[min(max(jj, 0), ny - 1), min(max(ii, 0), nx - 1)]


@nb.njit(cache=True, parallel=True, error_model="numpy")
def tendency(c, fu, fv, diffusivity, dx, dy, source):
    """``dc/dt`` of the finite-volume scheme: ``fu`` (ny, nx + 1) and ``fv`` (ny + 1, nx) are
    the face velocities, faces ``i`` and ``i + 1`` bounding cell ``i``."""
    ny, nx = c.shape
    out = np.empty_like(c)
    for j in nb.prange(ny):
        for i in range(nx):
            net = 0.0
            for side in range(2):  # x faces: west (i), east (i + 1)
                face = i + side
                a = fu[j, face]
                if face == 0 or face == nx:  # edge: outflow carries c out, inflow brings 0
                    inside = c[j, 0 if face == 0 else nx - 1]
                    leaving = (a < 0.0) if face == 0 else (a > 0.0)
                    flux = a * inside if leaving else 0.0
                else:
                    value = _face_value(_at(c, j, face - 2), c[j, face - 1], c[j, face],
                                        _at(c, j, face + 1), a)
                    flux = a * value - diffusivity * (c[j, face] - c[j, face - 1]) / dx
                net += flux / dx if side == 0 else -flux / dx
            for side in range(2):  # y faces: south (j), north (j + 1)
                face = j + side
                a = fv[face, i]
                if face == 0 or face == ny:
                    inside = c[0 if face == 0 else ny - 1, i]
                    leaving = (a < 0.0) if face == 0 else (a > 0.0)
                    flux = a * inside if leaving else 0.0
                else:
                    value = _face_value(_at(c, face - 2, i), c[face - 1, i], c[face, i],
                                        _at(c, face + 1, i), a)
                    flux = a * value - diffusivity * (c[face, i] - c[face - 1, i]) / dy
                net += flux / dy if side == 0 else -flux / dy
            out[j, i] = net + source[j, i]
    return out


@nb.njit(cache=True, error_model="numpy")
def advance(c, fu, fv, diffusivity, dx, dy, source, dt, steps):
    """``steps`` two-stage SSP Runge-Kutta steps of ``dt`` with fixed face velocities."""
    for _ in range(steps):
        first = c + dt * tendency(c, fu, fv, diffusivity, dx, dy, source)
        c = 0.5 * c + 0.5 * (first + dt * tendency(first, fu, fv, diffusivity, dx, dy, source))
    return c


def face_velocities(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Face velocities of cell-centred ``u``, ``v`` (..., ny, nx): the mean of the two cells
    inside, the edge cell's own on the grid's edges."""
    fu = np.concatenate([u[..., :1], 0.5 * (u[..., 1:] + u[..., :-1]), u[..., -1:]], axis=-1)
    fv = np.concatenate([v[..., :1, :], 0.5 * (v[..., 1:, :] + v[..., :-1, :]),
                         v[..., -1:, :]], axis=-2)
    return fu, fv


def stable_step(fu: np.ndarray, fv: np.ndarray, diffusivity: float, dx: float,
                dy: float) -> float:
    """The largest step within the advective limit :data:`CFL` and the explicit diffusive
    limit ``dt D (2/dx^2 + 2/dy^2) <= 1/2``."""
    rate = float(np.abs(fu).max()) / dx + float(np.abs(fv).max()) / dy
    advective = CFL / rate if rate > 0 else math.inf
    diffusive = 0.25 / (diffusivity * (1.0 / dx**2 + 1.0 / dy**2)) if diffusivity else math.inf
    return min(advective, diffusive)


def gaussian_release(x: np.ndarray, y: np.ndarray, centre: tuple[float, float], width: float,
                     rate: float) -> np.ndarray:
    """The source density (ny, nx) releasing ``rate`` per unit time in a Gaussian of ``width``
    about ``centre``, cut below 1e-3 of its peak and normalised on the grid, as the lattice
    generator releases it."""
    g = np.exp(-((x[None, :] - centre[0]) ** 2 + (y[:, None] - centre[1]) ** 2)
               / (2.0 * width**2))
    g[g < 1e-3 * g.max()] = 0.0
    if not g.any():
        raise ParameterError(f"the odor release at {centre} lies outside the wake's grid")
    return rate * g / (g.sum() * (x[1] - x[0]) * (y[1] - y[0]))


def release_of(wake: GriddedWake) -> dict[str, Any]:
    """The lattice generator's release recorded in ``wake``'s metadata, as a fixed Gaussian:
    the cylinder's centre, or the foil's offset behind its trailing edge's mean position."""
    source = wake.metadata.get("odor_source", {})
    width, rate = float(source.get("width", 0.075)), float(source.get("rate", 1.0))
    if "centre" in source:
        centre = tuple(float(c) for c in source["centre"])
    else:
        edge = wake.metadata.get("trailing_edge_mean", wake.metadata["trailing_edge"])
        centre = (float(edge[0]) - float(source.get("offset", 0.0)), float(edge[1]))
    return {"centre": list(centre), "width": width, "rate": rate}


def odor_bytes(wake: GriddedWake, refine: int) -> int:
    """The memory :func:`carry_odor` needs for ``wake`` on a grid ``refine`` times finer, in
    bytes: the refined fields as stored, their velocity in float64 and its face velocities,
    the float64 odor frames and the new odor as stored, at every cell of every frame."""
    cells = wake.t.size * ((wake.y.size - 1) * refine + 1) * ((wake.x.size - 1) * refine + 1)
    stored = sum(a.dtype.itemsize for a in wake.fields.values())
    return cells * (stored + 5 * 8 + wake.fields["u"].dtype.itemsize)


def carry_odor(wake: GriddedWake, peclet: float, *, refine: int = 1,
               spinup: int | None = None, progress: bool = True) -> GriddedWake:
    """``wake`` with its odor replaced by the scalar of Peclet number ``peclet`` carried by its
    own frames (see the module doc), recorded under ``metadata["odor_scalar"]``. ``refine``:
    solve and store on a grid that many times finer (:meth:`GriddedWake.refined`; the
    velocity samples are unchanged, the odor's filaments resolved finer); ``spinup``: the
    cycles run before the stored one (default: enough for the free stream to cross the grid
    twice)."""
    positive("Peclet number", peclet)
    if int(refine) == refine and refine >= 1:  # else refined() says what it takes
        check_memory(f"the odor of {wake.metadata.get('name', 'the wake')} on a grid {refine} "
                     "times finer", odor_bytes(wake, int(refine)), "the refinement (--refine)")
    wake = wake.refined(refine)
    x, y, cycle, nt = wake.x, wake.y, float(wake.metadata["cycle"]), wake.t.size
    dx, dy = float(x[1] - x[0]), float(y[1] - y[0])
    diffusivity = 1.0 / peclet
    if spinup is None:
        spinup = max(1, math.ceil(2.0 * (x[-1] - x[0]) / cycle))
    fu, fv = face_velocities(np.asarray(wake.fields["u"], np.float64),
                             np.asarray(wake.fields["v"], np.float64))
    frame_dt = cycle / nt
    substeps = max(1, math.ceil(frame_dt / stable_step(fu, fv, diffusivity, dx, dy)))
    dt = frame_dt / substeps
    release = release_of(wake)
    source = gaussian_release(x, y, tuple(release["centre"]), release["width"], release["rate"])
    c = np.zeros((y.size, x.size))
    frames = np.empty((nt, y.size, x.size))
    with tqdm(total=(spinup + 1) * nt, desc=f"odor Pe {peclet:g}", unit="frame",
              disable=not progress) as bar:
        for n in range((spinup + 1) * nt):
            k = n % nt
            if n >= spinup * nt:
                frames[k] = c
            # velocity held at its mean over the frame interval (the linear interpolant's)
            k1 = (k + 1) % nt
            c = advance(c, 0.5 * (fu[k] + fu[k1]), 0.5 * (fv[k] + fv[k1]), diffusivity, dx, dy,
                        source, dt, substeps)
            bar.update()
    # one cycle on, the scalar should be back where the stored cycle began
    error = float(np.abs(c - frames[0]).max()) / (float(np.abs(frames).max()) or 1.0)
    fields = {**wake.fields, "odor": frames.astype(wake.fields["u"].dtype)}
    metadata = dict(wake.metadata)
    metadata["peclet"] = float(peclet)
    metadata["odor_scalar"] = {
        "scheme": "finite volume on the stored frames: MUSCL with the van Leer limiter, "
                  "central diffusion, SSP Runge-Kutta 2",
        "peclet": float(peclet), "diffusivity": diffusivity, "release": release,
        "refine": refine, "cell_peclet": float(np.abs(fu).max()) * max(dx, dy) / diffusivity,
        "spinup_cycles": spinup, "steps_per_frame": substeps, "dt": dt,
        "periodicity_error": error,
        "replaces": wake.metadata.get("scalar_scheme", "the wake's stored odor"),
    }
    return GriddedWake(x, y, wake.t, fields, metadata)
