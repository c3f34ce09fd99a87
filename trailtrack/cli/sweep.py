"""``trailtrack sweep``: success over sensor offset by turning radius
(:func:`analysis.sweep.sweep`)."""

from __future__ import annotations

import time

import click
import numpy as np

from trailtrack.cli.options import (
    _floats,
    _log_floats,
    compose,
    device_option,
    field_option,
    offset_units_option,
    out_option,
    progress_option,
    protocol_option,
    quantity_option,
    ray_option,
    reading_option,
    restart_option,
    seed_option,
    speed_option,
    strategy_option,
    trials_option,
    workers_option,
)
from trailtrack.swimmer.controllers import RULES

_options = compose(
    field_option(),
    quantity_option(),
    reading_option(help="Sensor reading of the rules. [default: transverse]"),
    strategy_option((*RULES, "both"),
                    help="Braitenberg rule, or both (a heatmap each)."),
    click.option("--offsets", default="-0.75:0.75:16", callback=_floats,
                 help="Sensor offsets l (list, or start:stop:count), in --offset-units."),
    offset_units_option("--offsets"),
    click.option("--radii", default="0.025:0.5:16", callback=_log_floats,
                 help="Turning radii V / (Omega L) (list, or start:stop:count, log-spaced)."),
    trials_option(help="'full' for the 76,500-trial protocol per cell, or a number drawn from "
                       "it."),
    speed_option(),
    protocol_option(),
    seed_option(help="Seed of the trial subset and the noise."),
    workers_option(),
    ray_option(),
    out_option("Folder for sweep.json (resumed from) and sweep.png."),
    restart_option(),
    device_option(),
    progress_option(),
)


@_options
def sweep(field, quantity, reading, strategy, offsets, offset_units, radii, trials, speed,
          protocol, seed, workers, ray, out, restart, device, progress) -> None:
    """Success rate over sensor offset by turning radius (docs/science.md section 5.5), a
    heatmap per rule with the RL training point marked; cells run in parallel and an
    interrupted sweep resumes."""
    from trailtrack.analysis import sweep as study
    from trailtrack.analysis.cells import study_in_folder
    from trailtrack.swimmer.agent import default_quantity, default_reading

    strategies = study.STRATEGIES if strategy == "both" else (strategy,)
    start = time.perf_counter()
    record = study_in_folder(study.sweep, study.plot, out, "sweep",
                             restart=restart, flow=field,
                             quantity=quantity or default_quantity(field),
                             reading=reading or default_reading(field, strategies[0]),
                             strategies=strategies,
                             offsets=np.array(offsets), offset_units=offset_units,
                             radii=np.array(radii), trials=trials, speed=speed,
                             protocol=protocol, seed=seed,
                             workers=workers, progress=progress, device=device, ray=ray)
    wall = time.perf_counter() - start
    steps = sum(c["agent_steps"] for c in record["cells"])
    for name in strategies:
        click.echo(f"\n{name} (success %, {record['parameters']['trials']} trials per cell)\n")
        click.echo(study.markdown(record, name))
    click.echo(f"\nwrote {out / 'sweep.json'} and {out / 'sweep.png'}: {len(record['cells'])} "
               f"cells, {steps:,} agent-steps, this run {wall:.0f} s")
