"""``trailtrack stats``: the statistics of successful trajectories and of the gradient's
direction (:func:`analysis.stats.trajectory_statistics`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    belongs_to,
    compose,
    field_option,
    offset_option,
    offset_units_option,
    omega_option,
    out_option,
    progress_option,
    protocol_option,
    quantity_option,
    reading_option,
    restart_option,
    rules,
    seed_option,
    sensor_offset,
    speed_option,
    strategy_option,
    tau_option,
    trials_option,
)
from trailtrack.swimmer import STRATEGIES

_options = compose(
    field_option(),
    quantity_option(),
    reading_option(help="Sensor reading. [default: transverse; raw for temporal difference]"),
    strategy_option(STRATEGIES[:4], help="Controller (as for 'trailtrack evaluate')."),
    offset_option(help="Sensor offset l, in --offset-units."),
    offset_units_option(),
    omega_option(),
    speed_option(),
    tau_option(),
    protocol_option(),
    trials_option(help="'full' for the 76,500-trial protocol, or a number drawn from it."),
    click.option("--path-trials", type=click.IntRange(1), default=1000,
                 help="Trials whose paths are sampled for the gradient's direction."),
    seed_option(help="Seed of the trial subsets."),
    out_option("Folder for stats.json (resumed from) and stats.png."),
    restart_option(),
    progress_option(),
)

_HISTOGRAMS = (("terminal_y", "terminal y/L"), ("arrival_time_periods", "arrival (T)"),
               ("flow_agreement", "flow agreement"), ("thrust", "thrust"))


@_options
@rules(belongs_to("strategy", {"temporal-difference": ("tau",),
                               "temporal-difference-inverse": ("tau",)}))
def stats(field, quantity, reading, strategy, offset, offset_units, omega, speed, tau, protocol,
          trials, path_trials, seed, out, restart, progress) -> None:
    """Histograms of terminal y/L, arrival time, flow agreement and thrust of the successful
    trials, and the gradient's direction on a grid of the field against along the paths."""
    from trailtrack.analysis import stats as study
    from trailtrack.analysis.cells import study_in_folder
    from trailtrack.swimmer.agent import default_quantity, default_reading

    offset, offset_units = sensor_offset(offset, offset_units)
    record = study_in_folder(study.trajectory_statistics, study.plot, out, "stats",
                             restart=restart, flow=field,
                             quantity=quantity or default_quantity(field),
                             reading=reading or default_reading(field, strategy),
                             strategy=strategy, offset=offset, offset_units=offset_units,
                             omega=omega, speed=speed, tau=tau, protocol=protocol,
                             trials=trials,
                             path_trials=path_trials, seed=seed, progress=progress)
    outcomes, directions = study.part(record, "outcomes"), study.part(record, "directions")
    click.echo(f"success {100 * outcomes['success_rate']:.1f} % of {outcomes['n_trials']:,}")
    for key, label in _HISTOGRAMS:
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
