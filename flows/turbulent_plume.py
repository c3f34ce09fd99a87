"""A turbulent odor plume as a sum of growing Gaussian puffs (docs/science.md section 2).

A puff (filament) model after Farrell et al. (2002), "Filament-based atmospheric dispersion model
to achieve short time-scale structure of odor plumes", Environmental Fluid Mechanics 2:143-169, in
the reading of Singh et al. (2023), "Emergent behaviour and neural dynamics in artificial agents
tracking odour plumes", Nature Machine Intelligence 5:58-70, whose plume simulator follows it.

docs/science.md section 2.2 leaves the time unit of its rates and the form of the perturbations
open; the choices made here:

- The model advances in fixed puff steps ``puff_dt`` (0.05 L/U) and every per-step parameter is
  read per puff step: a Poisson number of puffs of mean ``release_rate`` (1, i.e. 20 per unit
  time) leaves the source each step with radius ``r0``; each radius grows by ``growth`` per step.
- Puff ``i`` contributes ``c0 (r0 / r_i)^3 exp(-d^2 / r_i^2)`` at distance ``d <= 3 r_i`` and
  nothing beyond, so the field is a finite sum.
- Every puff moves with the mean wind ``U`` toward -x plus a cross-stream wind ``v_w(t)`` common
  to all puffs (a meandering wind direction): an Ornstein-Uhlenbeck process of stationary standard
  deviation ``meander`` and correlation time ``meander_time``, advanced exactly each step. On top,
  each puff's y takes an independent step ``sigma N(0, 1)`` per puff step (the random
  cross-stream perturbation). A puff whose centre leaves the domain is dropped.
- The simulation starts ``spinup`` before t = 0 (default: the time the wind takes from the source
  to the domain's downstream edge), so the plume fills the domain at t = 0, and is precomputed on
  construction up to ``duration``. Sampling picks the frame nearest in time (the field is piecewise
  constant between puff steps) and is NaN outside ``[0, duration]``.

The gradient returned is the exact gradient of the Gaussian sum within a frame; docs/science.md
section 2.2 notes that gradients of a turbulent plume are ill-defined in practice and that agents
sense the value.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from trailtrack.core.validation import finite, in_range, non_negative, positive
from trailtrack.core.validation import seed as check_seed
from trailtrack.flows.base import Bounds, ConvectiveField, FieldKernel, default_bounds, no_velocity

_CUTOFF = 3.0
"""A puff contributes only within this many radii of its centre."""


@nb.njit(cache=True, inline="always")
def _sample(params, data, x, y, t, q):
    c0, r0, dt, n_frames, duration = params[0], params[1], params[2], params[3], params[4]
    frame_start, puff_x, puff_y, puff_r, frame_rmax = data
    if not (0.0 <= t <= duration):
        return np.nan, np.nan, np.nan
    k = min(math.floor(t / dt + 0.5), int(n_frames) - 1)
    lo, hi = frame_start[k], frame_start[k + 1]
    reach = _CUTOFF * frame_rmax[k]
    xs = puff_x[lo:hi]
    first = lo + np.searchsorted(xs, x - reach, side="left")
    last = lo + np.searchsorted(xs, x + reach, side="right")
    value = 0.0
    gx = 0.0
    gy = 0.0
    for i in range(first, last):
        dx = x - puff_x[i]
        dy = y - puff_y[i]
        d2 = dx * dx + dy * dy
        r = puff_r[i]
        r2 = r * r
        if d2 > _CUTOFF * _CUTOFF * r2:
            continue
        ratio = r0 / r
        g = c0 * ratio * ratio * ratio * math.exp(-d2 / r2)
        value += g
        gx -= 2.0 * dx / r2 * g
        gy -= 2.0 * dy / r2 * g
    return value, gx, gy


class TurbulentPlume(ConvectiveField):
    """Intermittent, meandering odor plume of Gaussian puffs carried by a wind ``U`` toward -x.

    Only ``odor`` is defined. Like the laminar plume, its length scale is the body length L = 1
    and its period the convective time L / U. The realisation is fixed by ``seed``.
    """

    name = "turbulent-plume"
    quantities = ("odor",)

    def __init__(
        self,
        release_rate: float = 1.0,
        r0: float = 0.01,
        growth: float = 0.001,
        c0: float = 1.0,
        free_stream: float = 1.0,
        sigma: float = 0.005,
        meander: float = 0.1,
        meander_time: float = 2.0,
        puff_dt: float = 0.05,
        duration: float = 210.0,
        spinup: float | None = None,
        seed: int = 0,
        source: tuple[float, float] = (0.0, 0.0),
        bounds: Bounds | None = None,
    ) -> None:
        self.release_rate = positive("release_rate", release_rate)
        self.r0 = positive("r0", r0)
        self.growth = non_negative("growth", growth)
        self.c0 = positive("c0", c0)
        self.free_stream = positive("free_stream", free_stream)
        self.sigma = non_negative("sigma", sigma)
        self.meander = non_negative("meander", meander)
        self.meander_time = positive("meander_time", meander_time)
        self.puff_dt = positive("puff_dt", puff_dt)
        self.duration = positive("duration", duration)
        self.seed = check_seed(seed)
        source = (finite("source x", source[0]), finite("source y", source[1]))
        bounds = bounds or default_bounds(source)
        in_range("source x", source[0], bounds.xmin, bounds.xmax)
        in_range("source y", source[1], bounds.ymin, bounds.ymax)
        if spinup is None:
            spinup = (source[0] - bounds.xmin) / self.free_stream
        self.spinup = non_negative("spinup", spinup)
        data = self._simulate(source, bounds)
        params = np.array([self.c0, self.r0, self.puff_dt, data[0].size - 1, self.duration])
        super().__init__(FieldKernel(_sample, no_velocity, params, data), source, bounds)

    def _simulate(self, source: tuple[float, float], bounds: Bounds) -> tuple[np.ndarray, ...]:
        """Run the puff model from ``-spinup`` and store the frames at t = k puff_dt >= 0."""
        rng = np.random.default_rng(self.seed)
        dt = self.puff_dt
        n_spin = math.ceil(self.spinup / dt - 1e-9)
        n_frames = math.ceil(self.duration / dt - 1e-9) + 1
        decay = math.exp(-dt / self.meander_time)
        kick = self.meander * math.sqrt(1.0 - decay * decay)
        wind = self.meander * rng.standard_normal()
        x = np.empty(0)
        y = np.empty(0)
        r = np.empty(0)
        frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for step in range(n_spin + n_frames):
            if step:
                x = x - self.free_stream * dt
                y = y + wind * dt + self.sigma * rng.standard_normal(x.size)
                r = r + self.growth
                wind = decay * wind + kick * rng.standard_normal()
                inside = (x >= bounds.xmin) & (y >= bounds.ymin) & (y <= bounds.ymax)
                x, y, r = x[inside], y[inside], r[inside]
            # All puffs share the same x drift and new ones start at the source, upstream of every
            # older one, so the arrays, oldest first, stay sorted by x.
            n_new = rng.poisson(self.release_rate)
            x = np.concatenate([x, np.full(n_new, source[0])])
            y = np.concatenate([y, np.full(n_new, source[1])])
            r = np.concatenate([r, np.full(n_new, self.r0)])
            if step >= n_spin:
                frames.append((x, y, r))
        counts = np.array([f[0].size for f in frames], dtype=np.int64)
        frame_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        puff_x, puff_y, puff_r = (np.concatenate([f[j] for f in frames]) for j in range(3))
        frame_rmax = np.array([f[2].max(initial=0.0) for f in frames])
        return frame_start, puff_x, puff_y, puff_r, frame_rmax

    @property
    def time_span(self) -> tuple[float, float]:
        return (0.0, self.duration)

    @property
    def n_puffs_alive_mean(self) -> float:
        """Mean number of puffs in the domain per frame."""
        frame_start = self.kernel.data[0]
        return float(frame_start[-1]) / (frame_start.size - 1)

    def puffs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres ``x``, ``y`` and radii ``r`` of the puffs in the frame nearest to ``t``."""
        t = in_range("t", t, 0.0, self.duration)
        frame_start, puff_x, puff_y, puff_r, _ = self.kernel.data
        k = min(math.floor(t / self.puff_dt + 0.5), frame_start.size - 2)
        lo, hi = frame_start[k], frame_start[k + 1]
        return puff_x[lo:hi].copy(), puff_y[lo:hi].copy(), puff_r[lo:hi].copy()

    def parameters(self) -> dict[str, Any]:
        return {"release_rate": self.release_rate, "r0": self.r0, "growth": self.growth,
                "c0": self.c0, "free_stream": self.free_stream, "sigma": self.sigma,
                "meander": self.meander, "meander_time": self.meander_time,
                "puff_dt": self.puff_dt, "duration": self.duration, "spinup": self.spinup,
                "seed": self.seed}
