"""``trailtrack robustness``: both Braitenberg rules and trained policies against the decision
step and the detection threshold (:func:`analysis.robustness.robustness`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    _floats,
    compose,
    field_option,
    offset_option,
    offset_units_option,
    omega_option,
    only_with,
    out_option,
    policy_option,
    progress_option,
    quantity_option,
    ray_option,
    reading_option,
    restart_option,
    rules,
    seed_option,
    sensor_offset,
    trials_option,
    workers_option,
)

_options = compose(
    field_option(),
    quantity_option(help="Sensed quantity of the rules. [default: speed; odor in the plumes]"),
    reading_option(help="Sensor reading of the rules. [default: transverse]"),
    offset_option(help="The rules' sensor offset l, in --offset-units."),
    offset_units_option(),
    omega_option(help="The rules' turn rate Omega, in U/L."),
    policy_option("A training instance folder trained in --field, or a policy in one "
                  "(INSTANCE/best.npz); repeat for several.", multiple=True),
    click.option("--dts", default="0.05,0.1,0.2,0.3,0.4,0.5", callback=_floats,
                 help="Decision steps, in periods T."),
    click.option("--thresholds", default="0,0.0001,0.001,0.01,0.1", callback=_floats,
                 help="Detection thresholds s_min, as fractions of the largest gradient."),
    trials_option(default="5000", help="Protocol trials per cell ('full': all 76,500)."),
    seed_option(help="Seed of the trial subset."),
    workers_option(),
    ray_option(),
    out_option("Folder for robustness.json (resumed from) and robustness.png."),
    restart_option(),
    progress_option(),
)


@_options
@rules(only_with("policies", ("trust_pickle",)))
def robustness(field, quantity, reading, offset, offset_units, omega, policies, trust_pickle,
               dts, thresholds, trials, seed, workers, ray, out, restart, progress) -> None:
    """Success of both Braitenberg rules and of trained policies against the decision step and
    the detection threshold, on the same trials; resumes."""
    from trailtrack.analysis import robustness as study
    from trailtrack.analysis.cells import study_in_folder
    from trailtrack.swimmer.agent import default_quantity, default_reading

    offset, offset_units = sensor_offset(offset, offset_units)
    record = study_in_folder(study.robustness, study.plot, out, "robustness",
                             restart=restart, flow=field,
                             quantity=quantity or default_quantity(field),
                             reading=reading or default_reading(field, "excitatory"),
                             offset=offset,
                             offset_units=offset_units, omega=omega, policies=policies,
                             dts=dts, thresholds=thresholds, trials=trials, seed=seed,
                             progress=progress, trust_pickle=trust_pickle, workers=workers,
                             ray=ray)
    click.echo(study.markdown(record))
    click.echo(f"wrote {out / 'robustness.json'} and {out / 'robustness.png'}")
