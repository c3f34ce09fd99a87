"""The ``trailtrack`` command: the ``main`` group and its commands, one module each.

A command parses its options (declared once in :mod:`trailtrack.cli.options`), calls the
library and prints; a bad parameter met deep in the library becomes a one-line usage error.
"""

from __future__ import annotations

import click

from trailtrack.cli import (
    design,
    evaluate,
    evaluate3d,
    render,
    reproduce,
    robustness,
    stability,
    stats,
    survey,
    sweep,
    temporal,
    train,
    wake,
)
from trailtrack.core.validation import ParameterError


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


COMMANDS = {
    "evaluate": evaluate.evaluate,
    "render": render.render,
    "train": train.train,
    "train-report": train.train_report,
    "train-convert": train.train_convert,
    "survey": survey.survey,
    "robustness": robustness.robustness,
    "sweep": sweep.sweep,
    "stats": stats.stats,
    "temporal": temporal.temporal,
    "design": design.design,
    "evaluate3d": evaluate3d.evaluate3d,
    "stability": stability.stability,
    "reproduce": reproduce.reproduce,
}
"""The commands of ``trailtrack``, by name (``--help`` lists them alphabetically)."""

for _name, _function in COMMANDS.items():
    main.command(_name)(_function)
_wake = main.group("wake")(wake.wake)
for _name, _function in wake.COMMANDS.items():
    _wake.command(_name)(_function)
