"""The batched evaluation rollout: every trial advanced together until it succeeds or fails.

One decision step of one agent is: read the sensors at the current state and time, let the
controller choose a turn rate (clipped to ``[-Omega, Omega]``), move along the exact arc for
``dt``, then stop if the agent left the flow domain (failure) or crossed the source's trailing edge
streamwise (success). Controllers with a compiled form (the rules, and a trained actor) run
entirely inside one numba kernel, each agent's whole trajectory in registers; any other runs from
Python once per step over all active agents. Both paths call the same compiled sensing,
deciding and stepping functions.

Along successful trajectories the flow agreement ``1/((t_f - t_0) Omega^2) int a omega dt`` and
the thrust parameter ``1/((t_f - t_0) V^2) int (dy/dt - v)^2 dt`` (docs/science.md section 5) are
summed at the start of each decision step, for fields that carry a velocity field.
"""

from __future__ import annotations

import functools
import time
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass

import numpy as np
from tqdm.auto import tqdm

from trailtrack.core.constants import DT, START_Y, TIME_LIMIT
from trailtrack.core.validation import ParameterError, choice, instance
from trailtrack.core.validation import seed as check_seed
from trailtrack.dynamics.delay import DelayLine
from trailtrack.dynamics.protocol import Trials
from trailtrack.dynamics.rollout_cuda import PRECISIONS, check_device, rollout_cuda
from trailtrack.dynamics.rules import (
    INVALID,
    OUTCOMES,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    check_pace,
    check_timing,
    crossing,
    field_geometry,
)
from trailtrack.flows.base import Field
from trailtrack.swimmer.agent import Swimmer
from trailtrack.swimmer.controllers import POLICY
from trailtrack.swimmer.network import HOLD, MAX_INPUTS
from trailtrack.swimmer.sensors import (
    SensorTable,
    check_delays,
    check_offsets,
)
from trailtrack.swimmer.unicycle import wrap_angle


def _bound(sample, velocity):
    """:mod:`dynamics.rollout_kernels` bound to a field's functions."""
    from trailtrack.core.compiled import bound_module

    return bound_module("trailtrack.dynamics.rollout_kernels", sample=sample, velocity=velocity)


@functools.cache
def rollout_kernels(sample, velocity, parallel: bool = True):
    """The compiled rollout and the stepwise batch functions for one field's kernel:
    ``(rollout, sense_batch, advance_batch)``.

    They are :mod:`dynamics.rollout_kernels` bound to the field's functions, which numba then
    inlines into the loops, compiled once per machine and field kind and cached on disk
    (:func:`core.compiled.bound_module`). With ``parallel`` false the batch functions run on
    one core (for batches of a few hundred agents, as in training, starting the worker threads
    costs more than the work).
    """
    kernels = _bound(sample, velocity)
    if parallel:
        return kernels.rollout, kernels.sense_batch, kernels.advance_batch
    return kernels.rollout, kernels.sense_batch_serial, kernels.advance_batch_serial


class Outcomes(ABC):
    """What every evaluation result shares: per-trial outcome codes (indexing
    :data:`OUTCOMES`) and step counts, their counts, and the record a results file holds.

    ``parameters`` say what ran and the results what came of it, the same bits on every run;
    the wall times (``wall_time_s``, the rollout; ``compile_s``, compiling its kernels, None
    where nothing compiles) are measurements of one machine, kept apart in :meth:`timing`."""

    trials: Trials
    outcome: np.ndarray
    steps: np.ndarray
    parameters: dict
    wall_time_s: float
    compile_s: float | None

    @property
    def success(self) -> np.ndarray:
        return self.outcome == SUCCESS

    @property
    def success_rate(self) -> float:
        return float(self.success.mean())

    @property
    def agent_steps(self) -> int:
        return int(self.steps.sum())

    def outcome_counts(self) -> dict:
        """Success rate, trial and outcome counts and agent-steps."""
        counts = np.bincount(self.outcome, minlength=len(OUTCOMES))
        return {
            "success_rate": self.success_rate,
            "n_trials": len(self.trials),
            "n_success": int(counts[SUCCESS]),
            "outcomes": {name: int(counts[i]) for i, name in enumerate(OUTCOMES)},
            "agent_steps": self.agent_steps,
        }

    @abstractmethod
    def summary(self) -> dict:
        """The result's statistics, JSON-ready."""

    def timing(self) -> dict:
        """The wall times of this run: the rollout's (compilation excluded), its agent-steps
        per second and the kernels' compilation (None where nothing compiles)."""
        return {
            "wall_time_s": self.wall_time_s,
            "agent_steps_per_s": self.agent_steps / self.wall_time_s if self.wall_time_s else None,
            "compile_s": self.compile_s,
        }

    def record(self) -> dict:
        """Everything a results file holds: headline figures, parameters and summary (the same
        for the same run anywhere) and, apart from them, the ``timing`` of this run."""
        return {
            "success_rate": self.success_rate,
            "n_trials": len(self.trials),
            "agent_steps": self.agent_steps,
            "parameters": self.parameters,
            "summary": self.summary(),
            "timing": self.timing(),
        }


@dataclass
class Evaluation(Outcomes):
    """Per-trial results of a rollout, with the parameters that produced them.

    ``outcome`` codes index :data:`OUTCOMES`; ``arrival_time`` (``t_f - t_0``), ``terminal_y`` and
    the flow parameters are NaN for trials that did not succeed (and the flow parameters for
    fields without a velocity field).
    """

    trials: Trials
    outcome: np.ndarray
    steps: np.ndarray
    arrival_time: np.ndarray
    terminal_y: np.ndarray
    final_x: np.ndarray
    final_y: np.ndarray
    flow_agreement: np.ndarray
    thrust: np.ndarray
    period: float
    parameters: dict
    wall_time_s: float
    paths: np.ndarray | None = None
    """Positions at every decision step, ``(steps + 1, N, 2)``, NaN once done (if recorded)."""
    compile_s: float | None = None

    def summary(self) -> dict:
        """Success rate, outcome counts, and means and histograms over successful trials."""
        ok = self.success
        arrival = self.arrival_time[ok] / self.period
        terminal = self.terminal_y[ok]
        summary = {
            **self.outcome_counts(),
            "arrival_time_periods": statistics(arrival),
            "terminal_y": statistics(terminal),
            "terminal_abs_y_mean": finite_mean(np.abs(terminal)),
            "flow_agreement_mean": finite_mean(self.flow_agreement[ok]),
            "thrust_mean": finite_mean(self.thrust[ok]),
            "histograms": {
                "terminal_y": histogram(terminal, 32, (-START_Y, START_Y)),
                "arrival_time_periods": histogram(arrival, 40, None),
            },
        }
        return summary


def finite_mean(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else None


def statistics(values: np.ndarray) -> dict:
    if values.size == 0:
        return {"mean": None, "median": None, "std": None}
    return {"mean": float(values.mean()), "median": float(np.median(values)),
            "std": float(values.std())}


def histogram(values: np.ndarray, bins: int, limits: tuple[float, float] | None) -> dict:
    if values.size == 0:
        return {"counts": [], "edges": []}
    if limits is None:
        limits = (0.0, float(values.max()) or 1.0)
    lo, hi = limits
    counts, edges = np.histogram(np.clip(values, lo, hi), bins=bins, range=limits)
    return {"counts": counts.tolist(), "edges": edges.tolist()}


def evaluate(
    field: Field,
    swimmer: Swimmer,
    trials: Trials,
    *,
    dt: float = DT,
    time_limit: float = TIME_LIMIT,
    seed: int = 0,
    progress: bool = True,
    compiled: bool | None = None,
    record_paths: bool = False,
    flow_parameters: bool = True,
    hold_when_blank: bool = False,
    device: str = "cpu",
    precision: str = "float64",
) -> Evaluation:
    """Roll out ``swimmer`` from every trial in ``field``.

    Args:
        dt: decision step in periods T of the field (default 0.05), in (0, 1].
        time_limit: time limit of each trial in periods T (default 200).
        seed: seed of the sensors' noise.
        progress: show a progress bar.
        compiled: run the controller inside the compiled kernel (default: whenever it has a
            compiled form, ``code`` and ``params``, and no paths are recorded); ``False`` steps
            it from Python.
        record_paths: keep every agent's position at every step (memory grows as steps x N).
        flow_parameters: integrate the flow agreement and thrust parameters (fields with a
            velocity field only); studies that need only the outcomes turn it off, which
            saves sampling the velocity at every step.
        hold_when_blank: a swimmer whose every reading is exactly zero does not turn, whatever
            its controller asks (the study's code; :class:`dynamics.protocol.Protocol`). The
            compiled rules give no turn there anyway; a compiled actor is held in the kernel.
        device: ``cpu``, or ``cuda`` to run the compiled rollout on an NVIDIA GPU
            (:mod:`dynamics.rollout_cuda`; the compiled rules only).
        precision: how the field's arrays are held on the GPU, ``float64`` or ``float32``
            (half the memory; the arithmetic stays float64). The CPU reads them as stored.
    """
    step, max_steps, table = _prepare(field, swimmer, trials, dt, time_limit)
    seed = check_seed(seed)
    compiled = _kernel_choice(swimmer, compiled, record_paths, device, precision)

    with_velocity = field.has_velocity and flow_parameters

    def run(batch: Trials, n_steps: int, show: bool, record: list | None = None):
        if compiled:
            return _run_compiled(field, swimmer, batch, table, step, n_steps, seed, show,
                                 with_velocity, hold_when_blank, device, precision)
        return _run_stepwise(field, swimmer, batch, table, step, n_steps, seed, show, record,
                             with_velocity, hold_when_blank)

    start = time.perf_counter()
    run(trials.take(slice(0, 1)), 1, False)  # compiles the kernels, so wall_time_s excludes it
    compile_s = time.perf_counter() - start
    record: list[np.ndarray] | None = [] if record_paths else None
    start = time.perf_counter()
    columns = run(trials, max_steps, progress, record)
    wall = time.perf_counter() - start
    paths = np.stack(record) if record_paths else None
    outcome, steps, elapsed, x_end, y_end, agreement, thrust = columns
    _check_invalid(field, swimmer, trials, outcome, x_end, y_end, elapsed)
    ok = outcome == SUCCESS
    with np.errstate(invalid="ignore", divide="ignore"):
        duration = steps * step
        flow_ok = ok & with_velocity
        agreement = np.where(flow_ok, agreement / (duration * swimmer.omega**2), np.nan)
        thrust = np.where(flow_ok, thrust / (duration * swimmer.speed**2), np.nan)
    parameters = {
        "field": field.describe(),
        "swimmer": describe_swimmer(swimmer),
        "dt_periods": dt,
        "time_limit_periods": time_limit,
        "seed": seed,
        "kernel": "compiled" if compiled else "stepwise",
        "flow_parameters": with_velocity,
        "hold_when_blank": hold_when_blank,
    }
    if device != "cpu":
        parameters.update(device=device, precision=precision)
    return Evaluation(
        trials=trials,
        outcome=outcome,
        steps=steps,
        arrival_time=np.where(ok, elapsed, np.nan),
        terminal_y=np.where(ok, y_end, np.nan),
        final_x=x_end,
        final_y=y_end,
        flow_agreement=agreement,
        thrust=thrust,
        period=field.period,
        parameters=parameters,
        wall_time_s=wall,
        paths=paths,
        compile_s=compile_s,
    )


def _kernel_choice(swimmer: Swimmer, compiled: bool | None, record_paths: bool, device: str,
                   precision: str) -> bool:
    """Whether the controller runs in the compiled kernel, refusing what cannot run as
    asked."""
    choice("precision", precision, PRECISIONS)
    code = compiled_code(swimmer)
    form, rule = code is not None, code is not None and code != POLICY
    if device == "cuda" and (compiled is False or not rule or record_paths):
        raise ParameterError("device cuda runs compiled rules only, without recorded paths; "
                             "evaluate trained policies, other Python controllers and paths "
                             "on device cpu")
    check_device(device)
    if compiled is None:
        compiled = form and not record_paths
    if compiled and not form:
        raise ParameterError(
            f"controller {type(swimmer.controller).__name__} has no compiled form; "
            "use compiled=False"
        )
    if compiled and record_paths:
        raise ParameterError("paths are recorded by the stepwise rollout; use compiled=False")
    return compiled


def compiled_code(swimmer: Swimmer) -> int | None:
    """The code of the swimmer's compiled controller (``swimmer.controllers``), None if it has
    no compiled form or reads more than the kernel's lanes hold."""
    code = getattr(swimmer.controller, "code", None)
    return code if code is not None and len(swimmer.sensors) <= MAX_INPUTS else None


def describe_swimmer(swimmer: Swimmer) -> dict:
    """The swimmer's parameters, JSON-ready."""
    controller = swimmer.controller
    described = getattr(controller, "describe", None)
    return {
        "speed": swimmer.speed,
        "omega": swimmer.omega,
        "turning_radius": swimmer.turning_radius,
        "controller": described() if described else {"name": type(controller).__name__},
        "sensors": [asdict(s) for s in swimmer.sensors],
    }


def _check_time_span(field: Field, trials: Trials, duration: float) -> None:
    span = field.time_span
    if span is None:
        return
    first, last = float(trials.phase.min()), float(trials.phase.max()) + duration
    if first < span[0] or last > span[1]:
        raise ParameterError(
            f"{type(field).__name__} is defined for t in [{span[0]:g}, {span[1]:g}] but the "
            f"trials need [{first:g}, {last:g}]; build the field with a longer duration or "
            "shorten the time limit"
        )


def _check_invalid(field, swimmer, trials, outcome, x_end, y_end, elapsed) -> None:
    bad = np.flatnonzero(outcome == INVALID)
    if bad.size:
        i = bad[0]
        quantities = ", ".join(sorted({s.quantity for s in swimmer.sensors}))
        raise ParameterError(
            f"{type(field).__name__} returned NaN or infinity for {quantities} in {bad.size} "
            f"trials (first: trial {trials.trial_id[i]}, agent at x={x_end[i]:.4g}, "
            f"y={y_end[i]:.4g}, t={trials.phase[i] + elapsed[i]:.4g}); check the field's data"
        )


def _run_compiled(field, swimmer, trials, table, step, max_steps, seed, progress, with_velocity,
                  hold_when_blank=False, device="cpu", precision="float64"):
    k = field.kernel
    controller = swimmer.controller
    code, params = controller.code, controller.params
    if code == POLICY and hold_when_blank:
        params = params.copy()
        params[HOLD] = 1.0
    if device == "cuda":  # one launch: the slowest trial sets the time, so chunks would add up
        with tqdm(total=len(trials), unit="trial", desc="evaluate (cuda)",
                  disable=not progress) as bar:
            columns = rollout_cuda(
                _bound(k.sample, k.velocity).run_trial, field, with_velocity,
                (trials.x, trials.y, trials.heading, trials.phase, trials.trial_id),
                (table.offset, table.quantity, table.reading, table.threshold, table.noise,
                 table.delay_steps), (code, params), swimmer.speed,
                swimmer.omega, step, max_steps, field_geometry(field), seed, precision)
            bar.update(len(trials))
        return columns
    rollout = _bound(k.sample, k.velocity).rollout_policy if code == POLICY else \
        rollout_kernels(k.sample, k.velocity)[0]
    n = len(trials)
    chunk = max(4096, -(-n // 10))  # ten updates of the progress bar
    parts = []
    with tqdm(total=n, unit="trial", desc="evaluate", disable=not progress) as bar:
        for lo in range(0, n, chunk):
            part = trials.take(slice(lo, lo + chunk))
            parts.append(rollout(
                with_velocity, k.params, k.data,
                part.x, part.y, part.heading, part.phase, part.trial_id,
                table.offset, table.quantity, table.reading, table.threshold, table.noise,
                table.delay_steps, code, params, swimmer.speed,
                swimmer.omega, step, max_steps, *field_geometry(field), seed,
            ))  # fmt: skip
            bar.update(len(part))
    return tuple(np.concatenate(column) for column in zip(*parts, strict=True))


def _run_stepwise(field, swimmer, trials, table, step, max_steps, seed, progress,
                  record: list | None, with_velocity: bool, hold_when_blank: bool = False):
    k = field.kernel
    _, sense_batch, advance_batch = rollout_kernels(k.sample, k.velocity)
    n = len(trials)
    x, y, t = trials.x.copy(), trials.y.copy(), trials.phase.copy()
    theta = np.array([wrap_angle(h) for h in trials.heading])
    cos_theta, sin_theta = np.cos(theta), np.sin(theta)
    delay_line = DelayLine(table.delay_steps, n)
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end = np.empty(n), np.empty(n), np.empty(n)
    agreement, thrust = np.zeros(n), np.zeros(n)
    active = np.arange(n)
    geometry = field_geometry(field)
    start = time.perf_counter()
    with tqdm(total=max_steps, unit="step", desc="evaluate", disable=not progress) as bar:
        if record is not None:
            record.append(np.column_stack([x, y]))
        for step_index in range(max_steps):
            if not active.size:
                break
            a_x, a_y, a_theta, a_t = x[active], y[active], theta[active], t[active]
            a_cos, a_sin = cos_theta[active], sin_theta[active]
            raw, impaired = sense_batch(
                k.params, k.data, a_x, a_y, a_cos, a_sin, a_t, trials.trial_id[active],
                np.full(active.size, step_index), table.offset, table.quantity, table.reading,
                table.threshold, table.noise, seed,
            )
            readings = delay_line.push(impaired, step_index, active)
            invalid = ~np.isfinite(raw).all(axis=1)
            turn_rate = np.asarray(swimmer.controller(readings), dtype=np.float64).reshape(-1)
            if turn_rate.shape != (active.size,) or not np.isfinite(turn_rate[~invalid]).all():
                raise ParameterError(
                    f"the controller must return {active.size} finite turn rates "
                    f"(got shape {turn_rate.shape})"
                )
            if hold_when_blank:
                turn_rate = np.where((readings == 0.0).all(axis=1), 0.0, turn_rate)
            x_new, y_new, theta_new, cos_new, sin_new, status, fraction, agree, push = (
                advance_batch(
                    with_velocity, k.params, k.data, a_x, a_y, a_theta, a_cos, a_sin,
                    a_t, np.nan_to_num(turn_rate), swimmer.speed, swimmer.omega, step, *geometry,
                )
            )
            status[invalid] = INVALID
            x_new[invalid], y_new[invalid], theta_new[invalid] = (
                a_x[invalid], a_y[invalid], a_theta[invalid])
            moved = ~invalid
            agreement[active] += np.where(moved, agree, 0.0)
            thrust[active] += np.where(moved, push, 0.0)
            steps[active] += moved
            if record is not None:
                frame = np.full((n, 2), np.nan)
                frame[active] = np.column_stack([x_new, y_new])
                record.append(frame)
            done = status != RUNNING
            finished = active[done]
            success = status[done] == SUCCESS
            frac = np.where(success, fraction[done], 1.0)
            outcome[finished] = status[done]
            elapsed[finished] = (steps[finished] - 1.0 + frac) * step
            y_end[finished] = np.where(success, crossing(a_y[done], y_new[done], frac),
                                       y_new[done])
            x_end[finished] = np.where(success, geometry[0], x_new[done])
            x[active], y[active], theta[active] = x_new, y_new, theta_new
            cos_theta[active], sin_theta[active] = cos_new, sin_new
            t[active] += step
            active = active[~done]
            bar.set_postfix_str(f"{n - active.size:,}/{n:,} trials ended", refresh=False)
            bar.update()
            if progress and step_index + 1 == FORESIGHT_STEPS:
                _say_if_long(bar, time.perf_counter() - start, max_steps, n)
        elapsed[active] = steps[active] * step
        x_end[active], y_end[active] = x[active], y[active]
        bar.update(bar.total - bar.n)  # the decisions no trial needed
    return outcome, steps, elapsed, x_end, y_end, agreement, thrust


FORESIGHT_STEPS = 20
"""Decisions of a stepwise run after which it says how long it may take, if long."""


def _say_if_long(bar, elapsed_s: float, max_steps: int, n: int) -> None:
    """Under the progress bar: the longest the run may take, if over a minute (every decision
    so far took all trials; those that end early shorten it)."""
    longest = elapsed_s / FORESIGHT_STEPS * max_steps
    if longest > 60.0:
        bar.write(f"a controller that runs from Python steps all {n:,} trials one decision at "
                  f"a time: up to {max_steps:,} decisions, about {longest / 60:.0f} min here at "
                  "most (trials that end early shorten it; fewer trials run faster)")


def _prepare(field: Field, swimmer: Swimmer, trials: Trials, dt: float, time_limit: float):
    """Check the run's parameters; return the step (time units), step count and sensor table."""
    instance("field", field, Field, "a flows.base.Field, e.g. "
             "flows.named.build_field('traveling-wave')")
    instance("swimmer", swimmer, Swimmer, "a swimmer.agent.Swimmer, e.g. "
             "swimmer.agent.make_swimmer(...)")
    instance("trials", trials, Trials, "a dynamics.protocol.Trials, e.g. "
             "protocol_trials(field)")
    check_timing(dt, time_limit)
    if not len(trials):
        raise ParameterError("there are no trials to evaluate")
    step = dt * field.period
    check_pace(step, swimmer.speed, field.period)
    max_steps = round(time_limit / dt)
    _check_time_span(field, trials, max_steps * step)
    check_delays(swimmer.sensors, time_limit * field.period)
    check_offsets(swimmer.sensors, field.bounds.xmax - field.bounds.xmin)
    quantities = [field.quantity_id(s.quantity) for s in swimmer.sensors]
    return step, max_steps, SensorTable.build(swimmer.sensors, quantities, step)
