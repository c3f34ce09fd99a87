"""``trailtrack evaluate``: the evaluation protocol for one strategy (or a trained policy) in one
field (:func:`analysis.evaluate.evaluate_named`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    FIELD_HELP,
    agent_option,
    belongs_to,
    compose,
    device_option,
    dt_option,
    field_option,
    field_takes,
    ignored_with,
    json_option,
    only_with,
    plot_option,
    policy_option,
    precision_option,
    progress_option,
    protocol_option,
    rules,
    seed_option,
    sensor_offset,
    sensor_options,
    swimmer_options,
    time_limit_option,
    trials_option,
    wave_options,
)
from trailtrack.core.constants import FISH_CONTROL_TIMESTEP

_options = compose(
    field_option(default=None, help=FIELD_HELP + " [default: 'default'; with --policy, the "
                 "field it was trained in]"),
    policy_option("A training instance folder ('trailtrack train'), or a policy in one "
                  "(INSTANCE/best.npz): evaluate it (deterministic actions, its own sensors "
                  "and speed) instead of a rule."),
    sensor_options(),
    agent_option("Body: the kinematic unicycle, or the three-link fish simulated in MuJoCo "
                 f"(Braitenberg rules on its joints; decides every {FISH_CONTROL_TIMESTEP:g} "
                 "L/U)."),
    swimmer_options(),
    protocol_option(),
    dt_option(default=None, help="Decision step, in periods T (at most 1). [default: the "
              "protocol's: 0.05 T (text), 0.05 L/U (study)]"),
    time_limit_option(default=None, help="Time limit per trial, in periods T. [default: the "
                      "protocol's: 200 T (text), 203.5 L/U (study)]"),
    trials_option(),
    seed_option(),
    wave_options(),
    json_option(),
    plot_option("Draw a sample of trajectories over the field to this PNG."),
    click.option("--plot-trials", type=click.IntRange(1, 500), default=40,
                 help="Number of trajectories --plot draws."),
    click.option("--threads", type=click.IntRange(1), default=None,
                 help="Worker threads of the compiled kernel. [default: all cores]"),
    device_option(),
    precision_option(),
    progress_option(),
)


@_options
@rules(ignored_with("policy", ("strategy", "quantity", "reading", "offset", "offset_units",
                               "threshold", "noise", "delay", "omega", "speed", "tau", "gain",
                               "dt"),
                    "which senses, turns, swims and decides as it was trained"),
       belongs_to("agent", {"unicycle": ("dt", "omega", "speed", "tau", "gain", "policy",
                                         "plot_path", "plot_trials"), "fish": ()}),
       belongs_to("strategy", {"temporal-difference": ("tau",),
                               "temporal-difference-inverse": ("tau",),
                               "proportional": ("gain",)}),
       only_with("policy", ("trust_pickle",)), only_with("plot_path", ("plot_trials",)),
       field_takes(("amplitude", "wavelength", "frequency"), ("traveling-wave",),
                   "the traveling wave's"),
       belongs_to("device", {"cuda": ("precision",)}))
def evaluate(field, policy, trust_pickle, quantity, reading, offset, offset_units, threshold,
             noise, delay, agent, strategy, omega, speed, tau, gain, protocol, dt, time_limit,
             trials, seed, amplitude, wavelength, frequency, json_path, plot_path, plot_trials,
             threads, device, precision, progress) -> None:
    """Run the evaluation protocol (docs/science.md section 5) for one strategy in one field.

    Starts on a 45 x 17 grid from L to about 10 L downstream of the source, 0.2 L apart, with
    20 headings and 5 wake phases each; a trial succeeds when the swimmer reaches the source
    streamwise within the time limit without leaving the flow domain (--protocol study: the
    study code's grid, domain and times instead). Prints a summary and, with
    --json, writes success_rate, n_trials, agent_steps, parameters, summary and, apart, the
    run's timing (wall_time_s, agent_steps_per_s, compile_s).
    """
    from trailtrack.analysis.evaluate import evaluate_named
    from trailtrack.core.records import write_json

    offset, offset_units = sensor_offset(offset, offset_units)
    record = evaluate_named(
        field, policy=policy, agent=agent, quantity=quantity, reading=reading,
        strategy=strategy, offset=offset, offset_units=offset_units, omega=omega, speed=speed,
        dt=dt, time_limit=time_limit, protocol=protocol, threshold=threshold, noise=noise,
        delay=delay, tau=tau, gain=gain, trials=trials, seed=seed, amplitude=amplitude,
        wavelength=wavelength, frequency=frequency, plot=plot_path, plot_trials=plot_trials,
        threads=threads, progress=progress, trust_pickle=trust_pickle, device=device,
        precision=precision)
    print_summary(record)
    if json_path is not None:
        write_json(json_path, record)
        click.echo(f"wrote {json_path}")
    if plot_path is not None and agent == "unicycle":
        click.echo(f"wrote {plot_path}")


def _swimmer_line(swimmer: dict) -> str:
    controller = swimmer["controller"]
    if "omega" not in swimmer:  # the fish
        return (f"swimmer     {controller['name']} on the {swimmer['body']}, sign "
                f"{controller['sign']:+d}, gain {controller['gain']:g}")
    return (f"swimmer     {controller['name']}, V = {swimmer['speed']:g}, Omega = "
            f"{swimmer['omega']:g}, turning radius {swimmer['turning_radius']:.3g} L")


def print_summary(record: dict) -> None:
    """The record of an evaluation in a screenful."""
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
        f"limit {p['time_limit_periods']:g} T, protocol {p['command'].get('protocol', 'text')}",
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
    timing = record["timing"]
    rate = timing["agent_steps_per_s"]
    rate_text = f"{rate / 1e6:.1f} M/s" if rate >= 1e5 else f"{rate / 1e3:.1f} k/s"
    device = record["parameters"].get("device")
    where = f", on {device} ({record['parameters']['precision']} field)" if device else ""
    lines.append(f"speed       {record['agent_steps']:,} agent-steps in "
                 f"{timing['wall_time_s']:.2f} s ({rate_text}{where})")
    click.echo("\n".join(lines))
