"""``trailtrack evaluate3d``: the 3D agent from random starts in a volume field
(:func:`analysis.evaluate.evaluate_volume`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    compose,
    dt_option,
    field_option,
    json_option,
    offset_option,
    offset_units_option,
    omega_option,
    plot_option,
    progress_option,
    seed_option,
    sensor_offset,
    speed_option,
    strategy_option,
    time_limit_option,
)
from trailtrack.swimmer.controllers import RULES

_options = compose(
    field_option(default="wave3d",
                 help="3D field: 'wave3d' (the traveling wave in a box), "
                      "'fish3d-re2400-st0.42' (the CFD wake of an undulating 3D fish, generated "
                      "on first use: about 35 min of one core), 'extruded-default' "
                      "(the shipped 2D wake's flow speed with a Gaussian envelope across z: a "
                      "constructed field, not a 3D wake), or a volume file (.npz, see "
                      "flows.volume); 'extruded_default' too."),
    strategy_option(RULES,
                    help="Braitenberg rule on both readings: excitatory (yaw +Omega sgn(n . "
                         "grad g), pitch -Omega sgn(b . grad g)) or inhibitory (both signs "
                         "flipped)."),
    offset_option(),
    offset_units_option(),
    omega_option(help="Maximum pitch and yaw rate Omega, in U/L."),
    speed_option(),
    dt_option(),
    time_limit_option(),
    click.option("--trials", type=click.IntRange(1), default=90_000,
                 help="Random starts: L to 9.8 L downstream, within 1.6 L of the source in y "
                      "and z, headings uniform on the sphere, phases uniform in [0, T)."),
    seed_option(help="Seed of the random starts."),
    json_option(),
    plot_option("Draw the first --plot-trials trajectories in 3D to this PNG."),
    click.option("--plot-trials", type=click.IntRange(1, 200), default=40,
                 help="Number of trajectories --plot draws."),
    progress_option(),
)


@_options
def evaluate3d(field, strategy, offset, offset_units, omega, speed, dt, time_limit, trials,
               seed, json_path, plot_path, plot_trials, progress) -> None:
    """Evaluate the 3D agent (docs/science.md section 3.4: pitch and yaw steered by one sensor)
    from random starts (section 5.1, 3D: 90,000 over position, two angles and phase); a trial
    succeeds when the agent reaches the source streamwise within the time limit without leaving
    the box.
    """
    from trailtrack.analysis.evaluate import evaluate_volume
    from trailtrack.core.records import write_json

    offset, offset_units = sensor_offset(offset, offset_units)
    record = evaluate_volume(field, strategy=strategy, offset=offset, offset_units=offset_units,
                             omega=omega, speed=speed, dt=dt, time_limit=time_limit,
                             trials=trials, seed=seed, plot=plot_path, plot_trials=plot_trials,
                             progress=progress)
    p, s = record["parameters"], record["summary"]
    click.echo(f"field       {p['field']['name']}  (lambda = {p['field']['wavelength']:.4g} L, "
               f"T = {p['field']['period']:.4g})")
    click.echo(f"agent       {strategy}, V = {speed:g}, Omega = {omega:g}, sensor at l = "
               f"{p['agent']['sensor']['offset']:+.3g} L")
    click.echo(f"success     {record['success_rate']:.1%} of {record['n_trials']:,}   "
               + "  ".join(f"{k}: {v:,}" for k, v in s["outcomes"].items()))
    if s["n_success"]:
        click.echo(f"arrival     mean {s['arrival_time_periods']['mean']:.1f} T; terminal y "
                   f"mean {s['terminal_y']['mean']:+.3f} L, z mean {s['terminal_z']['mean']:+.3f}"
                   f" L, mean distance from the axis {s['terminal_radius_mean']:.3f} L")
    click.echo(f"speed       {record['agent_steps']:,} agent-steps in "
               f"{record['timing']['wall_time_s']:.2f} s")
    if json_path is not None:
        write_json(json_path, record)
        click.echo(f"wrote {json_path}")
    if plot_path is not None:
        click.echo(f"wrote {plot_path}")
