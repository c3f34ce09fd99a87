"""The evaluation protocol for a swimmer described by its options (as ``trailtrack evaluate`` and
``trailtrack evaluate3d`` take them): a named field, a named strategy on one sensor (or a trained
policy), the unicycle or the MuJoCo fish; the record, with the options that made it, and
optionally a picture of sampled trajectories.

Sensed quantity and reading default as in the task suite (:func:`swimmer.agent.default_quantity`,
:func:`swimmer.agent.default_reading`); offsets are in body lengths ``L`` or the field's
wavelength ``lambda``; times (``dt``, ``time_limit``, ``delay``, ``tau``) in periods T. The
protocol (:data:`dynamics.protocol.PROTOCOLS`) sets the domain, the starts, and the decision step
and time limit that ``dt`` and ``time_limit`` leave unset.
"""

from __future__ import annotations

from pathlib import Path

from trailtrack.core.constants import DT, FISH_CONTROL_TIMESTEP, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.validation import (
    ParameterError,
    choice,
    non_negative,
    output_file,
    swimming_speed,
    turn_rate,
)
from trailtrack.swimmer.agent import default_quantity, default_reading


def evaluate_named(flow: str | None = None, *, policy: str | Path | None = None,
                   agent: str = "unicycle", quantity: str | None = None,
                   reading: str | None = None, strategy: str = "excitatory",
                   offset: float = -0.25, offset_units: str = "L", omega: float = OMEGA,
                   speed: float = SPEED, dt: float | None = None,
                   time_limit: float | None = None, protocol: str = "text",
                   threshold: float = 0.0, noise: float = 0.0, delay: float = 0.0,
                   tau: float = 0.25, gain: float = 1.0, trials: int | None = None,
                   seed: int = 0, amplitude: float = 1.0, wavelength: float = 1.0,
                   frequency: float = 1.0, plot: str | Path | None = None,
                   plot_trials: int = 40, threads: int | None = None,
                   progress: bool = True, trust_pickle: bool = False, device: str = "cpu",
                   precision: str = "float64") -> dict:
    """The protocol's record (:meth:`dynamics.evaluation.Evaluation.record`) for the swimmer of
    these options in the field ``flow`` (``flows.named.build_field``'s name; the traveling
    wave's ``amplitude``, ``wavelength`` and ``frequency``; default: the policy's training field,
    else the shipped wake), on ``trials`` protocol trials drawn at random (None: all), with the
    options under ``parameters.command``. With ``plot``, a sample of ``plot_trials`` trajectories
    is drawn there (the unicycle only). ``trust_pickle``: as
    :func:`train.policy.load_weights`. ``device`` and ``precision``: as
    :func:`dynamics.evaluation.evaluate` (``cuda``: the compiled rules of the unicycle)."""
    from trailtrack.dynamics.protocol import named_protocol
    from trailtrack.dynamics.rollout_cuda import PRECISIONS, check_device
    from trailtrack.dynamics.rules import check_timing

    rules = named_protocol(protocol)
    choice("precision", precision, PRECISIONS)
    if device == "cuda" and (policy is not None or agent == "fish"):
        raise ParameterError("device cuda runs the unicycle's compiled rules; evaluate a "
                             "trained policy or the fish on device cpu")
    check_device(device)
    if plot is not None:
        output_file("plot", plot, (".png",))
    # before any work (a policy or a turbulent plume is slow): the values given, in periods
    check_timing(DT if dt is None else dt, TIME_LIMIT if time_limit is None else time_limit)
    turn_rate(omega)
    swimming_speed(speed)
    if non_negative("sensor delay", delay) > (TIME_LIMIT if time_limit is None else time_limit):
        raise ParameterError(f"sensor delay ({delay:g} T) must be at most the time limit")
    if agent == "fish" and strategy not in ("excitatory", "inhibitory"):
        raise ParameterError(f"the fish runs the Braitenberg rules only (excitatory or "
                             f"inhibitory), not {strategy}")
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    trained = learned = None
    if policy is not None:
        from trailtrack.train.policy import policy_swimmer

        trained, learned = policy_swimmer(policy, trust_pickle)
    # the field a policy's config names is data from elsewhere: no wake is generated for it
    generate = bool(flow) or trained is None
    flow = flow or (trained.flow if trained is not None else "default")
    quantity = quantity or default_quantity(flow)
    reading = reading or default_reading(flow, strategy)
    if flow != "traveling-wave" and (amplitude, wavelength, frequency) != (1.0, 1.0, 1.0):
        raise ParameterError(f"amplitude, wavelength and frequency shape the traveling wave "
                             f"alone, not {flow}; leave them at 1 (got {amplitude:g}, "
                             f"{wavelength:g}, {frequency:g})")
    field, chosen = field_and_trials(flow, amplitude, wavelength, frequency, trials, seed,
                                      rules, time_limit, None if generate else policy)
    dt = rules.dt_periods(field) if dt is None else dt
    time_limit = rules.time_limit_periods(field) if time_limit is None else time_limit
    check_timing(dt, time_limit)
    scale = field.wavelength if offset_units == "lambda" else 1.0
    command = {"flow": flow, "sensor": quantity, "reading": reading, "strategy": strategy,
               "offset": offset, "offset_units": offset_units,
               "trials": "full" if trials is None else trials, "protocol": rules.name}
    if agent == "fish":
        record = _fish(field, quantity, reading, strategy, offset * scale, threshold, noise,
                       delay, time_limit, chosen, seed, progress)
        record["parameters"]["command"] = {"agent": "fish", **command}
        return record
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.swimmer import Sensor, make_swimmer

    sensor = Sensor(quantity, reading, offset * scale, threshold, noise, delay * field.period)
    if trained is not None:
        swimmer, dt, command["strategy"] = learned, trained.dt, f"policy {policy}"
    else:
        swimmer = make_swimmer(strategy, sensor, omega=omega, speed=speed,
                               tau=tau * field.period, gain=gain)
    result = evaluate(field, swimmer, chosen, dt=dt, time_limit=time_limit, seed=seed,
                      progress=progress, hold_when_blank=rules.hold_when_blank, device=device,
                      precision=precision)
    record = result.record()
    record["parameters"]["command"] = command
    if plot is not None:
        from trailtrack.tasks.plots import plot_trajectories

        sample = chosen.subset(min(plot_trials, len(chosen)), seed)
        shown = evaluate(field, swimmer, sample, dt=dt, time_limit=time_limit, seed=seed,
                         progress=False, record_paths=True, hold_when_blank=rules.hold_when_blank)
        title = (f"{command['strategy']}, {reading} {quantity} at l = {sensor.offset:+.3g} L "
                 f"in {flow}: {shown.success_rate:.0%} of {len(sample)} shown reach the source")
        plot_trajectories(field, quantity, shown, plot, title)
    return record


def field_and_trials(flow, amplitude, wavelength, frequency, trials, seed, rules, time_limit,
                     policy=None):
    """The field ``flow`` with the protocol ``rules``' domain and ``trials`` of its test grid
    drawn with ``seed`` (None: all); the field of a ``policy``'s config only if it is at hand
    (shipped, analytic or generated already), else a one-line error saying how to make it."""
    from trailtrack.flows.catalogue import WakeNotGeneratedError
    from trailtrack.flows.named import build_field

    # The turbulent plume is simulated ahead of time: the trials' phases (< T) plus the limit
    # (its period is the time unit L/U, so a limit in either unit reads the same there).
    limit = rules.time_limit if time_limit is None else time_limit
    try:
        built = build_field(flow, amplitude, wavelength, frequency, seed, duration=limit + 1.0,
                            generate=policy is None)
    except WakeNotGeneratedError as error:
        raise WakeNotGeneratedError(f"{policy} was trained in {flow}, and loading a policy "
                                    f"generates no wake: {error}; or evaluate it in another "
                                    "field with --field") from None
    field = rules.field(built)
    grid = rules.trials(field)
    return field, grid if trials is None else grid.subset(trials, seed)


def fish_delay(delay: float, period: float,
               control_timestep: float = FISH_CONTROL_TIMESTEP) -> float:
    """A sense-to-response delay of ``delay`` periods as the fish runs it: in time units, rounded
    to whole control steps (``control_timestep``, time units)."""
    if not delay:
        return delay
    return round(delay * period / control_timestep) * control_timestep


def _fish(field, quantity, reading, strategy, offset, threshold, noise, delay, time_limit,
          chosen, seed, progress) -> dict:
    """The protocol for a school of MuJoCo fish, the Braitenberg rule on their joints."""
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer import Sensor
    from trailtrack.swimmer.fish import BraitenbergGait

    sensor = Sensor(quantity, reading, offset, threshold, noise, fish_delay(delay, field.period))
    controller = BraitenbergGait(1 if strategy == "excitatory" else -1)
    result = evaluate_fish(field, sensor, controller, chosen, time_limit=time_limit,
                           control_timestep=FISH_CONTROL_TIMESTEP, seed=seed, progress=progress)
    return result.record()


def evaluate_volume(flow: str = "wave3d", *, strategy: str = "excitatory",
                    offset: float = -0.25, offset_units: str = "L", omega: float = OMEGA,
                    speed: float = SPEED, dt: float = DT, time_limit: float = TIME_LIMIT,
                    trials: int = 90_000, seed: int = 0, plot: str | Path | None = None,
                    plot_trials: int = 40, progress: bool = True) -> dict:
    """The 3D agent's record (:func:`dynamics.evaluation3d.evaluate_3d`) in the volume field
    ``flow`` (:func:`flows.named.open_volume`'s name) from ``trials`` random starts, with the
    options under ``parameters.command``; with ``plot``, the first ``plot_trials`` paths drawn
    there in 3D."""
    from trailtrack.dynamics.evaluation3d import evaluate_3d, random_starts_3d
    from trailtrack.flows.named import open_volume
    from trailtrack.tasks.plots import plot_trajectories_3d

    if plot is not None:
        output_file("plot", plot, (".png",))
    field = open_volume(flow)
    scale = field.wavelength if offset_units == "lambda" else 1.0
    starts = random_starts_3d(field, trials, seed)
    result = evaluate_3d(field, strategy, offset * scale, omega, speed, starts, dt, time_limit,
                         seed, progress, record_paths=plot is not None, path_trials=plot_trials)
    record = result.record()
    record["parameters"]["command"] = {"flow": flow, "strategy": strategy, "offset": offset,
                                       "offset_units": offset_units, "trials": trials}
    if plot is not None:
        shown = result.success[:result.paths.shape[1]]
        title = (f"3D {strategy}, l = {offset * scale:+.3g} L in {flow}: "
                 f"{shown.mean():.0%} of {shown.size} shown reach the source")
        plot_trajectories_3d(field, result, plot, title)
    return record
