"""The reduced dynamics of a Braitenberg swimmer in the 1D traveling wave (docs/science.md section
6).

In the wave ``g = A cos(k (x + lambda f t))`` (``k = 2 pi / lambda``, moving toward -x) only the
streamwise position matters. In the wave's frame, ``z = x + lambda f t``:

    dz/dt     = V cos(theta) + lambda f
    dtheta/dt = sign Omega sgn(s),   s = A k sin(theta) sin(k (z + l cos(theta)))   (transverse)
                                     s = -A k cos(theta) sin(k (z + l cos(theta)))  (longitudinal)

with the sensor ``l`` ahead of the centre along the heading and ``sign`` +1 excitatory, -1
inhibitory. ``theta = 0`` (upstream, toward the source) and ``theta = pi`` (downstream) are the
equilibria of the transverse reading: for ``l < 0`` upstream motion attracts, for ``l > 0``
downstream motion, and ``l = 0`` is neutral. The system is integrated in continuous time
(explicit Euler on a step much finer than the evaluator's decision step; the switching of sgn
makes it slide along ``theta = 0`` with a chatter of ``Omega dt``), independently of the
evaluator, against which its basins are checked.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from trailtrack.analysis.cells import run_cells, use_threads
from trailtrack.core.memory import check_memory
from trailtrack.core.pool import check_ray
from trailtrack.core.records import atomic_path, resumed_record, write_json
from trailtrack.core.validation import ParameterError, choice, positive

READINGS = ("transverse", "longitudinal")
ATTRACTORS = ("upstream", "downstream", "neither")
BASIN_START_BYTES = 8 * (2 * 101 + 2 + 11 + 1) + 2 * 40
"""The memory one start of :func:`basins` takes while its cell runs, in bytes: its ``z`` and
``theta`` at 101 samples, its start, the cosines of its last 11 headings and their mean
(float64), and its attractor's name twice (10 characters of 4 bytes)."""


@dataclass(frozen=True)
class WaveSwimmer:
    """A unicycle with one sensor in a traveling wave: the parameters of the reduced system
    (docs/science.md section 6's defaults: V = 0.25, Omega = 1, A = lambda = f = 1)."""

    offset: float
    omega: float = 1.0
    speed: float = 0.25
    sign: int = 1
    reading: str = "transverse"
    amplitude: float = 1.0
    wavelength: float = 1.0
    frequency: float = 1.0

    def __post_init__(self) -> None:
        for name in ("omega", "speed", "amplitude", "wavelength", "frequency"):
            positive(name, getattr(self, name))
        choice("reading", self.reading, READINGS)
        if self.sign not in (-1, 1):
            raise ParameterError(f"sign must be +1 (excitatory) or -1 (inhibitory) "
                                 f"(got {self.sign})")

    def _args(self) -> tuple:
        k = 2.0 * math.pi / self.wavelength
        return (self.offset, self.sign * self.omega, self.speed, self.amplitude * k, k,
                self.wavelength * self.frequency, self.reading == "longitudinal")

    def reading_at(self, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The sensor's reading ``s`` at wave-frame position ``z`` and heading ``theta``."""
        offset, _, _, ak, k, _, longitudinal = self._args()
        factor = -np.cos(theta) if longitudinal else np.sin(theta)
        return ak * factor * np.sin(k * (z + offset * np.cos(theta)))

    def turn_rate(self, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """``dtheta/dt`` of the rule."""
        return self.sign * self.omega * np.sign(self.reading_at(z, theta))

    def integrate(self, z0: np.ndarray, theta0: np.ndarray, duration: float, dt: float = 0.002,
                  samples: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate from every start for ``duration``; returns the times ``(samples,)`` and
        ``z``, ``theta`` at them ``(n, samples)`` (evenly spaced, the first the start and the
        last the end; ``theta`` unwrapped, ``z`` in the wave's frame, not wrapped)."""
        positive("duration", duration)
        positive("dt", dt)
        if samples < 2:
            raise ParameterError(f"samples must be at least 2 (got {samples})")
        z0 = np.ascontiguousarray(z0, dtype=np.float64).ravel()
        theta0 = np.ascontiguousarray(theta0, dtype=np.float64).ravel()
        if z0.shape != theta0.shape:
            raise ParameterError(f"z0 and theta0 must have the same length (got {z0.size} and "
                                 f"{theta0.size})")
        stride = max(1, round(duration / dt / (samples - 1)))
        steps = stride * (samples - 1)
        z = np.empty((z0.size, samples))
        theta = np.empty((z0.size, samples))
        _integrate(z0, theta0, *self._args(), duration / steps, stride, z, theta)
        return np.linspace(0.0, duration, samples), z, theta


@nb.njit(parallel=True, cache=True)
def _integrate(z0, theta0, offset, gain, speed, ak, k, phase_speed, longitudinal, dt, stride,
               z_out, theta_out):
    samples = z_out.shape[1]
    for i in nb.prange(z0.size):
        z, theta = z0[i], theta0[i]
        z_out[i, 0], theta_out[i, 0] = z, theta
        for j in range(1, samples):
            for _ in range(stride):
                c, s = math.cos(theta), math.sin(theta)
                factor = -c if longitudinal else s
                reading = ak * factor * math.sin(k * (z + offset * c))
                turn = gain * (1.0 if reading > 0.0 else (-1.0 if reading < 0.0 else 0.0))
                z += (speed * c + phase_speed) * dt
                theta += turn * dt
            z_out[i, j], theta_out[i, j] = z, theta


def attractor(theta: np.ndarray, drift: float = 0.25) -> np.ndarray:
    """Which equilibrium each trajectory settled at, from its headings over its final stretch
    ``theta (n, m)``. The swimmer does not come to rest on an equilibrium: sgn switches its turn
    each half wave it crosses, so it swings about it (by about ``Omega`` times half the time a
    wave takes to pass: 0.3 rad at Omega = 1, 1.2 at 3, 4 at 10, where the mean of cos(theta)
    of a swimmer settled upstream is only 0.45-0.75). So it counts as ``upstream`` where it makes
    way toward the source at more than ``drift`` of its speed (the mean of cos(theta)),
    ``downstream`` where it goes the other way as fast, ``neither`` otherwise."""
    mean = np.cos(theta).mean(axis=1)
    return np.where(mean > drift, "upstream", np.where(mean < -drift, "downstream", "neither"))


def basins(swimmer: WaveSwimmer, starts: int = 2000, duration: float = 200.0,
           dt: float = 0.002, seed: int = 0) -> dict[str, float]:
    """Fractions of uniformly random starts (``z`` over a wavelength, ``theta`` over a turn)
    that each equilibrium attracts, judged over the last tenth of ``duration``."""
    rng = np.random.default_rng(seed)
    z0 = rng.uniform(0.0, swimmer.wavelength, starts)
    theta0 = rng.uniform(-math.pi, math.pi, starts)
    _, _, theta = swimmer.integrate(z0, theta0, duration, dt, samples=101)
    settled = attractor(theta[:, -11:])
    return {name: float(np.mean(settled == name)) for name in ATTRACTORS}


def basin_map(offsets: np.ndarray, omegas: np.ndarray, *, reading: str = "transverse",
              sign: int = 1, speed: float = 0.25, starts: int = 1000, duration: float = 200.0,
              trials: int = 2000, seed: int = 0, path: str | Path | None = None,
              progress: bool = True, workers: int | None = None, ray: str | None = None) -> dict:
    """Which equilibrium attracts over a grid of sensor offsets ``l`` (in wavelengths of the
    unit wave) and turn rates ``Omega``, beside the evaluator's success rate in the same wave
    from ``trials`` protocol starts (success: reaching the source, so upstream motion). The
    cells run on ``workers`` processes (None: one per core) or as Ray tasks (``ray``: a Ray
    address); with ``path`` the record is rewritten atomically after each row of ``Omega``,
    and a record made with the same parameters resumes (:func:`analysis.cells.run_cells`)."""
    for omega in omegas:  # refuses a bad parameter before any work
        WaveSwimmer(0.0, float(omega), speed, sign, reading)
    check_ray(ray, workers)
    check_starts(starts, len(omegas), workers, ray)
    parameters = {"offsets": [float(v) for v in offsets], "omegas": [float(v) for v in omegas],
                  "reading": reading, "sign": sign, "speed": speed, "starts": starts,
                  "duration": duration, "trials": trials, "seed": seed,
                  "wave": {"amplitude": 1.0, "wavelength": 1.0, "frequency": 1.0},
                  "attractor": "mean cos(theta) over the last tenth beyond +-0.25"}
    record = resumed_record(path, parameters)
    grid = [{"offset": float(o), "omega": float(w)} for w in omegas for o in offsets]
    job = {"reading": reading, "sign": sign, "speed": speed, "starts": starts,
           "duration": duration, "trials": trials, "seed": seed}
    return run_cells(record, grid, ("omega", "offset"), _run_cells, job, batch=len(offsets),
                     workers=workers, path=path, desc="stability", progress=progress, ray=ray)


def check_starts(starts: int, rows: int, workers: int | None, ray: str | None) -> None:
    """Refuse ``starts`` a cell whose basins would not fit in this machine's memory on the
    processes that run the map's ``rows`` rows of cells at once (:func:`analysis.cells.run_cells`:
    ``workers``, at most one a row; one here where Ray runs them)."""
    processes = 1 if ray is not None else max(1, min(workers or os.cpu_count() or 1, rows))
    check_memory(f"a basin map of {starts:,} starts a cell on {processes} process"
                 f"{'es' if processes > 1 else ''} at once", starts * BASIN_START_BYTES * processes,
                 "the starts (--starts) or the workers (--workers)")


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    """Run ``cells`` (offset, turn rate) in this process: the reduced system's basins and the
    evaluator in the unit wave."""
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.flows import TravelingWave
    from trailtrack.swimmer import Sensor, make_swimmer

    use_threads(job)
    wave = TravelingWave()
    grid = protocol_trials(wave).subset(job["trials"], seed=job["seed"])
    strategy = "excitatory" if job["sign"] > 0 else "inhibitory"
    out = []
    for cell in cells:
        fractions = basins(WaveSwimmer(cell["offset"], cell["omega"], job["speed"], job["sign"],
                                       job["reading"]), job["starts"], job["duration"],
                           seed=job["seed"])
        swimmer = make_swimmer(strategy, Sensor("speed", job["reading"], cell["offset"]),
                               omega=cell["omega"], speed=job["speed"])
        success = evaluate(wave, swimmer, grid, seed=job["seed"], progress=False).success_rate
        out.append({**cell, **fractions, "evaluator_success": success})
    return out


def plot_portraits(out: str | Path, offsets: tuple[float, ...] = (-0.25, 0.0, 0.25), *,
                   omega: float = 1.0, speed: float = 0.25, sign: int = 1,
                   duration: float = 60.0, seed: int = 0) -> dict:
    """Phase portraits on ``(z mod lambda, theta)`` for each offset and both readings (rows),
    with the switching curves ``s = 0`` (where ``dtheta/dt`` changes sign) over the sign of
    ``dtheta/dt``, trajectories after their transients, and beneath them the same swimmers'
    streamwise paths ``x(t)`` in the lab frame; written as PNG to ``out``. Returns the
    figure's parameters and the attractor each plotted trajectory reached."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    n = 12
    z0, theta0 = rng.uniform(0.0, 1.0, n), rng.uniform(-math.pi, math.pi, n)
    zs, thetas = np.meshgrid(np.linspace(0.0, 1.0, 201), np.linspace(-math.pi, math.pi, 201))
    fig, axes = plt.subplots(3, len(offsets), figsize=(4.2 * len(offsets), 10.5),
                             squeeze=False, constrained_layout=True)
    reached: dict[str, list[str]] = {}
    for column, offset in enumerate(offsets):
        for row, reading in enumerate(READINGS):
            swimmer = WaveSwimmer(offset, omega, speed, sign, reading)
            ax = axes[row, column]
            ax.pcolormesh(zs, thetas, swimmer.turn_rate(zs, thetas), cmap="coolwarm",
                          vmin=-3 * omega, vmax=3 * omega, shading="auto")
            ax.contour(zs, thetas, swimmer.reading_at(zs, thetas), levels=[0.0],
                       colors="0.35", linewidths=0.8)
            times, z, theta = swimmer.integrate(z0, theta0, duration, samples=3001)
            late = times > 0.5 * duration  # after the transients
            for i in range(n):
                ax.plot(np.mod(z[i, late], 1.0), np.angle(np.exp(1j * theta[i, late])), ".",
                        ms=0.6, color="k")
            for level in (-math.pi, 0.0, math.pi):
                ax.axhline(level, color="tab:green", lw=0.8, ls="--")
            ax.set(xlim=(0, 1), ylim=(-math.pi, math.pi), xlabel="z mod lambda",
                   ylabel="theta", title=f"{reading}, l = {offset:+g} lambda")
            reached[f"{reading} {offset:+g}"] = [str(a) for a in attractor(theta[:, -300:])]
            if reading == "transverse":  # the physical paths in the wave, lab frame
                x = z - times * 1.0  # x = z - lambda f t
                path_ax = axes[2, column]
                path_ax.plot(times, x.T, lw=0.8)
                path_ax.set(xlabel="t (T)", ylabel="x (L)",
                            title=f"x(t), transverse, l = {offset:+g} lambda")
    fig.suptitle(f"Braitenberg {'excitatory' if sign > 0 else 'inhibitory'} rule in the "
                 f"traveling wave: V = {speed:g}, Omega = {omega:g} (red: turning left)")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return {"offsets": list(offsets), "omega": omega, "speed": speed, "sign": sign,
            "duration": duration, "seed": seed, "attractors": reached}


def plot_basins(record: dict, out: str | Path) -> None:
    """The fraction of starts attracted upstream, and the evaluator's success rate, over the
    ``(l, Omega)`` grid of a :func:`basin_map` record (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = record["parameters"]
    offsets, omegas = np.array(p["offsets"]), np.array(p["omegas"])
    grids = {key: np.full((omegas.size, offsets.size), np.nan)
             for key in ("upstream", "evaluator_success")}
    for cell in record["cells"]:
        i = int(np.argmin(np.abs(omegas - cell["omega"])))
        j = int(np.argmin(np.abs(offsets - cell["offset"])))
        for key, grid in grids.items():
            grid[i, j] = cell[key]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    titles = {"upstream": "reduced system: starts attracted upstream",
              "evaluator_success": "evaluator: success rate"}
    for ax, (key, grid) in zip(axes, grids.items(), strict=True):
        # one row per Omega, evenly drawn whatever its spacing
        image = ax.pcolormesh(offsets, np.arange(omegas.size), grid, vmin=0, vmax=1,
                              cmap="viridis", shading="nearest")
        ax.set_yticks(np.arange(omegas.size), [f"{w:g}" for w in omegas])
        ax.set(xlabel="l / lambda", ylabel="Omega (U / L)", title=titles[key])
    fig.colorbar(image, ax=axes, label="fraction")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def stability_study(out: str | Path, *, offsets: tuple[float, ...] = (-0.25, 0.0, 0.25),
                    omega: float = 1.0, speed: float = 0.25, strategy: str = "excitatory",
                    map_offsets=(-0.75, 0.75), map_omegas=(0.5, 1.0, 2.0, 3.0, 5.0, 10.0),
                    reading: str = "transverse", starts: int = 1000, trials: int = 2000,
                    seed: int = 0, restart: bool = False, progress: bool = True,
                    workers: int | None = None, ray: str | None = None) -> dict:
    """``trailtrack stability``: into the folder ``out``, the phase portraits of the rule
    ``strategy`` at ``offsets`` (``portraits.png``, :func:`plot_portraits`), the basin map over
    ``map_offsets`` by ``map_omegas`` (:func:`basin_map`, resumed from ``stability.json``) with
    the portraits' figures and the attractor counts of their trajectories, and its picture
    (``basins.png``). Offsets in wavelengths of the unit wave; ``restart`` discards an earlier
    ``stability.json``; ``workers`` and ``ray`` run the map's cells (:func:`basin_map`).
    Returns the record."""
    choice("strategy", strategy, ("excitatory", "inhibitory"))
    check_starts(starts, len(map_omegas), workers, ray)
    sign = 1 if strategy == "excitatory" else -1
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    portraits = plot_portraits(out / "portraits.png", offsets, omega=omega, speed=speed,
                               sign=sign, seed=seed)
    path = out / "stability.json"
    if restart:
        path.unlink(missing_ok=True)
    record = basin_map(np.array(map_offsets), np.array(map_omegas), reading=reading, sign=sign,
                       speed=speed, starts=starts, trials=trials, seed=seed, path=path,
                       progress=progress, workers=workers, ray=ray)
    record["portraits"] = {k: v for k, v in portraits.items() if k != "attractors"}
    record["portraits"]["attractors"] = {
        key: {name: names.count(name) for name in sorted(set(names))}
        for key, names in portraits["attractors"].items()}
    write_json(path, record)
    plot_basins(record, out / "basins.png")
    return record


def agreement(record: dict) -> int:
    """The cells of a stability record where the reduced system and the evaluator agree on
    which way the swimmer goes (a majority of starts upstream against a majority success)."""
    return sum((c["upstream"] > 0.5) == (c["evaluator_success"] > 0.5) for c in record["cells"])
