"""The ``trailtrack`` command."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click
import numpy as np

from trailtrack.core.validation import ParameterError
from trailtrack.flows import QUANTITIES
from trailtrack.flows.catalogue import CATALOGUE, DEFAULT_WAKE, cached_path, open_wake
from trailtrack.flows.named import ANALYTIC_FLOWS, build_field
from trailtrack.swimmer import READINGS, STRATEGIES, Sensor, make_swimmer
from trailtrack.train.ppo import AGENTS, MODELS


class _Command(click.Command):
    """Turns a bad parameter met deep in the library into a one-line usage error."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except ParameterError as error:
            raise click.UsageError(str(error), ctx) from None


class _Group(click.Group):
    command_class = _Command
    group_class = type  # subgroups are _Group too, so their commands are _Command


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"],
                                           "show_default": True})
@click.version_option(package_name="trailtrack")
def main() -> None:
    """trailtrack: blind swimmers that follow hydrodynamic trails to their source.

    All quantities are dimensionless: lengths in body lengths L, speeds in free-stream units U,
    times in the field's period T (the traveling wave's 1/f; for the plumes and the uniform flow,
    the convective time L/U).
    """


def _ppo_settings(ctx, param, values: tuple[str, ...]) -> dict:
    """``KEY=VALUE`` pairs naming fields of :class:`train.ppo.PPOSettings`."""
    from dataclasses import fields

    from trailtrack.train.ppo import PPOSettings

    types = {f.name: f.type for f in fields(PPOSettings)}
    settings = {}
    for item in values:
        key, _, text = item.partition("=")
        if key not in types or not text:
            raise click.BadParameter(f"expected KEY=VALUE with KEY one of {', '.join(types)} "
                                     f"(got {item!r})")
        try:
            settings[key] = int(text) if types[key] == "int" else float(text)
        except ValueError:
            kind = "an integer" if types[key] == "int" else "a number"
            raise click.BadParameter(f"{key} takes {kind} (got {text!r})") from None
    return settings


def _trials(ctx, param, value: str) -> int | None:
    if value == "full":
        return None
    try:
        count = int(value)
    except ValueError:
        raise click.BadParameter(
            f"must be 'full' or a whole number of trials (got {value!r})"
        ) from None
    if count < 1:
        raise click.BadParameter(f"must be 'full' or at least 1 (got {count})")
    return count


@main.command()
@click.option("--flow", default=None,
              help=f"Signal field to swim in: {', '.join(ANALYTIC_FLOWS)}; 'default' (the "
                   "shipped cylinder wake); a named wake ('trailtrack wake list', generated on "
                   "first use); or a wake file (.npz). [default: 'default'; with --policy, the "
                   "field it was trained in]")
@click.option("--policy", type=click.Path(exists=True, path_type=Path), default=None,
              help="A training instance folder ('trailtrack train'), or a policy in one "
                   "(INSTANCE/best.zip): evaluate it (deterministic actions, its own sensors "
                   "and speed) instead of a rule.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default=None,
              help="Sensed quantity. [default: speed; odor in the plumes]")
@click.option("--reading", type=click.Choice(READINGS), default=None,
              help="What the sensor reads: gradient across (transverse) or along (longitudinal) "
                   "the body, or the raw value. [default: transverse; raw for the "
                   "temporal-difference strategies]")
@click.option("--strategy", type=click.Choice(STRATEGIES), default="excitatory",
              help="Controller: Braitenberg excitatory (+Omega sgn s) or inhibitory "
                   "(-Omega sgn s), temporal difference (+-Omega sgn(s(t) - s(t - tau))), "
                   "or proportional (clip(K s, -Omega, Omega)).")
@click.option("--offset", type=float, default=-0.25,
              help="Sensor position l along the body from its centre (negative: behind), in "
                   "--offset-units.")
@click.option("--offset-units", type=click.Choice(["L", "lambda"]), default="lambda",
              help="Units of --offset: body lengths L or the field's wavelength lambda.")
@click.option("--agent", type=click.Choice(["unicycle", "fish"]), default="unicycle",
              help="Body: the kinematic unicycle, or the three-link fish simulated in MuJoCo "
                   "(Braitenberg rules on its joints; decides every 0.02 L/U).")
@click.option("--omega", type=float, default=3.0, help="Maximum turn rate Omega, in U/L.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--dt", type=float, default=0.05, help="Decision step, in periods T (at most 1).")
@click.option("--time-limit", type=float, default=200.0, help="Time limit per trial, in T.")
@click.option("--threshold", type=float, default=0.0,
              help="Detection threshold s_min: readings with |s| < s_min read 0.")
@click.option("--noise", type=float, default=0.0,
              help="Standard deviation of additive Gaussian sensor noise (seeded).")
@click.option("--delay", type=float, default=0.0,
              help="Sense-to-response delay tau of the sensor, in T (a whole number of --dt).")
@click.option("--tau", type=float, default=0.25,
              help="Temporal-difference strategies: time between the compared readings, in T "
                   "(a whole number of --dt).")
@click.option("--gain", type=float, default=1.0, help="Proportional strategy: gain K.")
@click.option("--trials", default="full", callback=_trials,
              help="'full' for the 76,500-trial protocol, or a number of trials drawn from it "
                   "at random (seeded by --seed).")
@click.option("--seed", type=int, default=0,
              help="Seed of every random choice: trial subset, sensor noise, turbulent plume.")
@click.option("--amplitude", type=float, default=1.0, help="Traveling wave: amplitude A.")
@click.option("--wavelength", type=float, default=1.0,
              help="Traveling wave: wavelength lambda, in L.")
@click.option("--frequency", type=float, default=1.0,
              help="Traveling wave: frequency f, in U/L (period T = 1/f).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write every parameter and the results here as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Draw a sample of trajectories over the field to this PNG.")
@click.option("--plot-trials", type=click.IntRange(1, 500), default=40,
              help="Number of trajectories --plot draws.")
@click.option("--threads", type=click.IntRange(1), default=None,
              help="Worker threads of the compiled kernel. [default: all cores]")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def evaluate(flow, policy, quantity, reading, strategy, offset, offset_units, agent, omega,
             speed, dt,
             time_limit, threshold, noise, delay, tau, gain, trials, seed, amplitude,
             wavelength, frequency, json_path, plot_path, plot_trials, threads, progress):
    """Run the evaluation protocol (SPEC section 5) for one strategy in one field.

    Starts on a 45 x 17 grid from L to about 10 L downstream of the source, 0.2 L apart, with
    20 headings and 5 wake phases each; a trial succeeds when the swimmer reaches the source
    streamwise within the time limit without leaving the flow domain. Prints a summary and, with
    --json, writes success_rate, n_trials, agent_steps, wall_time_s, parameters and summary.
    """
    import numba

    from trailtrack.core.records import write_json
    from trailtrack.dynamics.evaluation import evaluate as run_protocol
    from trailtrack.dynamics.protocol import protocol_trials

    if threads is not None:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    trained = None
    if policy is not None:
        from trailtrack.train.policy import policy_swimmer

        trained, learned = policy_swimmer(policy)
        flow = flow or trained.flow
    flow = flow or "default"
    temporal = strategy.startswith("temporal-difference")
    quantity = quantity or ("odor" if flow.endswith("plume") else "speed")
    reading = reading or ("raw" if temporal else "transverse")
    for name, value in (("dt", dt), ("time-limit", time_limit)):
        if not np.isfinite(value) or value <= 0:
            raise ParameterError(f"--{name} must be a positive number (got {value})")
    # The turbulent plume is simulated ahead of time: the trials' phases (< T) plus the limit.
    field = build_field(flow, amplitude, wavelength, frequency, seed, duration=time_limit + 1.0)
    scale = field.wavelength if offset_units == "lambda" else 1.0
    period = field.period
    grid = protocol_trials(field)
    chosen = grid if trials is None else grid.subset(trials, seed)
    if agent == "fish":
        _evaluate_fish(field, flow, quantity, reading, strategy, offset, offset_units, scale,
                       threshold, noise, delay, time_limit, chosen, trials, seed, json_path,
                       progress)
        return
    sensor = Sensor(quantity, reading, offset * scale, threshold, noise, delay * period)
    if trained is not None:
        swimmer, dt, strategy = learned, trained.dt, f"policy {policy}"
    else:
        swimmer = make_swimmer(strategy, sensor, omega=omega, speed=speed, tau=tau * period,
                               gain=gain)
    result = run_protocol(field, swimmer, chosen, dt=dt, time_limit=time_limit, seed=seed,
                          progress=progress)
    record = result.record()
    record["parameters"]["command"] = {
        "flow": flow, "sensor": quantity, "reading": reading, "strategy": strategy,
        "offset": offset, "offset_units": offset_units, "trials": "full" if trials is None
        else trials,
    }
    _print_summary(record)
    if json_path is not None:
        write_json(json_path, record)
        click.echo(f"wrote {json_path}")
    if plot_path is not None:
        from trailtrack.tasks.plots import plot_trajectories

        sample = chosen.subset(min(plot_trials, len(chosen)), seed)
        shown = run_protocol(field, swimmer, sample, dt=dt, time_limit=time_limit, seed=seed,
                             progress=False, record_paths=True)
        title = (f"{strategy}, {reading} {quantity} at l = {sensor.offset:+.3g} L in {flow}: "
                 f"{shown.success_rate:.0%} of {len(sample)} shown reach the source")
        plot_trajectories(field, quantity, shown, plot_path, title)
        click.echo(f"wrote {plot_path}")


def _evaluate_fish(field, flow, quantity, reading, strategy, offset, offset_units, scale,
                   threshold, noise, delay, time_limit, chosen, trials, seed, json_path,
                   progress) -> None:
    """``trailtrack evaluate --agent fish``: the protocol for a school of MuJoCo fish."""
    from trailtrack.core.records import write_json
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer.fish import BraitenbergGait

    if strategy not in ("excitatory", "inhibitory"):
        raise ParameterError(f"the fish runs the Braitenberg rules only (excitatory or "
                             f"inhibitory), not {strategy}")
    control_timestep = 0.02
    if delay:
        delay = round(delay * field.period / control_timestep) * control_timestep
    sensor = Sensor(quantity, reading, offset * scale, threshold, noise, delay)
    controller = BraitenbergGait(1 if strategy == "excitatory" else -1)
    result = evaluate_fish(field, sensor, controller, chosen, time_limit=time_limit,
                           control_timestep=control_timestep, seed=seed, progress=progress)
    record = result.record()
    record["parameters"]["command"] = {
        "agent": "fish", "flow": flow, "sensor": quantity, "reading": reading,
        "strategy": strategy, "offset": offset, "offset_units": offset_units,
        "trials": "full" if trials is None else trials,
    }
    _print_summary(record)
    if json_path is not None:
        write_json(json_path, record)
        click.echo(f"wrote {json_path}")


@main.command("render")
@click.option("--domain", type=click.Choice(["unicycle", "fish"]), default="unicycle",
              help="Body.")
@click.option("--task", "task_name", default="wake",
              help="Suite task (the field): traveling_wave, laminar_plume, turbulent_plume, "
                   "wake (the shipped default), or a catalogued wake such as cylinder_re200.")
@click.option("--controller", type=click.Choice(["excitatory", "inhibitory"]),
              default="excitatory", help="Braitenberg rule driving the body.")
@click.option("--policy", type=click.Path(exists=True, path_type=Path), default=None,
              help="A training instance folder ('trailtrack train'), or a policy in one "
                   "(INSTANCE/best.zip): play it (with the sensors it was trained with) "
                   "instead of a rule.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default=None,
              help="Sensed quantity. [default: speed; odor in the plumes]")
@click.option("--reading", type=click.Choice(READINGS), default=None,
              help="Sensor reading. [default: transverse; raw in the turbulent plume]")
@click.option("--offset", type=float, default=-0.25, help="Sensor offset l, in --offset-units.")
@click.option("--offset-units", type=click.Choice(["L", "lambda"]), default="lambda",
              help="Units of --offset.")
@click.option("--show", type=click.Choice(QUANTITIES), default="vorticity",
              help="Quantity painted on the floor (signed vorticity where there is a flow).")
@click.option("--camera", type=click.Choice(["tracking", "overview"]), default="tracking",
              help="Camera: following the swimmer, or the whole domain.")
@click.option("--seconds", type=float, default=20.0, help="Simulated time to render.")
@click.option("--seed", type=int, default=0, help="Seed of the episode's start.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Output: .mp4, .gif, or .png (the final frame).")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def render_command(domain, task_name, controller, policy, quantity, reading, offset,
                   offset_units, show, camera, seconds, seed, out, progress) -> None:
    """Render a rollout of a Braitenberg swimmer (or a trained policy) in a suite task
    offscreen (MuJoCo, EGL)."""
    from trailtrack.tasks import suite
    from trailtrack.tasks.render import render_rollout

    kwargs = {"random": seed, "offsets": (offset,), "offset_units": offset_units,
              "time_limit": 1e6}
    if quantity:
        kwargs["quantity"] = quantity
    if reading:
        kwargs["reading"] = reading
    learned = None
    if policy is not None:
        if domain == "fish":
            from trailtrack.train.policy import fish_actor

            trained, learned = fish_actor(policy)
        else:
            from trailtrack.train.policy import policy_swimmer

            trained, learned = policy_swimmer(policy)
            kwargs.update(omega=trained.omega, speed=trained.speed, dt=trained.dt)
        kwargs.update(quantity=trained.quantity, reading=trained.reading,
                      offsets=trained.offsets, offset_units="L")
    env = suite.load(domain, task_name, task_kwargs=kwargs)
    sign = 1 if controller == "excitatory" else -1
    if learned is not None and domain == "fish":
        from trailtrack.tasks.gym import flatten_observation

        def act(timestep):
            return learned(flatten_observation(timestep.observation))
    elif learned is not None:
        def act(timestep):
            return learned.controller(timestep.observation["sensors"][None, :])
    elif domain == "fish":
        from trailtrack.swimmer.fish import BraitenbergGait

        gait = BraitenbergGait(sign)

        def act(timestep):
            return gait(timestep.observation["sensors"][0], env.physics.data.time,
                        env.control_timestep())
    else:
        def act(timestep):
            return np.array([sign * env.task.omega * np.sign(timestep.observation["sensors"][0])])

    figures = render_rollout(env, act, seconds, out, quantity=show, camera=camera,
                             progress=progress)
    status = {-1: "still swimming", 0: "reached the source", 1: "left the domain"}
    click.echo(f"wrote {out}: {figures['frames']} frames, {figures['render_ms_per_frame']:.0f} "
               f"ms per frame; the swimmer {status.get(figures['status'], '?')}")


@main.command("train")
@click.option("--agent", type=click.Choice(AGENTS), default="unicycle",
              help="Body: the unicycle (batched environment), or the three-link fish (the "
                   "suite's fish task; observations add the joint angles and velocities, "
                   "actions are the joint targets).")
@click.option("--flow", default="traveling-wave", help="Field to train in (as for evaluate).")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default="speed",
              help="Sensed quantity of both sensors (at +-0.25 L).")
@click.option("--reading", type=click.Choice(READINGS), default="transverse",
              help="Sensor reading.")
@click.option("--instances", type=click.IntRange(1), default=20,
              help="Independent training instances, each with its own seed.")
@click.option("--episodes", type=click.IntRange(1), default=30_000,
              help="Episodes per instance.")
@click.option("--agents", "n_envs", type=click.IntRange(1), default=None,
              help="Agents stepped together in one instance. [default: 256 unicycles, 8 fish]")
@click.option("--time-limit", type=float, default=100.0,
              help="Episode time limit, in T (100 T: in the foil wake at Re 5000, T = 0.8, "
                   "twice the straight swim from the farthest start).")
@click.option("--observation", type=click.Choice(["asinh", "raw"]), default="asinh",
              help="What the networks see: the readings compressed as asinh(s / s0), s0 a "
                   "tenth of the median reading over the start region, or the raw readings.")
@click.option("--ppo", "ppo_settings", multiple=True, callback=_ppo_settings,
              metavar="KEY=VALUE",
              help="A PPO hyperparameter (repeat for several): learning_rate, "
                   "final_learning_rate (anneal linearly over the episodes to it), n_steps, "
                   "batch_size, n_epochs, gamma, gae_lambda, clip_range, ent_coef, vf_coef, "
                   "max_grad_norm, log_std_init. [defaults: train/ppo.py PPOSettings]")
@click.option("--seed", type=int, default=0, help="Seed of instance 0 (instance i: seed + i).")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Worker processes. [default: one per core]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder of the run: one instance-NN folder per instance.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def train_command(agent, flow, quantity, reading, instances, episodes, n_envs, time_limit,
                  observation, ppo_settings, seed, workers, out, progress) -> None:
    """Train PPO policies (actor and critic 64 x 32) on the unicycle or the fish task; a killed run
    resumes from its checkpoints, finished instances are kept."""
    from dataclasses import replace

    from trailtrack.train.ppo import PPOSettings, TrainConfig, train_instances

    build_field(flow)  # a clear error for an unknown field, before any worker starts
    config = TrainConfig(agent=agent, flow=flow, quantity=quantity, reading=reading,
                         episodes=episodes, n_envs=n_envs or (8 if agent == "fish" else 256),
                         time_limit=time_limit, seed=seed,
                         observation=observation,
                         ppo=replace(PPOSettings(), **ppo_settings))
    states = train_instances(config, instances, out, workers, progress)
    success = [s["recent_success"] for s in states]
    click.echo(f"trained {len(states)} instances into {out}: success over each one's last "
               f"(up to) 1000 episodes {min(success):.0%} to {max(success):.0%}")


@main.command("train-report")
@click.argument("runs", nargs=-1, required=True,
                type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the report (one run: its keys at the top) here.")
@click.option("--converged", type=click.FloatRange(0, 1), default=0.8,
              help="Success over an instance's last 1000 episodes that counts as converged.")
@click.option("--model", type=click.Choice(MODELS), default="final",
              help="Which policy of each instance to classify: the final one, or the best "
                   "(best.zip: the checkpoint with the highest success over its last 1000 "
                   "episodes).")
def train_report_command(runs, json_path, converged, model) -> None:
    """Classify the policies of training runs (one run per sensory cue): a table, and per run
    a figure of learning curves and policy maps (RUN/report.png, or RUN/report-best.png)."""
    from trailtrack.train.report import markdown, plot, report, write

    reports = []
    for run in runs:
        result = report(run, converged, model)
        figure = run / ("report.png" if model == "final" else f"report-{model}.png")
        plot(run, result, figure)
        click.echo(f"wrote {figure}")
        reports.append(result)
    click.echo(markdown(reports))
    if json_path is not None:
        write(reports, json_path)
        click.echo(f"wrote {json_path}")


@main.command("survey")
@click.option("--flow", default="default",
              help="Field: as for 'trailtrack evaluate --flow'.")
@click.option("--trials", default="full", callback=_trials,
              help="'full' for the 76,500-trial protocol, or a number drawn from it (seeded).")
@click.option("--omega", type=float, default=3.0, help="Maximum turn rate Omega, in U/L.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--threshold", type=float, default=0.0, help="Detection threshold s_min.")
@click.option("--relative-threshold", is_flag=True,
              help="Read --threshold as a fraction of each quantity's largest gradient.")
@click.option("--seed", type=int, default=0, help="Seed of the trial subset.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Record (and resume from) the cells here.")
def survey_command(flow, trials, omega, speed, threshold, relative_threshold, seed,
                   json_path) -> None:
    """Both Braitenberg rules with every sensed quantity, transverse and longitudinal readings,
    the sensor a quarter wavelength behind and ahead: a table of success rates."""
    from trailtrack.analysis.survey import markdown_table, survey
    from trailtrack.dynamics.protocol import protocol_trials

    field = build_field(flow, seed=seed)
    grid = protocol_trials(field)
    chosen = grid if trials is None else grid.subset(trials, seed)
    record = survey(field, chosen, omega=omega, speed=speed, threshold=threshold,
                    relative_threshold=relative_threshold, seed=seed, path=json_path)
    scale = " of each largest gradient" if relative_threshold else ""
    click.echo(f"{field.describe()['name']}, {len(chosen):,} trials, Omega = {omega:g}, "
               f"V = {speed:g}, s_min = {threshold:g}{scale}, "
               f"lambda = {field.wavelength:.3g} L\n")
    click.echo(markdown_table(record))


def _floats(ctx, param, value: str, spacing=np.linspace) -> tuple[float, ...]:
    """A comma-separated list of numbers, or ``start:stop:count`` for an even grid."""
    try:
        if ":" in value:
            start, stop, count = value.split(":")
            if int(count) < 1:
                raise ValueError
            return tuple(float(v) for v in spacing(float(start), float(stop), int(count)))
        return tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected numbers separated by commas, or start:stop:count "
                                 f"(got {value!r})") from None


def _log_floats(ctx, param, value: str) -> tuple[float, ...]:
    """As :func:`_floats`, ``start:stop:count`` spaced evenly in the logarithm."""
    return _floats(ctx, param, value, np.geomspace)


@main.command("robustness")
@click.option("--flow", default="default", help="Field: as for 'trailtrack evaluate --flow'.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default="speed",
              help="Sensed quantity of the rules.")
@click.option("--reading", type=click.Choice(READINGS), default="transverse",
              help="Sensor reading of the rules.")
@click.option("--offset", type=float, default=-0.25, help="The rules' sensor offset l.")
@click.option("--offset-units", type=click.Choice(["L", "lambda"]), default="lambda",
              help="Units of --offset.")
@click.option("--omega", type=float, default=3.0, help="The rules' turn rate Omega, in U/L.")
@click.option("--policy", "policies", multiple=True,
              type=click.Path(exists=True, path_type=Path),
              help="A training instance folder trained in --flow, or a policy in one "
                   "(INSTANCE/best.zip); repeat for several.")
@click.option("--dts", default="0.05,0.1,0.2,0.3,0.4,0.5", callback=_floats,
              help="Decision steps, in T.")
@click.option("--thresholds", default="0,0.0001,0.001,0.01,0.1", callback=_floats,
              help="Detection thresholds s_min, as fractions of the largest gradient.")
@click.option("--trials", default="5000", callback=_trials,
              help="Protocol trials per cell ('full': all 76,500).")
@click.option("--seed", type=int, default=0, help="Seed of the trial subset.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for robustness.json (resumed from) and robustness.png.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def robustness_command(flow, quantity, reading, offset, offset_units, omega, policies, dts,
                       thresholds, trials, seed, out, progress) -> None:
    """Success of both Braitenberg rules and of trained policies against the decision step and
    the detection threshold, on the same trials; resumes."""
    from trailtrack.analysis.robustness import curves, plot, robustness

    out.mkdir(parents=True, exist_ok=True)
    record = robustness(flow, quantity=quantity, reading=reading, offset=offset,
                        offset_units=offset_units, omega=omega, policies=policies, dts=dts,
                        thresholds=thresholds, trials=trials, seed=seed,
                        path=out / "robustness.json", progress=progress)
    plot(record, out / "robustness.png")
    p = record["parameters"]
    click.echo("| subject | " + " | ".join(f"dt {v:g} T" for v in p["dts"]) + " | "
               + " | ".join(f"s_min {v:g}" for v in p["thresholds"] if v > 0) + " |")
    click.echo("|---" * (1 + len(p["dts"]) + sum(v > 0 for v in p["thresholds"])) + "|")
    for subject in p["subjects"]:
        c = curves(record, subject)
        values = list(c["dt"][:, 1]) + list(c["threshold"][c["threshold"][:, 0] > 0, 1])
        click.echo(f"| {subject} | " + " | ".join(f"{100 * v:.1f} %" for v in values) + " |")
    click.echo(f"wrote {out / 'robustness.json'} and {out / 'robustness.png'}")


@main.command("sweep")
@click.option("--flow", default="default", help="Field: as for 'trailtrack evaluate --flow'.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default="speed",
              help="Sensed quantity.")
@click.option("--reading", type=click.Choice(READINGS), default="transverse",
              help="Sensor reading.")
@click.option("--strategy", type=click.Choice(["excitatory", "inhibitory", "both"]),
              default="excitatory", help="Braitenberg rule, or both (a heatmap each).")
@click.option("--offsets", default="-0.75:0.75:16", callback=_floats,
              help="Sensor offsets l (list, or start:stop:count), in --offset-units.")
@click.option("--offset-units", type=click.Choice(["lambda", "L"]), default="lambda",
              help="Units of --offsets: the field's wavelength lambda or body lengths L.")
@click.option("--radii", default="0.025:0.5:16", callback=_log_floats,
              help="Turning radii V / (Omega L) (list, or start:stop:count, log-spaced).")
@click.option("--trials", default="full", callback=_trials,
              help="'full' for the 76,500-trial protocol per cell, or a number drawn from it.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--seed", type=int, default=0, help="Seed of the trial subset and the noise.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Worker processes. [default: one per core]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for sweep.json (resumed from) and sweep.png.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def sweep_command(flow, quantity, reading, strategy, offsets, offset_units, radii, trials,
                  speed, seed, workers, out, progress) -> None:
    """Success rate over sensor offset by turning radius (SPEC section 5), a heatmap per rule
    with the RL training point marked; cells run in parallel and an interrupted sweep
    resumes."""
    from trailtrack.analysis.sweep import STRATEGIES, markdown, plot, sweep

    strategies = STRATEGIES if strategy == "both" else (strategy,)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    record = sweep(flow, quantity=quantity, reading=reading, strategies=strategies,
                   offsets=np.array(offsets), offset_units=offset_units,
                   radii=np.array(radii), trials=trials,
                   speed=speed, seed=seed, workers=workers, path=out / "sweep.json",
                   progress=progress)
    plot(record, out / "sweep.png")
    wall = time.perf_counter() - start
    steps = sum(c["agent_steps"] for c in record["cells"])
    for name in strategies:
        click.echo(f"\n{name} (success %, {record['parameters']['trials']} trials per cell)\n")
        click.echo(markdown(record, name))
    click.echo(f"\nwrote {out / 'sweep.json'} and {out / 'sweep.png'}: {len(record['cells'])} "
               f"cells, {steps:,} agent-steps, this run {wall:.0f} s")


@main.command("stats")
@click.option("--flow", default="default", help="Field: as for 'trailtrack evaluate --flow'.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default=None,
              help="Sensed quantity. [default: speed; odor in the plumes]")
@click.option("--reading", type=click.Choice(READINGS), default=None,
              help="Sensor reading. [default: transverse; raw for temporal difference]")
@click.option("--strategy", type=click.Choice(STRATEGIES[:4]), default="excitatory",
              help="Controller (as for 'trailtrack evaluate').")
@click.option("--offset", type=float, default=-0.25, help="Sensor offset l.")
@click.option("--offset-units", type=click.Choice(["L", "lambda"]), default="lambda",
              help="Units of --offset.")
@click.option("--omega", type=float, default=3.0, help="Maximum turn rate Omega, in U/L.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--tau", type=float, default=0.25,
              help="Temporal-difference strategies: interval tau, in T.")
@click.option("--trials", default="full", callback=_trials,
              help="'full' for the 76,500-trial protocol, or a number drawn from it.")
@click.option("--path-trials", type=click.IntRange(1), default=1000,
              help="Trials whose paths are sampled for the gradient's direction.")
@click.option("--seed", type=int, default=0, help="Seed of the trial subsets.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for stats.json (resumed from) and stats.png.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def stats_command(flow, quantity, reading, strategy, offset, offset_units, omega, speed, tau,
                  trials, path_trials, seed, out, progress) -> None:
    """Histograms of terminal y/L, arrival time, flow agreement and thrust of the successful
    trials, and the gradient's direction on a grid of the field against along the paths."""
    from trailtrack.analysis.stats import part, plot, trajectory_statistics

    quantity = quantity or ("odor" if flow.endswith("plume") else "speed")
    reading = reading or ("raw" if strategy.startswith("temporal") else "transverse")
    out.mkdir(parents=True, exist_ok=True)
    record = trajectory_statistics(flow, quantity=quantity, reading=reading, strategy=strategy,
                                   offset=offset, offset_units=offset_units, omega=omega,
                                   speed=speed, tau=tau, trials=trials, path_trials=path_trials,
                                   seed=seed, path=out / "stats.json", progress=progress)
    plot(record, out / "stats.png")
    outcomes, directions = part(record, "outcomes"), part(record, "directions")
    click.echo(f"success {100 * outcomes['success_rate']:.1f} % of {outcomes['n_trials']:,}")
    for key, label in (("terminal_y", "terminal y/L"), ("arrival_time_periods", "arrival (T)"),
                       ("flow_agreement", "flow agreement"), ("thrust", "thrust")):
        h = outcomes[key]
        if h["n"]:
            click.echo(f"{label:>16}: mean {h['mean']:.4g}, median {h['median']:.4g}")
    for key in ("grid", "successful_paths"):
        d = directions[key]
        if d["n"]:
            click.echo(f"gradient angle, {key.replace('_', ' ')}: across-stream "
                       f"{100 * d['cross_stream_fraction']:.0f} %, axial concentration "
                       f"{d['axial_resultant_length']:.2f} (n = {d['n']:,})")
    click.echo(f"wrote {out / 'stats.json'} and {out / 'stats.png'}")


@main.command("temporal")
@click.option("--flow", default="turbulent-plume",
              help="Field: as for 'trailtrack evaluate --flow'.")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default=None,
              help="Sensed quantity. [default: odor in the plumes, speed elsewhere]")
@click.option("--reading", type=click.Choice(["transverse", "longitudinal"]),
              default="transverse", help="Reading of the time-delay (Braitenberg) rules.")
@click.option("--strategy", "strategies", multiple=True,
              type=click.Choice(["temporal-difference", "temporal-difference-inverse",
                                 "excitatory", "inhibitory"]),
              help="Strategies (repeat for several). [default: both temporal-difference "
                   "rules; in a field with gradients the delayed excitatory and inhibitory "
                   "rules too]")
@click.option("--taus", default="0.05,0.1,0.2,0.3,0.5,0.75,1", callback=_floats,
              help="Intervals tau, in T (whole numbers of the 0.05 T decision step).")
@click.option("--omegas", default="0.5,1,2,3,5,10", callback=_floats,
              help="Turn rates Omega, in U/L.")
@click.option("--trials", default="2000", callback=_trials,
              help="Protocol trials per cell ('full': all 76,500).")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--seed", type=int, default=0, help="Seed of the trial subset and the plume.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Worker processes. [default: one per core]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for temporal.json (resumed from) and temporal.png.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def temporal_command(flow, quantity, reading, strategies, taus, omegas, trials, speed, seed,
                     workers, out, progress) -> None:
    """Success of the temporal-difference rules (raw value now against tau ago) and of the
    Braitenberg rules with a sense-to-response delay tau, over tau by Omega; resumes."""
    from trailtrack.analysis.temporal import markdown, plot, temporal_study

    out.mkdir(parents=True, exist_ok=True)
    record = temporal_study(flow, quantity=quantity, reading=reading,
                            strategies=strategies or None, taus=taus, omegas=omegas,
                            trials=trials, speed=speed, seed=seed, workers=workers,
                            path=out / "temporal.json", progress=progress)
    plot(record, out / "temporal.png")
    for name in record["parameters"]["strategies"]:
        click.echo(f"\n{name} (success %, {record['parameters']['trials']} trials per cell)\n")
        click.echo(markdown(record, name))
    click.echo(f"\nwrote {out / 'temporal.json'} and {out / 'temporal.png'}")


@main.command("design")
@click.option("--agent", type=click.Choice(["unicycle", "fish"]), default="unicycle",
              help="unicycle: place the sensor of a body (length, speed, turning radius) off a "
                   "sweep's map; fish: sweep the articulated swimmer's controller (turning "
                   "gain, gait amplitude and frequency, sensor offset) and recommend the best.")
@click.option("--length", type=float, default=None, help="Body length L (any length unit).")
@click.option("--speed", type=float, default=None,
              help="Swimming speed V (the same length unit per second).")
@click.option("--turn-radius", type=float, default=None,
              help="Minimum turning radius (the same length unit).")
@click.option("--delay", type=float, default=None,
              help="Sense-to-response delay tau, in seconds: a sensor at l = -V tau.")
@click.option("--sensor-offset", type=float, default=None,
              help="Or the sensor's position from the body's centre (ahead positive), in the "
                   "length unit. [default: the centre, no delay]")
@click.option("--strategy", type=click.Choice(["excitatory", "inhibitory"]),
              default="excitatory",
              help="The rule whose figures come first (unicycle), or the rule designed (fish).")
@click.option("--target", type=click.FloatRange(0, 1), default=0.95,
              help="Success rate the recommended offsets must reach.")
@click.option("--sweep", "sweep_path", type=click.Path(dir_okay=False, exists=True,
                                                      path_type=Path), default=None,
              help="A sweep.json of 'trailtrack sweep' to read the map from. [default: the "
                   "shipped sweep of the training wake]")
@click.option("--organisms", "show_organisms", is_flag=True,
              help="Print the prediction for every animal and robot of SPEC section 3.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the recommendation here as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Draw the success map with every organism and robot (PNG).")
@click.option("--flow", default="traveling-wave",
              help="Fish: field to design in, as for 'trailtrack evaluate --flow' (a wake such "
                   "as 'default' too).")
@click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default="speed",
              help="Fish: sensed quantity (transverse reading).")
@click.option("--gains", default="0.4,0.8,1.2", callback=_floats,
              help="Fish: turning gains K, the joints' bias in rad (list, or start:stop:count).")
@click.option("--amplitudes", default="0.3,0.5", callback=_floats,
              help="Fish: gait amplitudes, in rad.")
@click.option("--frequencies", default="1,2", callback=_floats,
              help="Fish: gait frequencies, in beats per time unit L/U.")
@click.option("--offsets", default="-0.25,0,0.25", callback=_floats,
              help="Fish: sensor offsets l from the body's centre (negative: behind), in L.")
@click.option("--trials", type=click.IntRange(1), default=200,
              help="Fish: protocol trials per cell, drawn at random (seeded by --seed).")
@click.option("--time-limit", type=float, default=100.0, help="Fish: time limit per trial, in T.")
@click.option("--model", type=click.Path(dir_okay=False, exists=True, path_type=Path),
              default=None,
              help="Fish: your own MJCF model of a multi-link swimmer (see "
                   "models/four_link_swimmer.xml for what it must provide). [default: the "
                   "three-link fish]")
@click.option("--sensor-site", default=None, help="Fish, with --model: the sensor's site.")
@click.option("--joints", default=None,
              help="Fish, with --model: the joints the gait drives, head to tail, "
                   "comma-separated.")
@click.option("--seed", type=int, default=0, help="Fish: seed of the trial subset.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Fish: worker processes. [default: one per core]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Fish: folder for fish-design.json (resumed from) and fish-design.png.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
@click.pass_context
def design_command(ctx, agent, length, speed, turn_radius, delay, sensor_offset, strategy,
                   target, sweep_path, show_organisms, json_path, plot_path, flow, quantity,
                   gains, amplitudes, frequencies, offsets, trials, time_limit, model,
                   sensor_site, joints, seed, workers, out, progress) -> None:
    """Unicycle: predict a swimmer's success from its length, speed, turning radius and delay
    (or sensor position), and recommend the sensor offsets that reach the target success.
    Fish: success and swimming speed over the articulated swimmer's turning gain, gait and
    sensor offset, a table and heatmaps, and the settings that track best; resumes."""
    from trailtrack.analysis.design import Body, load_sweep, organisms, plot_map, recommend
    from trailtrack.core.records import write_json

    _options_of_agent(ctx, agent)
    if agent == "fish":
        _design_fish(flow, quantity, strategy, gains, amplitudes, frequencies, offsets, trials,
                     time_limit, model, sensor_site, joints, seed, workers, out, progress)
        return
    record = load_sweep(sweep_path)
    given = [v is not None for v in (length, speed, turn_radius)]
    if any(given) and not all(given):
        raise ParameterError("give all of --length, --speed and --turn-radius")
    if not all(given) and not (show_organisms or plot_path):
        raise ParameterError("give --length, --speed and --turn-radius (or --organisms, or "
                             "--plot for the map alone)")
    if all(given):
        body = Body(length, speed, turn_radius, delay=delay, offset=sensor_offset)
        advice = recommend(body, record, strategy, target)
        _print_design(advice, body)
        if json_path is not None:
            write_json(json_path, advice)
            click.echo(f"wrote {json_path}")
    if show_organisms:
        click.echo("\n| organism | r/L | l/L (delay range) | excitatory | inhibitory |")
        click.echo("|---|---|---|---|---|")
        for o in organisms():
            lows = [-o["speed"] * d / o["length"] for d in o["delays"]] or [0.0]
            cells = []
            for name in ("excitatory", "inhibitory"):
                rates = [recommend(Body(o["length"], o["speed"], o["turn_radius"], offset=lo
                                        * o["length"]), record, name, target)
                         ["predicted_success"] for lo in lows]
                cells.append(" to ".join("outside" if r is None else f"{100 * r:.0f} %"
                                         for r in rates))
            span = " to ".join(f"{lo:+.3f}" for lo in lows)
            click.echo(f"| {o['name']} | {o['turn_radius'] / o['length']:.3f} | {span} | "
                       f"{cells[0]} | {cells[1]} |")
    if plot_path is not None:
        plot_map(record, plot_path, target=target)
        click.echo(f"wrote {plot_path}")


_DESIGN_OPTIONS = {
    "unicycle": ("length", "speed", "turn_radius", "delay", "sensor_offset", "target",
                 "sweep_path", "show_organisms", "json_path", "plot_path"),
    "fish": ("flow", "quantity", "gains", "amplitudes", "frequencies", "offsets", "trials",
             "time_limit", "model", "sensor_site", "joints", "seed", "workers", "out"),
}


def _options_of_agent(ctx: click.Context, agent: str) -> None:
    """Refuse the options of the other agent's design, given on the command line."""
    other = _DESIGN_OPTIONS["fish" if agent == "unicycle" else "unicycle"]
    given = [p.opts[0] for p in ctx.command.params if p.name in other
             and ctx.get_parameter_source(p.name) is click.core.ParameterSource.COMMANDLINE]
    if given:
        raise ParameterError(f"{', '.join(given)}: not an option of --agent {agent}")


def _design_fish(flow, quantity, strategy, gains, amplitudes, frequencies, offsets, trials,
                 time_limit, model, sensor_site, joints, seed, workers, out, progress) -> None:
    """``trailtrack design --agent fish``: the controller design study, its table, heatmaps
    and recommendation (:mod:`analysis.fish_design`)."""
    from trailtrack.analysis.fish_design import fish_design, markdown, plot

    if out is None:
        raise ParameterError("--agent fish needs --out, the folder for fish-design.json and "
                             "fish-design.png")
    names = None if joints is None else tuple(j.strip() for j in joints.split(",") if j.strip())
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    record = fish_design(flow, gains=gains, amplitudes=amplitudes, frequencies=frequencies,
                         offsets=offsets, strategy=strategy, quantity=quantity, trials=trials,
                         time_limit=time_limit, model=model, sensor_site=sensor_site,
                         joints=names, seed=seed, workers=workers,
                         path=out / "fish-design.json", progress=progress)
    plot(record, out / "fish-design.png")
    wall = time.perf_counter() - start
    p, best = record["parameters"], record["recommended"]
    click.echo(f"\n{p['swimmer']['body']}, {strategy} rule on {p['reading']} {quantity} in "
               f"{flow}: {p['trials']} trials per cell, limit {p['time_limit_periods']:g} T\n")
    click.echo(markdown(record))
    click.echo(f"\nrecommended: K = {best['gain']:g}, gait amplitude {best['amplitude']:g} rad at "
               f"{best['frequency']:g} beats per time unit, sensor at l = {best['offset_L']:+g} L"
               f": success {100 * best['success_rate']:.1f} %, mean speed "
               f"{best['mean_speed']:.3f} L/U")
    steps = sum(c["agent_steps"] for c in record["cells"])
    click.echo(f"wrote {out / 'fish-design.json'} and {out / 'fish-design.png'}: "
               f"{len(record['cells'])} cells, {steps:,} agent-steps, this run {wall:.0f} s")


def _print_design(advice: dict, body) -> None:
    s = advice["sweep"]
    where = ("its sensor's position" if body.offset is not None else
             f"a delay of {body.delay:g} s" if body.delay else "the centre, no delay")
    click.echo(f"body: r/L = {advice['radius']:.3g}, sensor at l/L = {advice['offset_L']:+.3f} "
               f"({where})")
    click.echo(f"map: {s['quantity']} {s['reading']} in {s['flow']}, {s['trials']} trials per "
               f"cell, V = {s['speed']:g} U; l/L in [{s['offsets_L'][0]:.2f}, "
               f"{s['offsets_L'][1]:.2f}], r/L in [{s['radii'][0]:.3g}, {s['radii'][1]:.3g}]")
    for name, figures in sorted(advice["by_strategy"].items(),
                                key=lambda item: item[0] != advice["strategy"]):
        rate = figures["predicted_success"]
        best = figures["recommended_offset_range"]
        click.echo(f"\n{name}: predicted success "
                   + ("outside the map" if rate is None else f"{100 * rate:.1f} %"))
        if best is None:
            click.echo(f"  no offset reaches {advice['target']:.0%} at this turning radius")
            continue
        lo, hi = best
        click.echo(f"  offsets with >= {advice['target']:.0%} success: l/L in [{lo:+.3f}, "
                   f"{hi:+.3f}] (a sensor {lo * body.length:+.3g} to {hi * body.length:+.3g} "
                   "from the centre, in the length unit of --length)")
        if lo < 0:
            tau = [-x * body.length / body.speed for x in (min(hi, 0.0), lo)]
            click.echo(f"  behind the centre that is a delay of {tau[0]:.3g} to {tau[1]:.3g} s")
        others = [r for r in figures["offset_ranges"] if r != best]
        if others:
            click.echo("  also: " + ", ".join(f"[{a:+.3f}, {b:+.3f}]" for a, b in others))


@main.command("evaluate3d")
@click.option("--flow", default="wave3d",
              help="3D field: 'wave3d' (the traveling wave in a box), 'extruded-default' (the "
                   "shipped 2D wake's flow speed with a Gaussian envelope across z: a "
                   "constructed field, not a 3D wake), or a volume file (.npz, see "
                   "flows.volume).")
@click.option("--strategy", type=click.Choice(["excitatory", "inhibitory"]),
              default="excitatory",
              help="Braitenberg rule on both readings: excitatory (yaw +Omega sgn(n . grad g), "
                   "pitch -Omega sgn(b . grad g)) or inhibitory (both signs flipped).")
@click.option("--offset", type=float, default=-0.25,
              help="Sensor position l along the body from its centre (negative: behind), in "
                   "--offset-units.")
@click.option("--offset-units", type=click.Choice(["L", "lambda"]), default="lambda",
              help="Units of --offset: body lengths L or the field's wavelength lambda.")
@click.option("--omega", type=float, default=3.0,
              help="Maximum pitch and yaw rate Omega, in U/L.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--dt", type=float, default=0.05, help="Decision step, in periods T (at most 1).")
@click.option("--time-limit", type=float, default=200.0, help="Time limit per trial, in T.")
@click.option("--trials", type=click.IntRange(1), default=90_000,
              help="Random starts: L to 9.8 L downstream, within 1.6 L of the source in y and "
                   "z, headings uniform on the sphere, phases uniform in [0, T).")
@click.option("--seed", type=int, default=0, help="Seed of the random starts.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write every parameter and the results here as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Draw the first --plot-trials trajectories in 3D to this PNG.")
@click.option("--plot-trials", type=click.IntRange(1, 200), default=40,
              help="Number of trajectories --plot draws.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def evaluate3d_command(flow, strategy, offset, offset_units, omega, speed, dt, time_limit,
                       trials, seed, json_path, plot_path, plot_trials, progress) -> None:
    """Evaluate the 3D agent (SPEC section 3: pitch and yaw steered by one sensor) from random
    starts (SPEC section 5, 3D: 90,000 over position, two angles and phase); a trial succeeds
    when the agent reaches the source streamwise within the time limit without leaving the box.
    """
    from trailtrack.core.records import write_json
    from trailtrack.dynamics.evaluation3d import evaluate_3d, plot_trajectories_3d, random_starts_3d
    from trailtrack.flows.volume import open_volume

    field = open_volume(flow)
    scale = field.wavelength if offset_units == "lambda" else 1.0
    starts = random_starts_3d(field, trials, seed)
    result = evaluate_3d(field, strategy, offset * scale, omega, speed, starts, dt, time_limit,
                         seed, progress, record_paths=plot_path is not None,
                         path_trials=plot_trials)
    record = result.record()
    record["parameters"]["command"] = {"flow": flow, "strategy": strategy, "offset": offset,
                                       "offset_units": offset_units, "trials": trials}
    s = record["summary"]
    click.echo(f"field       {field.name}  (lambda = {field.wavelength:.4g} L, T = "
               f"{field.period:.4g})")
    click.echo(f"agent       {strategy}, V = {speed:g}, Omega = {omega:g}, sensor at l = "
               f"{offset * scale:+.3g} L")
    click.echo(f"success     {result.success_rate:.1%} of {len(starts):,}   "
               + "  ".join(f"{k}: {v:,}" for k, v in s["outcomes"].items()))
    if s["n_success"]:
        click.echo(f"arrival     mean {s['arrival_time_periods']['mean']:.1f} T; terminal y "
                   f"mean {s['terminal_y']['mean']:+.3f} L, z mean {s['terminal_z']['mean']:+.3f}"
                   f" L, mean distance from the axis {s['terminal_radius_mean']:.3f} L")
    click.echo(f"speed       {result.agent_steps:,} agent-steps in {result.wall_time_s:.2f} s")
    if json_path is not None:
        write_json(json_path, record)
        click.echo(f"wrote {json_path}")
    if plot_path is not None:
        shown = result.success[:result.paths.shape[1]]
        title = (f"3D {strategy}, l = {offset * scale:+.3g} L in {flow}: "
                 f"{shown.mean():.0%} of {shown.size} shown reach the source")
        plot_trajectories_3d(field, result, plot_path, title)
        click.echo(f"wrote {plot_path}")


@main.command("stability")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for portraits.png, basins.png and stability.json.")
@click.option("--omega", type=float, default=1.0, help="Turn rate Omega of the portraits.")
@click.option("--speed", type=float, default=0.25, help="Swimming speed V, in U.")
@click.option("--strategy", type=click.Choice(["excitatory", "inhibitory"]),
              default="excitatory", help="Braitenberg rule.")
@click.option("--offsets", default="-0.25,0,0.25", callback=_floats,
              help="Sensor offsets l / lambda of the portraits.")
@click.option("--map-offsets", default="-0.75:0.75:13", callback=_floats,
              help="Offsets l / lambda of the basin map (list, or start:stop:count).")
@click.option("--map-omegas", default="0.5,1,2,3,5,10", callback=_floats,
              help="Turn rates Omega of the basin map.")
@click.option("--reading", type=click.Choice(["transverse", "longitudinal"]),
              default="transverse", help="Reading of the basin map.")
@click.option("--starts", type=click.IntRange(10), default=1000,
              help="Random starts of the reduced system per map cell.")
@click.option("--trials", type=click.IntRange(10), default=2000,
              help="Protocol trials of the evaluator per map cell.")
@click.option("--seed", type=int, default=0, help="Seed of the starts and trials.")
@click.option("--progress/--no-progress", default=True, help="Show a progress bar.")
def stability_command(out, omega, speed, strategy, offsets, map_offsets, map_omegas, reading,
                      starts, trials, seed, progress) -> None:
    """Phase portraits of the reduced dynamics in the traveling wave (SPEC section 6), and which
    equilibrium attracts over (l, Omega), checked against the evaluator; resumes."""
    from trailtrack.analysis.stability import basin_map, plot_basins, plot_portraits
    from trailtrack.core.records import write_json

    sign = 1 if strategy == "excitatory" else -1
    out.mkdir(parents=True, exist_ok=True)
    portraits = plot_portraits(out / "portraits.png", offsets, omega=omega, speed=speed,
                               sign=sign, seed=seed)
    click.echo(f"wrote {out / 'portraits.png'}")
    path = out / "stability.json"
    record = basin_map(np.array(map_offsets), np.array(map_omegas), reading=reading, sign=sign,
                       speed=speed, starts=starts, trials=trials, seed=seed, path=path,
                       progress=progress)
    record["portraits"] = {k: v for k, v in portraits.items() if k != "attractors"}
    record["portraits"]["attractors"] = {
        key: {name: names.count(name) for name in sorted(set(names))}
        for key, names in portraits["attractors"].items()}
    write_json(path, record)
    plot_basins(record, out / "basins.png")
    click.echo(f"wrote {out / 'basins.png'} and {path}")
    agree = sum((c["upstream"] > 0.5) == (c["evaluator_success"] > 0.5) for c in record["cells"])
    click.echo(f"the reduced system and the evaluator agree on which way {agree} of "
               f"{len(record['cells'])} cells go (majority upstream vs majority success)")


@main.group()
def wake() -> None:
    """Vortical wakes: list, generate, inspect, draw and import gridded, time-periodic wakes."""


@wake.command("list")
def wake_list() -> None:
    """The named wakes, and which are generated already (cached)."""
    click.echo(f"{'default':26s} shipped   {DEFAULT_WAKE}")
    for name, recipe in CATALOGUE.items():
        path = cached_path(name)
        state = "cached  " if path.exists() else "not yet "
        click.echo(f"{name:26s} {state}  {recipe.description}"
                   + (f"  ({path})" if path.exists() else ""))


@wake.command("generate")
@click.argument("name", type=click.Choice(list(CATALOGUE)))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the wake here. [default: the cache, where NAME then loads from]")
@click.option("--cells-per-length", type=click.IntRange(4), default=None,
              help="Lattice cells per body length L. [default: the recipe's: 20 for "
                   "the cylinder, 50 for the foil]")
def wake_generate(name: str, out: Path | None, cells_per_length: int | None) -> None:
    """Compute the named wake with the lattice-Boltzmann generator (pylbm) and store it."""
    import time

    overrides = {} if cells_per_length is None else {"cells_per_length": cells_per_length}
    start = time.perf_counter()
    result = CATALOGUE[name].generate(**overrides)
    target = out or cached_path(name)
    result.save(target)
    meta = result.metadata
    click.echo(f"wrote {target} in {time.perf_counter() - start:.0f} s: St = "
               f"{meta.get('strouhal', float('nan')):.3f}, wavelength {result.wavelength:.3f} L")


@wake.command("pack")
@click.argument("name")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Wake file (.npz) to write.")
@click.option("--box", type=float, nargs=4, default=None,
              help="Keep the grid inside xmin xmax ymin ymax, in L. [default: all of it]")
@click.option("--stride", type=click.IntRange(1), default=1,
              help="Keep every STRIDE-th grid point along x and y.")
@click.option("--precision", type=click.Choice(["float32", "int16"]), default="float32",
              help="Storage of the fields: float32, or int16 spanning each field's range.")
def wake_pack(name: str, out: Path, box, stride: int, precision: str) -> None:
    """Crop, thin and compress the wake NAME into a smaller file (as the shipped default)."""
    source = open_wake(name)
    packed = source.cropped(box or source.bounds.as_tuple(), stride)
    box_text = " ".join(f"{v:g}" for v in box) if box else ""
    packed.metadata["pack_command"] = (
        f"trailtrack wake pack {name} --out {out.name} --stride {stride} --precision {precision}"
        + (f" --box {box_text}" if box else ""))
    packed.save(out, precision=precision)
    click.echo(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB): {packed.x.size} x "
               f"{packed.y.size} x {packed.t.size}, {precision}")


@wake.command("info")
@click.argument("name")
@click.option("--json", "as_json", is_flag=True, help="Print the metadata as JSON.")
def wake_info(name: str, as_json: bool) -> None:
    """Metadata of the wake NAME (default, a named wake or a file): source, Re, strouhal,
    wavelength, grid, solver and the command that made it."""
    info = open_wake(name).parameters()
    if as_json:
        click.echo(json.dumps(info, indent=2))
        return
    for key, value in info.items():
        click.echo(f"{key:16s} {json.dumps(value)}")


@wake.command("show")
@click.argument("name")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="PNG to draw to.")
@click.option("--time", "phase", type=float, default=0.0,
              help="Time of the frame, in periods T.")
def wake_show(name: str, out: Path, phase: float) -> None:
    """Draw vorticity, speed, pressure and odor of the wake NAME at one time, each with its
    signal along the line through the source beneath it."""
    from trailtrack.tasks.plots import plot_wake_frame

    field = open_wake(name)
    plot_wake_frame(field, phase * field.period, out, title=f"{name} at t = {phase:g} T")
    click.echo(f"wrote {out}")


@wake.command("import")
@click.argument("files", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Wake file (.npz) to write.")
@click.option("--cycle", type=float, required=True,
              help="Time the frames span before they repeat (frames evenly spaced over it), in "
                   "the data's time units scaled to L/U.")
@click.option("--period", type=float, default=None,
              help="Shedding period T, if the cycle holds several. [default: the cycle]")
@click.option("--spacing", type=float, default=0.1, help="Grid spacing, in L.")
@click.option("--box", type=float, nargs=4, default=None,
              help="Grid box xmin xmax ymin ymax, in L, in the SPEC frame (stream toward -x). "
                   "[default: the data's bounding box]")
@click.option("--velocity", default="U:0,U:1",
              help="Point data of the velocity components, as name or name:component, "
                   "comma-separated.")
@click.option("--pressure", default="p", help="Point data of the pressure ('' if none).")
@click.option("--vorticity", default="",
              help="Point data of the vorticity. [default: computed from the velocity]")
@click.option("--odor", default="", help="Point data of a passive scalar ('' if none).")
@click.option("--flip-x", is_flag=True,
              help="Mirror x (the data's stream runs toward +x; the SPEC's toward -x).")
@click.option("--trailing-edge", type=float, nargs=2, default=(0.0, 0.0),
              help="Source trailing edge x y, in L, in the SPEC frame (the swimmers' goal).")
@click.option("--wavelength", type=float, default=None,
              help="Wake wavelength, in L. [default: measured from v along y = trailing-edge y]")
def wake_import(files, out, cycle, period, spacing, box, velocity, pressure, vorticity, odor,
                flip_x, trailing_edge, wavelength) -> None:
    """Import CFD frames (VTK, VTU, XDMF, anything meshio reads; one file per frame, in time
    order) onto a regular grid as a wake file."""
    from trailtrack.flows.importers import import_meshio

    components = tuple(velocity.split(","))
    if len(components) != 2:
        raise ParameterError(f"--velocity needs two comma-separated components (got {velocity!r})")
    result = import_meshio(list(files), cycle, spacing=spacing, box=box, velocity=components,
                           pressure=pressure or None, vorticity=vorticity or None,
                           odor=odor or None, flip_x=flip_x, period=period,
                           wavelength=wavelength, trailing_edge=trailing_edge)
    result.save(out)
    click.echo(f"wrote {out}: {result.t.size} frames on a {result.x.size} x {result.y.size} grid, "
               f"wavelength {result.wavelength:.3g} L")


def _swimmer_line(swimmer: dict) -> str:
    controller = swimmer["controller"]
    if "omega" not in swimmer:  # the fish
        return (f"swimmer     {controller['name']} on the {swimmer['body']}, sign "
                f"{controller['sign']:+d}, gain {controller['gain']:g}")
    return (f"swimmer     {controller['name']}, V = {swimmer['speed']:g}, Omega = "
            f"{swimmer['omega']:g}, turning radius {swimmer['turning_radius']:.3g} L")


def _print_summary(record: dict) -> None:
    s = record["summary"]
    p = record["parameters"]
    sensors = p["swimmer"]["sensors"]
    arrival = s["arrival_time_periods"]
    lines = [
        f"field       {p['field']['name']}  (lambda = {p['field']['wavelength']:g} L, "
        f"T = {p['field']['period']:g})",
        _swimmer_line(p["swimmer"]),
        "sensors     " + "; ".join(
            f"{x['reading']} {x['quantity']} at l = {x['offset']:+.3g} L"
            + (f", delay {x['delay']:g}" if x["delay"] else "") for x in sensors),
        f"trials      {record['n_trials']:,}   dt = {p['dt_periods']:g} T, "
        f"limit {p['time_limit_periods']:g} T",
        f"success     {record['success_rate']:.1%}   "
        + "  ".join(f"{k}: {v:,}" for k, v in s["outcomes"].items()),
    ]
    if arrival["mean"] is not None:
        lines.append(f"arrival     mean {arrival['mean']:.1f} T, median {arrival['median']:.1f} T")
        lines.append(f"terminal y  mean {s['terminal_y']['mean']:+.3f} L, "
                     f"mean |y| {s['terminal_abs_y_mean']:.3f} L")
    if s["flow_agreement_mean"] is not None:
        lines.append(f"flow        agreement {s['flow_agreement_mean']:+.3f}, "
                     f"thrust {s['thrust_mean']:.3f}")
    rate = record["agent_steps_per_s"]
    rate_text = f"{rate / 1e6:.1f} M/s" if rate >= 1e5 else f"{rate / 1e3:.1f} k/s"
    lines.append(f"speed       {record['agent_steps']:,} agent-steps in "
                 f"{record['wall_time_s']:.2f} s ({rate_text})")
    click.echo("\n".join(lines))

