"""``trailtrack temporal``: the temporal-difference rules and the delayed Braitenberg rules over
tau by Omega (:func:`analysis.temporal.temporal_study`)."""

from __future__ import annotations

import click

from trailtrack.analysis.temporal import STRATEGIES
from trailtrack.cli.options import (
    _floats,
    compose,
    field_option,
    out_option,
    progress_option,
    quantity_option,
    ray_option,
    reading_option,
    restart_option,
    seed_option,
    speed_option,
    trials_option,
    workers_option,
)

_options = compose(
    field_option(default="turbulent-plume"),
    quantity_option(help="Sensed quantity. [default: odor in the plumes, speed elsewhere]"),
    reading_option("transverse", ("transverse", "longitudinal"),
                   help="Reading of the time-delay (Braitenberg) rules."),
    click.option("--strategy", "strategies", multiple=True,
                 type=click.Choice(STRATEGIES),
                 help="Strategies (repeat for several). [default: both temporal-difference "
                      "rules; in a field with gradients the delayed excitatory and inhibitory "
                      "rules too]"),
    click.option("--taus", default="0.05,0.1,0.2,0.3,0.5,0.75,1", callback=_floats,
                 help="Intervals tau, in periods T (whole numbers of the 0.05 T decision "
                      "step)."),
    click.option("--omegas", default="0.5,1,2,3,5,10", callback=_floats,
                 help="Turn rates Omega, in U/L."),
    trials_option(default="2000", help="Protocol trials per cell ('full': all 76,500)."),
    speed_option(),
    seed_option(help="Seed of the trial subset and the plume."),
    workers_option(),
    ray_option(),
    out_option("Folder for temporal.json (resumed from) and temporal.png."),
    restart_option(),
    progress_option(),
)


@_options
def temporal(field, quantity, reading, strategies, taus, omegas, trials, speed, seed, workers,
             ray, out, restart, progress) -> None:
    """Success of the temporal-difference rules (raw value now against tau ago) and of the
    Braitenberg rules with a sense-to-response delay tau, over tau by Omega; resumes."""
    from trailtrack.analysis import temporal as study
    from trailtrack.analysis.cells import study_in_folder

    record = study_in_folder(study.temporal_study, study.plot, out, "temporal",
                             restart=restart, flow=field,
                             quantity=quantity, reading=reading,
                             strategies=strategies or None, taus=taus, omegas=omegas,
                             trials=trials, speed=speed, seed=seed, workers=workers,
                             ray=ray, progress=progress)
    for name in record["parameters"]["strategies"]:
        click.echo(f"\n{name} (success %, {record['parameters']['trials']} trials per cell)\n")
        click.echo(study.markdown(record, name))
    click.echo(f"\nwrote {out / 'temporal.json'} and {out / 'temporal.png'}")
