"""The run shared by the bodies: the transient, the period, the frames and their periodicity.

Time sampling: the shedding period ``T`` is measured from the transverse velocity at a probe on
the wake centreline (zero crossings, with linear interpolation between lattice steps, over the
last periods of the transient). Frames are then taken at exactly ``t_k = k T / n`` (``n``
frames per period) by linear interpolation between the two lattice steps that bracket ``t_k``:
the lattice step is ~1e-3 of a period, so the interpolation error is ~1e-6 of the signal, and
the stored cycle is exactly ``periods * T``. The frame one step past the last (``t = periods T``)
is computed as well, compared with the first and discarded: its difference is the periodicity
error recorded in ``metadata["periodicity_error"]``. A forced source (the foil) uses its
forcing period instead, and the frames start at a whole number of forcing periods.

Under MPI every process steps the lattice and reads the same probe; the frames, and all that is
computed from them, are the first process's (:attr:`LatticeLayout.root`); :func:`run` returns
None on the others. Both solvers' lattices (:mod:`flows.cfd.layout`) run through it.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import Any

import numpy as np

from trailtrack.flows.cfd.forces import ForceRecorder, force_statistics
from trailtrack.flows.cfd.frames import WakeFrames, period_from_crossings, street_wavelength
from trailtrack.flows.cfd.layout import LatticeLayout

__all__ = ["run", "wake_frames"]

QUANTITIES = ("u", "v", "p", "vorticity", "odor")
"""The fields sampled (``odor`` only where the lattice carries a scalar)."""


def fill_solid(a: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """Replace the values at solid cells by those of the nearest fluid cell (last two axes)."""
    if not solid.any():
        return a
    from scipy.ndimage import distance_transform_edt

    _, (jj, ii) = distance_transform_edt(solid, return_indices=True)
    return a[..., jj, ii]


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


def _transient(lat: LatticeLayout, probe: tuple[int, int], transient: float, progress: bool,
               desc: str) -> tuple[np.ndarray, np.ndarray]:
    """Run ``transient`` (L/U); the times and the probe's transverse velocity after each step."""
    n_transient = round(transient / lat.dt)
    times = np.empty(n_transient)
    signal = np.empty(n_transient)
    bar = _progress(transient, progress and lat.root, desc)
    every = max(1, round(0.5 / lat.dt))
    for n in range(n_transient):
        lat.step()
        times[n] = lat.t
        signal[n] = lat.probe_v(probe)
        if (n + 1) % every == 0:
            _advance(bar, every * lat.dt)
    if bar is not None:
        bar.close()
    if not np.isfinite(signal[n_transient - 1]):
        raise FloatingPointError(f"{desc}: the lattice diverged (NaN) during the transient; "
                                 "lower the Reynolds number or refine the grid")
    return times, signal


def _sample(lat: LatticeLayout, probe: tuple[int, int], t_start: float, frame_dt: float, nt: int,
            *, store_stride: int, dtype, progress: bool, desc: str):
    """The ``nt`` frames at ``t_start + k frame_dt`` and the one after them (``last``), each
    interpolated between the two lattice steps that bracket it (on :attr:`LatticeLayout.root`; the
    frames are None elsewhere); the probe's trace meanwhile."""
    x, y = lat.grid(store_stride)
    shape = (nt, y.size, x.size)
    quantities = QUANTITIES if lat.scalar is not None else QUANTITIES[:-1]
    out = {k: np.empty(shape, dtype=dtype) for k in quantities} if lat.root else None
    last = None
    sample_times, sample_probe = [], []
    # the bar counts from now: up to a whole cycle may pass before the first frame is due
    reached = lat.t
    bar = _progress(t_start + nt * frame_dt - reached, progress and lat.root, f"{desc} frames")
    for k in range(nt + 1):
        target = t_start + k * frame_dt
        while lat.t + lat.dt <= target + 1e-12 * lat.dt:
            lat.step()
            sample_times.append(lat.t)
            sample_probe.append(lat.probe_v(probe))
        a = lat.fields(store_stride)
        t_a = lat.t
        lat.step()
        sample_times.append(lat.t)
        sample_probe.append(lat.probe_v(probe))
        b = lat.fields(store_stride)
        if lat.root:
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
    if not lat.comm.bcast(bool(np.all(np.isfinite(out["u"]))) if lat.root else None, root=0):
        raise FloatingPointError(f"{desc}: the lattice diverged (NaN) while sampling")
    return x, y, out, last, sample_times, sample_probe


def _periodicity(out: dict[str, np.ndarray], last: dict[str, np.ndarray],
                 x: np.ndarray) -> dict[str, Any]:
    """RMS difference of the frame after the last from the first, relative to each field's
    RMS fluctuation; for the pressure also without its mean drift, and by x band."""
    scale = {q: float(np.sqrt(np.mean((out[q] - out[q].mean(axis=0)) ** 2))) for q in
             ("u", "v", "p", "odor") if q in out}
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
    return periodicity


def _forces(series: np.ndarray, recorder: ForceRecorder, since: float) -> dict[str, Any]:
    """The force series and their coefficients, as the metadata records them."""
    t, drag, lift = series.T
    return {
        "method": "momentum balance of a control volume around the body (flows/cfd/forces.py)",
        "box": list(recorder.box),
        "interval": float(t[1] - t[0]) if t.size > 1 else None,
        "coefficients": "C = F / (rho U^2 L / 2); drag along the free stream, lift along +y",
        **force_statistics(t, drag, lift, since=since),
        "series": {"t": t.round(4).tolist(), "drag_coefficient": (2 * drag).round(5).tolist(),
                   "lift_coefficient": (2 * lift).round(5).tolist()},
    }


def run(lat: LatticeLayout, *, probe_xy, force_box, transient, frames_per_period, periods, progress,
        dtype, desc, forced_period=None, align=None, store_stride=1):
    """Run the transient, measure the period at the probe, then sample the frames (every
    ``store_stride``-th cell). Returns ``x, y, period, frame_dt``, the fields and diagnostics,
    among them the force on the body over the whole run (measured in the box ``force_box``,
    :mod:`flows.cfd.forces`) and its coefficients over the run's second half.

    With ``forced_period`` (a forced source) the frames use that period, start at a whole
    number of forcing cycles ``align`` (default: one period; so frame time ``t`` is the
    forcing phase) and the measured period is only recorded. None on the processes other
    than :attr:`LatticeLayout.root` under MPI."""
    t_wall = time.perf_counter()
    recorder = ForceRecorder(lat, force_box)
    lat.hooks.append(recorder)
    probe_cell = lat.cell(*probe_xy)
    times, probe = _transient(lat, probe_cell, transient, progress, desc)
    # the period from the second half of the transient
    half = times.size // 2
    period, spread, amplitude = period_from_crossings(times[half:], probe[half:])
    measured = period
    if forced_period is not None:
        period = forced_period
    if forced_period is None and not (math.isfinite(measured) and spread < 0.05):
        raise RuntimeError(f"{desc}: no steady periodic shedding after {transient} L/U "
                           f"(probe period {period:.4g}, spread {spread:.3g}); lengthen the "
                           "transient")

    nt = frames_per_period * periods
    frame_dt = period / frames_per_period
    t_start = lat.t
    if forced_period is not None:
        align = align or forced_period
        t_start = math.ceil(lat.t / align - 1e-9) * align
    x, y, out, last, sample_times, sample_probe = _sample(
        lat, probe_cell, t_start, frame_dt, nt, store_stride=store_stride, dtype=dtype,
        progress=progress, desc=desc)

    solid = lat.stored_solid(store_stride)
    forces = recorder.series(lat)
    if not lat.root:
        return None
    for q in ("p", "odor"):
        if q in out:
            out[q] = fill_solid(out[q], solid)
    last = {q: fill_solid(last[q], solid) if q in ("p", "odor") else last[q] for q in last}
    # pressure relative to the upstream far field (time mean over the cycle at x max, |y|<1)
    ref_rows = np.abs(y) <= 1.0
    p_ref = float(out["p"][:, ref_rows, -1].mean())
    out["p"] -= p_ref
    last["p"] = last["p"] - p_ref
    # diagnostics
    all_t = np.concatenate([times, sample_times])
    all_v = np.concatenate([probe, sample_probe])
    tail = all_t >= all_t[-1] - max(4.0 * period, periods * period + 2.0 * period)
    period_sampled, _, _ = period_from_crossings(all_t[tail], all_v[tail], n_last=3)
    stride = max(1, round(0.05 / lat.dt))
    diagnostics = {
        "frames_start_lattice_time": t_start,
        "period_transient_probe": measured,
        "period_spread_transient": spread,
        "period_end_of_run": period_sampled,
        "probe_amplitude_v": amplitude,
        "probe": list(probe_xy),
        "probe_trace": {"t": all_t[::stride].round(4).tolist(),
                        "v": all_v[::stride].round(5).tolist()},
        "periodicity_error": _periodicity(out, last, x),
        "forces": _forces(forces, recorder, since=0.5 * lat.t),
        "p_reference": p_ref,
        "run_wall_time_s": time.perf_counter() - t_wall,
        "transient": transient,
        "lattice_steps": lat.steps,
    }
    return x, y, period, frame_dt, out, diagnostics


def wake_frames(x, y, period, frame_dt, out, lat: LatticeLayout, diag, t_wall, *, periods,
                frames_per_period, reynolds, peclet, trailing_edge, specific) -> WakeFrames:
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
        **lat.metadata(),
        **diag,
        "wall_time_s": time.perf_counter() - t_wall,
    }
    t = np.arange(frames_per_period * periods) * frame_dt
    return WakeFrames(x=x, y=y, t=t, period=period, u=out["u"], v=out["v"], p=out["p"],
                      vorticity=out["vorticity"], odor=out.get("odor"), metadata=meta)
