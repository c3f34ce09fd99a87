"""The undulating fish in three dimensions: its body and carangiform kinematics
(:class:`CarangiformMotion`), and its wake (:func:`simulate_fish3d`) as a volume file.

The fish is held in place, head upstream, in a free stream ``U`` (a towed, undulating body:
the wake of a swimmer at its swimming speed, in the swimmer's frame). Its centreline moves
sideways as a travelling wave of growing amplitude, ``y_c(s, t) = a(s) sin(k s - omega t)``,
``s`` the distance from the snout (at ``x = 0.25``, the tail tip at ``x = -0.75`` where the
foil's trailing edge is). The body has elliptical cross-sections, half-width ``b(s)`` and
half-height ``h(s)`` (a thickness profile over the trunk), and a caudal fin whose span grows
to ``2 fin_span`` at the tail, one cell thick (its true thickness lies below the grid).

Like the moving foil (:mod:`flows.cfd.foil`), the body is penalized: after each step the
distributions of the cells it covers are blended toward the equilibrium at the body's velocity
with a smoothed solid fraction. What the blend gives the fluid is the force the body exerts
(the penalization force), recorded as a series; its mean is the net thrust (positive) or drag.

The wake is validated on what it can be validated on (docs/validation.md): the frequency of
the lateral velocity behind the fish (it must lock to the tail beat, Strouhal number ``f A /
U``), the mean net force (a balanced wake has none), the mean centreline velocity (a jet,
none, or a deficit) and the vortex rows of the street in the plane ``z = 0``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from trailtrack.core.compiled import cache_root
from trailtrack.core.validation import ParameterError
from trailtrack.flows.cfd.frames import period_from_crossings
from trailtrack.flows.cfd.lattice3d import Lattice3D, feq19
from trailtrack.flows.cfd.options import WakeOptions
from trailtrack.flows.volume import GriddedVolume, VolumeFileError

__all__ = ["DEFAULT_OPTIONS", "CarangiformMotion", "FishBody", "simulate_fish3d"]

DEFAULT_OPTIONS = WakeOptions(reynolds=2400.0, cells_per_length=16, box=(-12.0, 1.5, -2.5, 2.5),
                              mach=0.1, sponge=(0.5, 2.0, 0.75), frames_per_period=20)
"""The 3D fish's defaults: the study's Re 2400 at 16 cells per L (the coarsest grid that holds
the body two cells wide), Mach 0.1; the box spans the 3D protocol's starts (1 to 9.8 L behind
the tail, within 1.6 L of the axis) with room to turn."""

STORED = ("speed", "pressure", "vorticity", "vorticity-magnitude", "cross-stream-velocity")
"""The frames' quantities; ``vorticity`` is the vertical component ``dv/dx - du/dy`` (the 2D
wakes' signed vorticity)."""

SMAGORINSKY = 0.1
"""The Smagorinsky constant of the sub-grid viscosity
(:func:`flows.cfd.lattice3d.smagorinsky_relax`): 16 cells per L do not resolve Re 2400, and
without it grid-scale noise grew around the fish (docs/notes/cfd.md)."""

HEAD = 0.25
"""The snout's x (reference frame); the tail tip lies one body length downstream."""


@dataclass(frozen=True)
class CarangiformMotion:
    """Carangiform kinematics: ``y_c(s, t) = a(s) sin(2 pi (s / wavelength - f t))`` with the
    amplitude envelope ``a(s) = c0 + c1 s + c2 s^2`` (the mackerel's of Videler and Hess 1984,
    as Borazjani and Sotiropoulos 2008 use it, scaled so that ``2 a(1)`` is ``amplitude``), in
    units of ``L`` and ``L / U``.

    The defaults are the study's fish: swimming at 0.48 body lengths per tail beat (``f = 1 /
    0.48`` beats per ``L / U``) with the peak-to-peak tail excursion that gives its Strouhal
    number, ``St = f A / U = 0.42`` (``A = 0.2016 L``).
    """

    frequency: float = 1.0 / 0.48
    amplitude: float = 0.42 * 0.48
    wavelength: float = 0.95
    envelope: tuple[float, float, float] = (0.02, -0.0825, 0.1625)

    def __post_init__(self) -> None:
        for name in ("frequency", "amplitude", "wavelength"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"the fish's {name} must be positive "
                                     f"(got {getattr(self, name)})")
        if len(self.envelope) != 3 or sum(self.envelope) <= 0:
            raise ParameterError("the envelope needs three coefficients (c0, c1, c2) with a "
                                 f"positive amplitude at the tail (got {self.envelope})")
        object.__setattr__(self, "envelope", tuple(float(c) for c in self.envelope))

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    @property
    def strouhal(self) -> float:
        return self.frequency * self.amplitude

    def coefficients(self) -> np.ndarray:
        """``(c0, c1, c2)`` scaled to the tail's amplitude ``amplitude / 2``."""
        c = np.asarray(self.envelope)
        return c * (0.5 * self.amplitude / c.sum())

    def centreline(self, s: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The centreline's lateral position and velocity at ``s`` and time ``t``."""
        c0, c1, c2 = self.coefficients()
        a = c0 + c1 * s + c2 * s * s
        phase = 2.0 * math.pi * (s / self.wavelength - self.frequency * t)
        return a * np.sin(phase), -2.0 * math.pi * self.frequency * a * np.cos(phase)

    def describe(self) -> dict[str, Any]:
        return {"kind": "carangiform", "centreline": "a(s) sin(2 pi (s / wavelength - f t))",
                "envelope": "a(s) = c0 + c1 s + c2 s^2 (Videler and Hess 1984)",
                "envelope_coefficients": self.coefficients().tolist(),
                "frequency": self.frequency, "amplitude_peak_to_peak": self.amplitude,
                "wavelength": self.wavelength, "strouhal": self.strouhal,
                "strouhal_definition": "f A / U"}


@dataclass(frozen=True)
class FishBody:
    """The body's shape: elliptical cross-sections of half-width ``width * t(s / trunk)`` and
    half-height ``height * t(s / trunk)`` over the trunk (``t`` the closed NACA four-digit
    thickness profile scaled to a peak of 1), and a caudal fin from ``fin_start`` to the tail
    whose half-span grows linearly to ``fin_span``."""

    width: float = 0.07
    height: float = 0.11
    trunk: float = 0.85
    fin_start: float = 0.7
    fin_span: float = 0.15

    def describe(self) -> dict[str, Any]:
        return {"cross_section": "ellipse", "half_width_max": self.width,
                "half_height_max": self.height, "trunk_length": self.trunk,
                "thickness_profile": "NACA 00xx, closed trailing edge, peak 1",
                "caudal_fin": {"from": self.fin_start, "half_span_at_tail": self.fin_span,
                               "thickness": "one cell"},
                "snout": [HEAD, 0.0, 0.0], "tail_tip": [HEAD - 1.0, 0.0, 0.0]}


@nb.njit(cache=True)
def _thickness(xi):
    if xi <= 0.0 or xi >= 1.0:
        return 0.0
    return (0.2969 * math.sqrt(xi) - 0.126 * xi - 0.3516 * xi**2 + 0.2843 * xi**3
            - 0.1036 * xi**4) / 0.1002


@nb.njit(cache=True)
def _blend_fish(f, xl, yl, zl, i0, i1, j0, j1, k0, k1, t, coef, c, dx, motion, shape):
    """Penalize the fish at time ``t``: ``f = (1 - chi) f + chi feq(rho, rho u_body)`` at the
    cells of the interior box ``[i0, i1) x [j0, j1) x [k0, k1)``, ``chi = clip(0.5 - d / dx,
    0, 1)``, ``d`` the signed distance to the surface (negative inside, across the section).
    Where the body is thinner than the grid (half-width at most ``fin_b``: the caudal fin, the
    peduncle) only the lateral momentum is blended toward the body's: such a part holds the
    water across itself, not along (its skin friction is not resolved, and a sheet of cells
    held at the body's streamwise velocity would drag the water far more than the thin fin).
    ``motion`` holds ``c0, c1, c2, wavenumber, angular frequency``, ``shape`` ``width, height,
    trunk, fin_start, fin_span, fin half-thickness``. Returns the solid volume (in cells) and
    the momentum the blend gives the fluid (lattice frame, units of U, summed over cells)."""
    c0, c1, c2, kw, w = motion[0], motion[1], motion[2], motion[3], motion[4]
    width, height, trunk, fin0, span, fin_b = (shape[0], shape[1], shape[2], shape[3],
                                               shape[4], shape[5])
    feq = np.empty(c.shape[0])
    now = np.empty(c.shape[0])
    volume = gx = gy = gz = 0.0
    for i in range(i0, i1):
        s = HEAD + xl[i]  # x = -xl
        if s < 0.0 or s > 1.0:
            continue
        a = c0 + c1 * s + c2 * s * s
        phase = kw * s - w * t
        yc = a * math.sin(phase)
        vy = -w * a * math.cos(phase)
        tk = _thickness(s / trunk)
        b = max(width * tk, fin_b if s >= fin0 else 0.0)
        h = height * tk
        if s >= fin0:
            h = max(h, span * (s - fin0) / (1.0 - fin0))
        if b <= 0.0 or h <= 0.0:
            continue
        thin = b <= fin_b
        for j in range(j0, j1):
            r = abs(yl[j] - yc)
            for k in range(k0, k1):
                z = abs(zl[k])
                if z < h:
                    d = max(r - b * math.sqrt(1.0 - (z / h) ** 2), z - h)
                else:
                    d = math.sqrt(r * r + (z - h) ** 2)
                chi = min(max(0.5 - d / dx, 0.0), 1.0)
                if chi <= 0.0:
                    continue
                cell = f[i + 1, j + 1, k + 1]
                rho = qx = qy = qz = 0.0
                for q in range(cell.size):
                    rho += cell[q]
                    qx += cell[q] * c[q, 0]
                    qy += cell[q] * c[q, 1]
                    qz += cell[q] * c[q, 2]
                if thin:  # only across the part: its lateral momentum toward the body's
                    feq19(coef, rho, qx, qy, qz, now)
                    feq19(coef, rho, qx, rho * vy, qz, feq)
                    for q in range(cell.size):
                        feq[q] = cell[q] + feq[q] - now[q]
                else:
                    feq19(coef, rho, 0.0, rho * vy, 0.0, feq)
                for q in range(cell.size):
                    change = chi * (feq[q] - cell[q])
                    cell[q] += change
                    gx += change * c[q, 0]
                    gy += change * c[q, 1]
                    gz += change * c[q, 2]
                volume += chi
    return volume, gx, gy, gz


class _Fish:
    """The hook that penalizes the fish after every step and records its force."""

    def __init__(self, lat: Lattice3D, motion: CarangiformMotion, body: FishBody):
        reach = 0.5 * motion.amplitude + body.width + 2 * lat.dx
        tall = max(body.height, body.fin_span) + 2 * lat.dx

        def span(a, lo, hi):
            inside = np.flatnonzero((a >= lo) & (a <= hi))
            return int(inside[0]), int(inside[-1]) + 1

        self.i = span(-lat.xl, HEAD - 1.0 - 2 * lat.dx, HEAD + 2 * lat.dx)
        self.j = span(lat.yl, -reach, reach)
        self.k = span(lat.zl, -tall, tall)
        self.motion = np.array([*motion.coefficients(), 2 * math.pi / motion.wavelength,
                                2 * math.pi * motion.frequency])
        self.shape = np.array([body.width, body.height, body.trunk, body.fin_start,
                               body.fin_span, 0.5 * lat.dx])
        self.force: list[tuple[float, float, float, float]] = []

    def __call__(self, lat: Lattice3D) -> None:
        volume, gx, gy, gz = _blend_fish(lat.populations(), lat.xl, lat.yl, lat.zl, *self.i,
                                         *self.j, *self.k, lat.t, lat.feq_coef, lat.c, lat.dx,
                                         self.motion, self.shape)
        scale = lat.dx**3 / lat.dt  # momentum per step -> force (rho = U = L = 1)
        # the fluid's gain, mirrored back: the force on the body is its opposite
        self.force.append((lat.t, gx * scale, -gy * scale, -gz * scale))
        self.volume = volume * lat.dx**3


SERIES_INTERVAL = 0.02
"""The spacing (L/U) of the force series the metadata keeps: each value the mean over that
interval."""


def _force_statistics(series: np.ndarray, period: float, t_from: float) -> dict[str, Any]:
    """Means and amplitudes over the whole periods after ``t_from`` of the force on the body
    (``C = F / (rho U^2 L^2 / 2)``): thrust along +x (upstream), lateral along +y; and the
    series of both, averaged over :data:`SERIES_INTERVAL`."""
    t, fx, fy, _ = series.T
    n = int((t[-1] - t_from) / period)
    keep = (t > t[-1] - n * period) if n >= 1 else t > t_from
    thrust, lateral = 2.0 * fx[keep], 2.0 * fy[keep]
    per = max(1, round(SERIES_INTERVAL / (t[1] - t[0]))) if t.size > 1 else 1
    whole = t.size // per * per

    def binned(a: np.ndarray) -> list[float]:
        return np.round(a[:whole].reshape(-1, per).mean(1), 5).tolist()

    return {"reference_area": "L^2", "periods_averaged": n,
            "series": {"t": binned(t), "thrust_coefficient": binned(2.0 * fx),
                       "lateral_coefficient": binned(2.0 * fy)},
            "thrust_coefficient_mean": float(thrust.mean()),
            "thrust_coefficient_amplitude": 0.5 * float(np.ptp(thrust)),
            "lateral_coefficient_mean": float(lateral.mean()),
            "lateral_coefficient_amplitude": 0.5 * float(np.ptp(lateral))}


def _vortex_rows(x: np.ndarray, y: np.ndarray, wz: np.ndarray,
                 x_range: tuple[float, float] = (-6.0, -1.5)) -> dict[str, Any]:
    """The street's rows in the plane ``z = 0``: the mean lateral position of the
    positive and negative vertical vorticity downstream of the tail, weighted by its size
    (over every frame), and their separation: two rows where the signs keep to opposite
    sides."""
    cols = (x >= x_range[0]) & (x <= x_range[1])
    w = wz[:, :, cols]
    yy = y[None, :, None]
    pos, neg = np.clip(w, 0, None), np.clip(-w, 0, None)
    y_pos = float((pos * yy).sum() / pos.sum())
    y_neg = float((neg * yy).sum() / neg.sum())
    spread = float(np.sqrt(((pos + neg) * yy**2).sum() / (pos + neg).sum()))
    return {"x_range": list(x_range), "positive_mean_y": y_pos, "negative_mean_y": y_neg,
            "row_separation": abs(y_pos - y_neg), "lateral_spread_rms": spread,
            "street": ("reverse (thrust): positive vorticity at y < 0" if y_pos < y_neg else
                       "von Karman (drag): positive vorticity at y > 0")}


def _street_wavelength(x: np.ndarray, y: np.ndarray, v: np.ndarray, period: float,
                       frame_dt: float, x_range: tuple[float, float] = (-8.0, -2.5)) -> float:
    """The wavelength of the cross-stream velocity ``v`` (frames ``(nt, ny, nx)`` in the plane
    z = 0) along the axis: ``2 pi`` over the slope of its phase at the tail-beat frequency,
    unwrapped along the contiguous stretch ``x_range``; NaN where that gives no wavelength
    shorter than the stretch (no street travelling through it)."""
    line = v[:, int(np.argmin(np.abs(y))), :]
    times = np.arange(line.shape[0]) * frame_dt
    mode = np.exp(-2j * np.pi * times / period) @ (line - line.mean(axis=0))
    keep = (x >= x_range[0]) & (x <= x_range[1])
    slope = np.polyfit(x[keep], np.unwrap(np.angle(mode[keep])), 1)[0]
    wavelength = 2.0 * np.pi / abs(slope) if slope else math.inf
    return float(wavelength) if wavelength < x_range[1] - x_range[0] else math.nan


def _progress(total: float, enabled: bool, desc: str):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="L/U",
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} L/U [{elapsed}<{remaining}]")


def _frames(lat: Lattice3D, period: float, nt: int, store_stride: int, dtype,
            progress: bool):
    """``nt`` frames over one tail beat from now, each interpolated between the two lattice
    steps around it: the stored quantities (every ``store_stride``-th cell), the cross-stream
    velocity and vertical vorticity in the plane z = 0, the mean streamwise velocity, and the
    frames' periodicity error (the largest change of u over the beat)."""
    frame_dt = period / nt
    x, y, z = lat.grid(store_stride)
    shape = (nt, z.size, y.size, x.size)
    stored = {q: np.empty(shape, dtype=dtype) for q in STORED}
    plane_v = np.empty((nt, *lat.grid()[1].shape, lat.grid()[0].size))
    plane_wz = np.empty_like(plane_v)
    mean_u = None
    last = None
    t_start = lat.t
    bar = _progress(period, progress, "fish3d frames")
    for m in range(nt + 1):
        target = t_start + m * frame_dt
        while lat.t + lat.dt <= target + 1e-9 * lat.dt:
            lat.step()
        a, t_a = lat.fields(), lat.t
        lat.step()
        b = lat.fields()
        weight = (target - t_a) / lat.dt
        frame = {q: (1 - weight) * a[q] + weight * b[q] for q in a}
        if m == nt:
            last = frame
            break
        full_x, full_y, full_z = lat.grid()
        mid = int(np.argmin(np.abs(full_z)))
        (dudz, dudy, _), (dvdz, _, dvdx), (_, dwdy, dwdx) = (
            np.gradient(frame[q], full_z, full_y, full_x) for q in ("u", "v", "w"))
        wx, wy, wz = dwdy - dvdz, dudz - dwdx, dvdx - dudy
        if m == 0:
            frame0 = frame
        plane_v[m] = frame["v"][mid]
        plane_wz[m] = wz[mid]
        mean_u = frame["u"] / nt if mean_u is None else mean_u + frame["u"] / nt
        sl = (slice(None, None, store_stride),) * 3
        stored["speed"][m] = np.sqrt(frame["u"]**2 + frame["v"]**2 + frame["w"]**2)[sl]
        stored["pressure"][m] = frame["p"][sl]
        stored["vorticity-magnitude"][m] = np.sqrt(wx**2 + wy**2 + wz**2)[sl]
        stored["vorticity"][m] = wz[sl]
        stored["cross-stream-velocity"][m] = frame["v"][sl]
        if bar is not None:
            bar.update(min(frame_dt, bar.total - bar.n))
    if bar is not None:
        bar.close()
    return stored, plane_v, plane_wz, mean_u, float(np.abs(last["u"] - frame0["u"]).max())


def simulate_fish3d(options: WakeOptions = DEFAULT_OPTIONS, *, progress: bool = True,
                    motion: CarangiformMotion = CarangiformMotion(),
                    body: FishBody = FishBody(), store_stride: int = 2,
                    smagorinsky: float = SMAGORINSKY) -> GriddedVolume:
    """The wake of the undulating fish as a volume (:mod:`flows.volume`): a transient
    (``options.transient``, or the time the stream takes to cross the box and four tail beats
    more), then ``options.frames_per_period`` frames over one tail beat, each interpolated
    between the two lattice steps around it, every ``store_stride``-th cell kept. Its metadata
    records the run and its validation (see the module's docstring)."""
    if options.solver != "pylbm":
        raise ParameterError("the 3D fish runs on pylbm only (XLB's CPU backend steps a 3D "
                             "lattice at under 1 M cells a second: docs/notes/cfd.md)")
    if int(store_stride) != store_stride or store_stride < 1:
        raise ParameterError(f"store_stride must be a whole number >= 1 (got {store_stride})")
    wall = time.perf_counter()
    lat = Lattice3D(options, smagorinsky=smagorinsky)
    fish = _Fish(lat, motion, body)
    lat.hooks.append(fish)
    period = motion.period
    transient = options.default_transient(4.0 * period, 1.0)
    # whole periods, so that the frames start at the phase zero of the tail beat
    transient = math.ceil(transient / period) * period
    probes = [(int(np.argmin(np.abs(lat.xl - d))), int(np.argmin(np.abs(lat.yl))),
               int(np.argmin(np.abs(lat.zl)))) for d in (2.0, 4.0)]
    n_transient = round(transient / lat.dt)
    trace = np.empty((n_transient, 3))
    bar = _progress(transient, progress, f"fish3d Re {options.reynolds:g}")
    every = max(1, round(0.25 / lat.dt))
    for n in range(n_transient):
        lat.step()
        trace[n] = lat.t, lat.velocity(*probes[0])[1], lat.velocity(*probes[1])[1]
        if bar is not None and (n + 1) % every == 0:
            bar.update(min(every * lat.dt, bar.total - bar.n))
    if bar is not None:
        bar.close()
    if not np.all(np.isfinite(trace[-1])):
        raise FloatingPointError("fish3d: the lattice diverged (NaN) during the transient; "
                                 "lower the Reynolds number or refine the grid")
    tail = trace[trace[:, 0] > transient / 2]
    wake_period, spread, probe_amplitude = period_from_crossings(tail[:, 0], tail[:, 1])

    nt = options.frames_per_period
    frame_dt = period / nt
    x, y, z = lat.grid(store_stride)
    stored, plane_v, plane_wz, mean_u, periodicity = _frames(lat, period, nt, store_stride,
                                                             options.dtype, progress)
    inflow = stored["pressure"][:, :, :, -1].mean()
    stored["pressure"] -= inflow
    full_x, full_y, full_z = lat.grid()
    measured = _street_wavelength(full_x, full_y, plane_v, period, frame_dt)
    # offsets in lambda need a wavelength: where none is measured, the free stream's U T
    wavelength = measured if math.isfinite(measured) else period
    centre = (int(np.argmin(np.abs(full_z))), int(np.argmin(np.abs(full_y))))
    tail = HEAD - 1.0
    # the mean downstream velocity (U: the free stream; above it a jet, below it a deficit)
    centreline = {f"{d:g}": float(-mean_u[centre[0], centre[1],
                                          int(np.argmin(np.abs(full_x - (tail - d))))])
                  for d in (1.0, 2.0, 4.0, 8.0)}
    forces = np.array(fish.force)
    metadata = {
        "body_kind": "fish3d", "dimensions": 3,
        "motion": motion.describe(), "body": body.describe(),
        "reynolds": options.reynolds, "U": 1.0, "L": 1.0,
        "period": period, "cycle": period, "periods": 1, "frames_per_period": nt,
        "wavelength": wavelength, "phase_speed": wavelength / period,
        "wavelength_source": ("the phase of v along the axis, 1.75-7.25 L behind the tail"
                              if math.isfinite(measured) else
                              "U T: the phase of v along the axis gave no wavelength"),
        "strouhal": motion.strouhal,
        "trailing_edge": [HEAD - 1.0, 0.0, 0.0],
        **lat.metadata(),
        "p_reference": float(inflow),
        "transient": transient, "store_stride": store_stride,
        "validation": {
            "wake_period_probe": wake_period,
            "wake_strouhal": (motion.amplitude / wake_period if math.isfinite(wake_period)
                              else math.nan),
            "wake_period_spread": spread, "probe_amplitude_v": probe_amplitude,
            "probe": [-2.0, 0.0, 0.0],
            "forces": _force_statistics(forces, period, transient / 2),
            "centreline_mean_downstream_velocity_behind_tail": centreline,
            "vortex_rows_z0": _vortex_rows(full_x, full_y, plane_wz),
            "periodicity_error_u": periodicity,
            "solid_volume": fish.volume,
        },
        "lattice_steps": lat.steps,
        "wall_time_s": time.perf_counter() - wall,
    }
    metadata["source"] = list(metadata["trailing_edge"])
    t = np.arange(nt) * frame_dt
    try:
        return GriddedVolume(x, y, z, t, stored, metadata)
    except VolumeFileError as error:  # keep the run's frames: they took the run to make
        kept = cache_root() / "failed" / f"fish3d-{int(time.time())}.npz"
        kept.parent.mkdir(parents=True, exist_ok=True)
        np.savez(kept, x=x, y=y, z=z, t=t, metadata=json.dumps(metadata), **stored)
        raise ParameterError(f"fish3d: the frames make no volume ({error}); they are kept in "
                             f"{kept}") from None
