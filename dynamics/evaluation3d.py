"""The 3D agent (docs/science.md section 3) and its batched evaluation: 90,000 random starts
(docs/science.md section 5).

The agent swims at speed ``V`` along ``t = (cos psi cos theta, sin psi cos theta, -sin theta)``
(pitch ``theta``, yaw ``psi``, roll ``phi = 0``). One sensor at ``x + l t`` samples the field's
gradient and reads it twice, across the body in the horizontal, ``n . grad g`` with
``n = (-sin psi, cos psi, 0)``, and along the binormal, ``b . grad g`` with
``b = (cos psi sin theta, sin psi sin theta, cos theta)``. The excitatory rule turns
``dpsi/dt = Omega sgn(n . grad g)`` and ``dtheta/dt = -Omega sgn(b . grad g)`` (both toward the
stronger signal: the nose rises, ``theta`` falls, when ``g`` grows along ``b``); the inhibitory
rule flips both signs. Both are the 2D Braitenberg rule (:func:`swimmer.controllers.control`)
applied to the two readings.

The rates are held over each decision step ``dt``, and the step is integrated exactly. With the
pitch rate 0 the path is a helix, the horizontal arc of :mod:`swimmer.unicycle` at the ground
speed ``V cos theta`` while ``z`` changes at ``-V sin theta``; with ``theta = 0`` it is the very
arc, and the same floating-point operations, of the 2D evaluator, so an agent that starts level in
a field uniform in z follows the 2D trajectory exactly. Otherwise the tangent's components are
sums of sines and cosines of ``psi + theta``, ``psi - theta`` and ``theta``, each linear in time,
so each integrates in closed form like an arc (:func:`turn_move`). So there are no substeps and
no truncation error, only round-off: the agent keeps the cosines and sines of its angles and
rotates them by each step's turn (the rules turn at 0 or +-Omega, so the few half-turns and chords
a step needs are computed once per run), which lets them drift from unit length by about 1e-16 a
step, as in 2D.

Each agent's whole trajectory runs in registers inside one numba kernel, parallel over agents, with
the outcome codes and goal-line crossing of :mod:`dynamics.evaluation`: success when the centre
reaches the source streamwise (``x >= source x``) within the time limit without leaving the box.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numba as nb
import numpy as np
from tqdm.auto import tqdm

from trailtrack.core.constants import DT, OMEGA, SPEED, START_X, START_Y, TIME_LIMIT
from trailtrack.core.validation import ParameterError, choice, finite, finite_array, positive
from trailtrack.core.validation import seed as check_seed
from trailtrack.dynamics.evaluation import Outcomes, finite_mean, histogram, statistics
from trailtrack.dynamics.rules import (
    INVALID,
    SUCCESS,
    check_timing,
)
from trailtrack.flows.volume import VolumeField
from trailtrack.swimmer.controllers import Braitenberg
from trailtrack.swimmer.unicycle import arc_chord

FULL_TRIALS_3D = 90_000
STRATEGIES_3D = ("excitatory", "inhibitory")
PATH_TRIALS = 40
"""How many trials' paths ``record_paths`` keeps by default (the first ones: the starts are
random)."""


@nb.njit(cache=True, error_model="numpy")
def turn_constants(omega, speed, dt):
    """What :func:`turn_move` needs, computed once: the cosine and sine of the half-turn
    ``Omega dt / 2`` and the chords ``V dt sinc(m Omega dt / 2)`` of arcs turning at
    ``m Omega``, ``m = 0, 1, 2``."""
    chord1, cos_half, sin_half = arc_chord(omega, speed, dt)
    chord2, _, _ = arc_chord(2.0 * omega, speed, dt)
    return cos_half, sin_half, (speed * dt, chord1, chord2)


@nb.njit(cache=True, error_model="numpy")
def turn_move(x, y, z, cos_theta, sin_theta, cos_psi, sin_psi, pitch_sign, yaw_sign,
              cos_half, sin_half, chords):
    """One exact step at pitch rate ``pitch_sign Omega`` and yaw rate ``yaw_sign Omega``
    (signs -1, 0 or 1) held: the new position and the cosines and sines of the new angles.

    ``cos psi cos theta = (cos(psi + theta) + cos(psi - theta)) / 2`` and likewise for ``y``,
    and ``z`` moves as ``-sin theta``; each angle is linear in time, so each term integrates to
    an arc's chord (:func:`swimmer.unicycle.arc_chord`) in the direction of the angle at
    mid-step. The angles are rotated by their half-turns rather than recomputed, as in
    :func:`swimmer.unicycle.arc_move`: no transcendental call at all.
    """
    pitch_cos, pitch_sin = (cos_half if pitch_sign else 1.0), pitch_sign * sin_half
    yaw_cos, yaw_sin = (cos_half if yaw_sign else 1.0), yaw_sign * sin_half
    cos_t = cos_theta * pitch_cos - sin_theta * pitch_sin  # the angles at mid-step
    sin_t = sin_theta * pitch_cos + cos_theta * pitch_sin
    cos_p = cos_psi * yaw_cos - sin_psi * yaw_sin
    sin_p = sin_psi * yaw_cos + cos_psi * yaw_sin
    plus = 0.5 * chords[int(abs(yaw_sign + pitch_sign))]
    minus = 0.5 * chords[int(abs(yaw_sign - pitch_sign))]
    cc, ss, sc, cs = cos_p * cos_t, sin_p * sin_t, sin_p * cos_t, cos_p * sin_t
    return (
        x + plus * (cc - ss) + minus * (cc + ss),
        y + plus * (sc + cs) + minus * (sc - cs),
        z - chords[int(abs(pitch_sign))] * sin_t,
        cos_t * pitch_cos - sin_t * pitch_sin,
        sin_t * pitch_cos + cos_t * pitch_sin,
        cos_p * yaw_cos - sin_p * yaw_sin,
        sin_p * yaw_cos + cos_p * yaw_sin,
    )


@functools.cache
def rollout_kernel_3d(sample):
    """The compiled 3D rollout bound to one volume field's ``sample``
    (:mod:`dynamics.rollout3d_kernels`, cached on disk; see
    :func:`dynamics.evaluation.rollout_kernels`)."""
    from trailtrack.core.compiled import bound_module

    return bound_module("trailtrack.dynamics.rollout3d_kernels", sample=sample).rollout


@dataclass(frozen=True)
class Trials3D:
    """Initial conditions of 3D trials: position, pitch ``theta``, yaw ``psi`` and wake phase."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.x)
        for name in ("x", "y", "z", "theta", "psi", "phase"):
            values = finite_array(f"trial {name}", getattr(self, name))
            if values.shape != n or values.ndim != 1:
                raise ParameterError(f"trial {name} must be a 1-D array like x, shape {n} "
                                     f"(got {values.shape})")
            object.__setattr__(self, name, np.ascontiguousarray(values))

    def __len__(self) -> int:
        return self.x.size

    def take(self, index) -> Trials3D:
        """The trials at ``index``."""
        return Trials3D(self.x[index], self.y[index], self.z[index], self.theta[index],
                        self.psi[index], self.phase[index])


def random_starts_3d(field: VolumeField, n: int = FULL_TRIALS_3D, seed: int = 0,
                     length: float = 1.0) -> Trials3D:
    """``n`` random initial conditions (docs/science.md section 5, 3D), seeded: positions uniform
    over the box ``L`` to ``9.8 L`` downstream of the source and ``+-1.6 L`` across in y and in z
    (the 2D protocol's region, extended across z), headings uniform on the sphere (yaw uniform in
    ``[0, 2 pi)``, ``sin theta`` uniform in ``[-1, 1]``: no direction favoured, as the 2D
    protocol favours no heading) and wake phases uniform in ``[0, T)``."""
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ParameterError(f"number of trials must be a whole number >= 1 (got {n})")
    positive("body length L", length)
    rng = np.random.default_rng(check_seed(seed))
    sx, sy, sz = field.source
    n = int(n)
    x = sx - length * rng.uniform(*START_X, n)
    y = sy + length * rng.uniform(-START_Y, START_Y, n)
    z = sz + length * rng.uniform(-START_Y, START_Y, n)
    theta = np.arcsin(rng.uniform(-1.0, 1.0, n))
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    phase = rng.uniform(0.0, field.period, n)
    far, near = START_X[1] * length, START_X[0] * length
    across = START_Y * length
    corners = np.array([[sx - far, sy - across, sz - across],
                        [sx - near, sy + across, sz + across]])
    if not field.bounds.contains(corners).all():
        raise ParameterError(f"the start region (x in [{corners[0, 0]:g}, {corners[1, 0]:g}], "
                             f"y and z within 1.6 L of the source) does not fit in the field's "
                             f"domain {field.bounds.as_tuple()}")
    return Trials3D(x, y, z, theta, psi, phase)


@dataclass
class Evaluation3D(Outcomes):
    """Per-trial results of a 3D rollout, with the parameters that produced them.

    ``outcome`` codes index :data:`trailtrack.dynamics.rules.OUTCOMES`; ``arrival_time``
    (``t_f - t_0``) and the terminal ``y`` and ``z`` (where the centre crossed the goal plane)
    are NaN for trials that did not succeed.
    """

    trials: Trials3D
    outcome: np.ndarray
    steps: np.ndarray
    arrival_time: np.ndarray
    terminal_y: np.ndarray
    terminal_z: np.ndarray
    final_position: np.ndarray
    period: float
    parameters: dict
    wall_time_s: float
    paths: np.ndarray | None = None
    """Positions of the first trials at every decision step, ``(steps + 1, n, 3)``, NaN once
    done (if recorded)."""
    compile_s: float | None = None

    def summary(self) -> dict:
        """Success rate, outcome counts, and statistics and histograms over successful trials."""
        ok = self.success
        arrival = self.arrival_time[ok] / self.period
        y, z = self.terminal_y[ok], self.terminal_z[ok]
        return {
            **self.outcome_counts(),
            "arrival_time_periods": statistics(arrival),
            "terminal_y": statistics(y),
            "terminal_z": statistics(z),
            "terminal_radius_mean": finite_mean(np.hypot(y, z)),
            "histograms": {
                "terminal_y": histogram(y, 32, (-START_Y, START_Y)),
                "terminal_z": histogram(z, 32, (-START_Y, START_Y)),
                "arrival_time_periods": histogram(arrival, 40, None),
            },
        }


_METHOD = {
    "starts": ("random: x from L to 9.8 L downstream, y and z within 1.6 L of the source, "
               "headings uniform on the sphere, phases uniform in [0, T)"),
    "integration": "exact for rates held over each step (closed form)",
    "kernel": "compiled 3D",
}
"""How every 3D evaluation starts and integrates, as its record states it."""


def _describe_agent(strategy: str, speed: float, rule: Braitenberg, quantity: str,
                    offset: float) -> dict:
    return {"body": "3D kinematic swimmer (pitch and yaw, no roll)", "strategy": strategy,
            "speed": speed, "omega": rule.omega, "turning_radius": speed / rule.omega,
            "sensor": {"quantity": quantity, "offset": offset,
                       "readings": ["n . grad g (yaw)", "b . grad g (pitch)"]}}


def _run_in_chunks(run, trials: Trials3D, max_steps: int, paths: np.ndarray, progress: bool):
    """Compile on one trial (so the wall time excludes it), then run every trial in chunks,
    the first recording ``paths``; returns the joined columns, compile and wall times."""
    no_paths = np.empty((0, 1, 3))
    start = time.perf_counter()
    run(trials.take(slice(0, 1)), 1, no_paths)
    compile_s = time.perf_counter() - start
    n = len(trials)
    chunk = max(4096, paths.shape[0], -(-n // 50))
    parts = []
    start = time.perf_counter()
    with tqdm(total=n, unit="trial", desc="evaluate 3D", disable=not progress) as bar:
        for lo in range(0, n, chunk):
            part = trials.take(slice(lo, lo + chunk))
            parts.append(run(part, max_steps, paths if lo == 0 else no_paths))
            bar.update(len(part))
    wall = time.perf_counter() - start
    columns = tuple(np.concatenate(c) for c in zip(*parts, strict=True))
    return columns, compile_s, wall


def evaluate_3d(
    field: VolumeField,
    strategy: str = "excitatory",
    offset: float = -0.25,
    omega: float = OMEGA,
    speed: float = SPEED,
    trials: int | Trials3D = FULL_TRIALS_3D,
    dt: float = DT,
    time_limit: float = TIME_LIMIT,
    seed: int = 0,
    progress: bool = True,
    record_paths: bool = False,
    path_trials: int = PATH_TRIALS,
    quantity: str | None = None,
) -> Evaluation3D:
    """Roll out the 3D agent from every trial in ``field``.

    Args:
        strategy: ``excitatory`` or ``inhibitory``.
        offset: sensor position ``l`` along the body, in L (negative: behind the centre).
        omega: maximum turn rate ``Omega``, in U/L, of both pitch and yaw.
        speed: swimming speed ``V``, in U.
        trials: a number of random starts (:func:`random_starts_3d`, seeded by ``seed``) or
            the starts themselves.
        seed: seed of the random starts (recorded either way).
        dt: decision step in periods T of the field (default 0.05), in (0, 1].
        time_limit: time limit of each trial in periods T (default 200).
        progress: show a progress bar.
        record_paths: keep the positions of the first ``path_trials`` trials (default 40) at
            every step.
        quantity: the sensed quantity (default: the field's first).
    """
    choice("strategy", strategy, STRATEGIES_3D)
    rule = Braitenberg(omega, excitatory=strategy == "excitatory")
    offset = finite("sensor offset l", offset)
    positive("swimming speed V", speed)
    check_timing(dt, time_limit)
    seed = check_seed(seed)
    if isinstance(path_trials, bool) or int(path_trials) != path_trials or path_trials < 1:
        raise ParameterError(f"path trials must be a whole number >= 1 (got {path_trials})")
    quantity = quantity or field.quantities[0]
    q = field.quantity_id(quantity)
    if not isinstance(trials, Trials3D):
        trials = random_starts_3d(field, trials, seed)
    step = dt * field.period
    max_steps = round(time_limit / dt)
    k = field.kernel
    rollout = rollout_kernel_3d(k.sample)
    b = field.bounds
    geometry = (field.source[0], b.xmin, b.xmax, b.ymin, b.ymax, b.zmin, b.zmax)
    n_paths = min(int(path_trials), len(trials)) if record_paths else 0

    def run(batch: Trials3D, n_steps: int, paths: np.ndarray):
        return rollout(k.params, k.data, batch.x, batch.y, batch.z, batch.theta, batch.psi,
                       batch.phase, offset, q, rule.params, speed, step, n_steps, *geometry,
                       paths)

    paths = np.full((n_paths, max_steps + 1, 3), np.nan)
    columns, compile_s, wall = _run_in_chunks(run, trials, max_steps, paths, progress)
    outcome, steps, elapsed, x_end, y_end, z_end = columns
    bad = np.flatnonzero(outcome == INVALID)
    if bad.size:
        i = bad[0]
        raise ParameterError(
            f"{type(field).__name__} returned NaN or infinity for {quantity} in {bad.size} "
            f"trials (first: trial {i}, agent at ({x_end[i]:.4g}, {y_end[i]:.4g}, "
            f"{z_end[i]:.4g}), t={trials.phase[i] + elapsed[i]:.4g}); check the field's data"
        )
    ok = outcome == SUCCESS
    parameters = {
        "field": field.describe(),
        "agent": _describe_agent(strategy, speed, rule, quantity, offset),
        "dt_periods": dt,
        "time_limit_periods": time_limit,
        "seed": seed,
        **_METHOD,
    }
    return Evaluation3D(
        trials=trials,
        outcome=outcome,
        steps=steps,
        arrival_time=np.where(ok, elapsed, np.nan),
        terminal_y=np.where(ok, y_end, np.nan),
        terminal_z=np.where(ok, z_end, np.nan),
        final_position=np.column_stack([x_end, y_end, z_end]),
        period=field.period,
        parameters=parameters,
        wall_time_s=wall,
        paths=np.moveaxis(paths, 0, 1) if record_paths else None,
        compile_s=compile_s,
    )
