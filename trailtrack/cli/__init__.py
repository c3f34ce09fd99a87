"""The ``trailtrack`` command: the ``main`` group and its commands, one module each.

A command parses its options (declared once in :mod:`trailtrack.cli.options`), calls the
library and prints; a bad parameter met deep in the library becomes a one-line usage error.
"""

from __future__ import annotations

import click

from trailtrack.core.mpi import JobFailed
from trailtrack.core.validation import ParameterError


class _Command(click.Command):
    """Turns a bad parameter met deep in the library into a one-line usage error, and a
    failed MPI job into a one-line error."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except ParameterError as error:
            raise click.UsageError(str(error), ctx) from None
        except JobFailed as error:
            raise click.ClickException(str(error)) from None


class _Group(click.Group):
    """Imports a command's module only when the command is asked for (``lazy``: name ->
    ``module:function``), so that one command pays for no other's imports."""

    command_class = _Command
    group_class = type  # subgroups are _Group too, so their commands are _Command

    def __init__(self, *args, lazy: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in self.lazy and name not in self.commands:
            import importlib

            path, function = self.lazy[name].split(":")
            module = importlib.import_module(f"trailtrack.cli.{path}")
            made = getattr(module, function)
            if hasattr(module, "COMMANDS"):  # a group: the module's own commands under it
                group = self.group(name)(made)
                for sub, command in module.COMMANDS.items():
                    group.command(sub)(command)
            else:
                self.command(name)(made)
        return super().get_command(ctx, name)


COMMANDS = {
    "evaluate": "evaluate:evaluate",
    "render": "render:render",
    "train": "train:train",
    "train-report": "train:train_report",
    "train-convert": "train:train_convert",
    "survey": "survey:survey",
    "robustness": "robustness:robustness",
    "sweep": "sweep:sweep",
    "stats": "stats:stats",
    "temporal": "temporal:temporal",
    "design": "design:design",
    "evaluate3d": "evaluate3d:evaluate3d",
    "stability": "stability:stability",
    "reproduce": "reproduce:reproduce",
    "wake": "wake:wake",
}
"""The commands of ``trailtrack``, by name: the module of :mod:`trailtrack.cli` and the
function that make each (a module with ``COMMANDS`` of its own makes a group of them;
``--help`` lists them alphabetically)."""


@click.group(cls=_Group, lazy=COMMANDS, context_settings={"help_option_names": ["-h", "--help"],
                                                          "show_default": True})
@click.version_option(package_name="trailtrack")
def main() -> None:
    """trailtrack: blind swimmers that follow hydrodynamic trails to their source.

    All quantities are dimensionless: lengths in body lengths L, speeds in free-stream units U,
    times in the field's period T (the traveling wave's 1/f; for the plumes and the uniform flow,
    the convective time L/U).
    """
