"""``trailtrack stability``: the reduced dynamics in the traveling wave, its phase portraits and
basins checked against the evaluator (:func:`analysis.stability.stability_study`)."""

from __future__ import annotations

from pathlib import Path

import click

from trailtrack.cli.options import (
    _floats,
    compose,
    omega_option,
    out_option,
    progress_option,
    ray_option,
    reading_option,
    restart_option,
    seed_option,
    speed_option,
    strategy_option,
    workers_option,
)
from trailtrack.swimmer.controllers import RULES

_options = compose(
    out_option("Folder for portraits.png, basins.png and stability.json."),
    omega_option(1.0, help="Turn rate Omega of the portraits, in U/L."),
    speed_option(),
    strategy_option(RULES, help="Braitenberg rule."),
    click.option("--offsets", default="-0.25,0,0.25", callback=_floats,
                 help="Sensor offsets l / lambda of the portraits."),
    click.option("--map-offsets", default="-0.75:0.75:13", callback=_floats,
                 help="Offsets l / lambda of the basin map (list, or start:stop:count)."),
    click.option("--map-omegas", default="0.5,1,2,3,5,10", callback=_floats,
                 help="Turn rates Omega of the basin map, in U/L."),
    reading_option("transverse", ("transverse", "longitudinal"),
                   help="Reading of the basin map."),
    click.option("--starts", type=click.IntRange(10), default=1000,
                 help="Random starts of the reduced system per map cell."),
    click.option("--trials", type=click.IntRange(10), default=2000,
                 help="Protocol trials of the evaluator per map cell."),
    seed_option(help="Seed of the starts and trials."),
    workers_option(),
    ray_option("basin map's cells"),
    restart_option(),
    progress_option(),
)


@_options
def stability(out: Path, omega, speed, strategy, offsets, map_offsets, map_omegas, reading,
              starts, trials, seed, workers, ray, restart, progress) -> None:
    """Phase portraits of the reduced dynamics in the traveling wave (docs/science.md section
    6), and which equilibrium attracts over (l, Omega), checked against the evaluator;
    resumes."""
    from trailtrack.analysis.stability import agreement, stability_study

    record = stability_study(out, offsets=offsets, omega=omega, speed=speed, strategy=strategy,
                             map_offsets=map_offsets, map_omegas=map_omegas, reading=reading,
                             starts=starts, trials=trials, seed=seed, restart=restart,
                             progress=progress, workers=workers, ray=ray)
    click.echo(f"wrote {out / 'portraits.png'}")
    click.echo(f"wrote {out / 'basins.png'} and {out / 'stability.json'}")
    click.echo(f"the reduced system and the evaluator agree on which way {agreement(record)} "
               f"of {len(record['cells'])} cells go (majority upstream vs majority success)")
