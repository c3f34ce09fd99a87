"""``trailtrack survey``: both Braitenberg rules with every sensed quantity, reading and sensor
side in one field (:func:`analysis.survey.survey_named`)."""

from __future__ import annotations

import click

from trailtrack.cli.options import (
    compose,
    device_option,
    field_option,
    json_option,
    omega_option,
    only_with,
    progress_option,
    protocol_option,
    ray_option,
    restart_option,
    rules,
    seed_option,
    speed_option,
    threshold_option,
    trials_option,
    workers_option,
)

_options = compose(
    field_option(),
    protocol_option(),
    trials_option(help="'full' for the 76,500-trial protocol, or a number drawn from it "
                       "(seeded)."),
    omega_option(),
    speed_option(),
    threshold_option(help="Detection threshold s_min."),
    click.option("--relative-threshold", is_flag=True,
                 help="Read --threshold as a fraction of each quantity's largest gradient."),
    seed_option(help="Seed of the trial subset."),
    json_option("Record (and resume from) the cells here."),
    restart_option("the --json record"),
    workers_option(),
    ray_option(),
    device_option(),
    progress_option(),
)


@_options
@rules(only_with("json_path", ("restart",)))
def survey(field, protocol, trials, omega, speed, threshold, relative_threshold, seed,
           json_path, restart, workers, ray, device, progress) -> None:
    """Both Braitenberg rules with every sensed quantity, transverse and longitudinal readings,
    the sensor a quarter wavelength behind and ahead: a table of success rates."""
    from trailtrack.analysis.survey import markdown_table, survey_named

    if restart and json_path is not None:
        json_path.unlink(missing_ok=True)
    record = survey_named(field, protocol=protocol, trials=trials, omega=omega, speed=speed,
                          threshold=threshold, relative_threshold=relative_threshold, seed=seed,
                          path=json_path, progress=progress, device=device, workers=workers,
                          ray=ray)
    p = record["parameters"]
    scale = " of each largest gradient" if relative_threshold else ""
    click.echo(f"{p['field']['name']}, {p['n_trials']:,} trials ({protocol} protocol: dt = "
               f"{p['dt_periods']:.4g} T, limit {p['time_limit_periods']:.4g} T), "
               f"Omega = {omega:g}, "
               f"V = {speed:g}, s_min = {threshold:g}{scale}, "
               f"lambda = {p['field']['wavelength']:.3g} L\n")
    click.echo(markdown_table(record))
