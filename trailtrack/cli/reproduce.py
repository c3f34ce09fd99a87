"""``trailtrack reproduce``: the study's findings beside trailtrack's, under both protocols
(:func:`analysis.reproduce.reproduce`)."""

from __future__ import annotations

import click

from trailtrack.analysis.finding import TRAINING
from trailtrack.cli.options import (
    compose,
    device_option,
    out_option,
    progress_option,
    ray_option,
    restart_option,
    workers_option,
)

_options = compose(
    out_option("Folder of the report (report.md, report.json, table3.png) and its cache."),
    click.option("--quick", is_flag=True,
                 help="Shipped fields only (and wakes already generated), 5,000 trials per "
                      "measurement."),
    click.option("--only", default=None,
                 help="Comma-separated groups of findings (table3, table2, robust, temporal, "
                      "vorticity, text), or the starts of findings' keys (table2-speed, "
                      "table3-cylinder). [default: all]"),
    click.option("--trials", type=click.IntRange(1), default=None,
                 help="Trials per measurement. [default: 5,000 with --quick, else all]"),
    click.option("--protocols", default=None,
                 help="Comma-separated protocols to measure under: text, study. [default: "
                      "both]"),
    click.option("--train-instances", type=click.IntRange(1), default=TRAINING[0],
                 show_default=True, help="Table II: training instances per cue and protocol."),
    click.option("--train-episodes", type=click.IntRange(1), default=TRAINING[1],
                 show_default=True, help="Table II: episodes per instance (the study's PPO "
                                         "preset)."),
    click.option("--generate/--no-generate", default=None,
                 help="Generate the catalogued wakes not yet available (about an hour of CFD "
                      "each). [default: generate, except with --quick]"),
    workers_option(),
    ray_option("sweeps' cells and trainings' instances"),
    restart_option("the measurements, sweeps and trainings"),
    device_option(),
    progress_option(),
)


def _listed(text: str | None) -> tuple[str, ...] | None:
    return tuple(part.strip() for part in text.split(",")) if text else None


@_options
def reproduce(out, quick, only, trials, protocols, train_instances, train_episodes, generate,
              workers, ray, restart, device, progress) -> None:
    """Measure every finding of the study under the text and the study protocol, beside its
    published value, with a verdict and the reason for each difference; resumable."""
    from trailtrack.analysis.reproduce import reproduce as run

    report = run(out, quick=quick, only=_listed(only), trials=trials,
                 training=(train_instances, train_episodes), protocols=_listed(protocols),
                 workers=workers, generate=generate, restart=restart, progress=progress,
                 device=device, ray=ray)
    verdicts = [r["verdict"] for r in report["rows"]]
    kinds = ("agrees", "differs", "reduced budget", "open", "not run")
    click.echo(f"wrote {out}/report.md: " + ", ".join(
        f"{verdicts.count(v)} {v}" for v in kinds if v in verdicts)
        + f" (measured in {report['wall_time_s']:.0f} s)")
