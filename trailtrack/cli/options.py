"""The command line's shared options, each declared once as a decorator, their callbacks, the
spelling of field names, and the rules by which options exclude (or need) each other.

A decorator here takes the help or default a command words differently; the option's name, type
and units stay the same in every command. Times state their unit: periods T of the field, or
the time unit L/U where a command counts simulated time.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

from trailtrack.core.constants import DT, FISH_CONTROL_TIMESTEP, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.pool import check_ray
from trailtrack.core.validation import (
    ParameterError,
    choice,
    output_file,
    output_folder,
    swimming_speed,
    turn_rate,
)
from trailtrack.core.validation import seed as check_seed
from trailtrack.dynamics.rollout_cuda import DEVICES, PRECISIONS
from trailtrack.flows import QUANTITIES
from trailtrack.flows.named import ANALYTIC_FIELDS, field_name
from trailtrack.swimmer import READINGS, STRATEGIES
from trailtrack.swimmer.agent import AGENTS

Decorator = Callable[[Callable], Callable]
OFFSET_UNITS = ("L", "lambda")


def compose(*decorators: Decorator) -> Decorator:
    """One decorator applying ``decorators`` in the order written (the first option first in
    ``--help``)."""

    def apply(function: Callable) -> Callable:
        for decorator in reversed(decorators):
            function = decorator(function)
        return function

    return apply


class AliasedOption(click.Option):
    """An option whose names after the first are old spellings: they still work, but ``--help``
    shows the first name only."""

    def get_help_record(self, ctx: click.Context):
        names = self.opts
        self.opts = names[:1]
        try:
            return super().get_help_record(ctx)
        finally:
            self.opts = names


# ---------------------------------------------------------------------------- field names

def _field(ctx, param, value: str | None) -> str | None:
    return None if value is None else checked(field_name)(ctx, param, value)


FIELD_HELP = (f"Field: {', '.join(ANALYTIC_FIELDS)}; 'default' (the shipped cylinder wake); a "
              "named wake ('trailtrack wake list', generated on first use); or a wake file "
              "(.npz). Names take the task suite's spelling too: traveling_wave, "
              "laminar_plume, turbulent_plume, wake (= default), cylinder_re200, "
              "foil_re500_st0_25 (= foil-re500-st0.25).")


def field_option(default: str | None = "default", help: str = FIELD_HELP,
                 old_names: Sequence[str] = ("--flow",)) -> Decorator:
    """``--field`` (old spellings ``old_names``, kept working): a field's name, normalised by
    :func:`field_name`."""
    return click.option("--field", *old_names, "field", cls=AliasedOption, default=default,
                        callback=_field, help=help)


def wave_options() -> Decorator:
    """The traveling wave's amplitude, wavelength and frequency."""
    return compose(
        click.option("--amplitude", type=float, default=1.0, help="Traveling wave: amplitude A."),
        click.option("--wavelength", type=float, default=1.0,
                     help="Traveling wave: wavelength lambda, in L."),
        click.option("--frequency", type=float, default=1.0,
                     help="Traveling wave: frequency f, in U/L (period T = 1/f)."),
    )


# ---------------------------------------------------------------------------- sensors

def quantity_option(default: str | None = None,
                    help: str = "Sensed quantity. [default: speed; odor in the plumes]"
                    ) -> Decorator:
    return click.option("--sensor", "quantity", type=click.Choice(QUANTITIES), default=default,
                        help=help)


def reading_option(default: str | None = None, choices: Sequence[str] = READINGS,
                   help: str = "What the sensor reads: gradient across (transverse) or along "
                               "(longitudinal) the body, or the raw value. [default: transverse; "
                               "raw for the temporal-difference strategies]") -> Decorator:
    return click.option("--reading", type=click.Choice(choices), default=default, help=help)


PROTOCOL_OFFSET = (-0.25, "lambda")
"""The protocol's sensor position in every field: a quarter of the field's wavelength behind
the centre (docs/science.md section 5.6)."""


def offset_option(help: str = "Sensor position l along the body from its centre (negative: "
                              "behind), in --offset-units.") -> Decorator:
    return click.option("--offset", type=float, default=None,
                        help=f"{help} [default: the protocol's -0.25 lambda, a quarter of the "
                             "field's wavelength behind the centre]")


def sensor_offset(offset: float | None, offset_units: str) -> tuple[float, str]:
    """The sensor's offset and its units: as given; without --offset, the protocol's
    (:data:`PROTOCOL_OFFSET`), or -0.25 in the --offset-units given alone."""
    if offset is not None:
        return offset, offset_units
    if click.get_current_context().get_parameter_source("offset_units") in _GIVEN:
        return PROTOCOL_OFFSET[0], offset_units
    return PROTOCOL_OFFSET


_GIVEN = (click.core.ParameterSource.COMMANDLINE, click.core.ParameterSource.ENVIRONMENT)
"""Where an option's value comes from when the user gave it."""


def offset_units_option(name: str = "--offset") -> Decorator:
    return click.option("--offset-units", type=click.Choice(OFFSET_UNITS), default="L",
                        help=f"Units of {name}: body lengths L or the field's wavelength "
                             "lambda.")


def threshold_option(help: str = "Detection threshold s_min: readings with |s| < s_min "
                                 "read 0.") -> Decorator:
    return click.option("--threshold", type=float, default=0.0, help=help)


def noise_option() -> Decorator:
    return click.option("--noise", type=float, default=0.0,
                        help="Standard deviation of additive Gaussian sensor noise (seeded).")


def delay_option() -> Decorator:
    return click.option("--delay", type=float, default=0.0,
                        help="Sense-to-response delay tau of the sensor, in periods T (a whole "
                             "number of --dt; the fish rounds it to whole "
                             f"{FISH_CONTROL_TIMESTEP:g} L/U control steps).")


def sensor_options() -> Decorator:
    """--sensor, --reading, --offset, --offset-units, --threshold, --noise, --delay."""
    return compose(quantity_option(), reading_option(), offset_option(), offset_units_option(),
                   threshold_option(), noise_option(), delay_option())


# ---------------------------------------------------------------------------- swimmers

STRATEGY_HELP = ("Controller: Braitenberg excitatory (+Omega sgn s) or inhibitory (-Omega sgn s), "
                 "temporal difference (+-Omega sgn(s(t) - s(t - tau))), or proportional "
                 "(clip(K s, -Omega, Omega)).")


def strategy_option(choices: Sequence[str] = STRATEGIES, default: str = "excitatory",
                    help: str = STRATEGY_HELP, old_names: Sequence[str] = ()) -> Decorator:
    return click.option("--strategy", *old_names, "strategy", cls=AliasedOption,
                        type=click.Choice(choices), default=default, help=help)


def checked(validator: Callable[[Any], Any]):
    """A callback running ``validator`` (one of :mod:`core.validation`'s, which the library
    runs too) on an option's value as the command line is read, before any work."""

    def check(ctx, param, value):
        if value is None:
            return None
        try:
            return validator(value)
        except ParameterError as error:
            raise click.BadParameter(str(error), ctx, param) from None

    return check


def omega_option(default: float = OMEGA,
                 help: str = "Maximum turn rate Omega, in U/L.") -> Decorator:
    return click.option("--omega", type=float, default=default, callback=checked(turn_rate),
                        help=help)


def speed_option(default: float = SPEED,
                 help: str = "Swimming speed V, in U.") -> Decorator:
    return click.option("--speed", type=float, default=default,
                        callback=checked(swimming_speed), help=help)


def tau_option() -> Decorator:
    return click.option("--tau", type=float, default=0.25,
                        help="Temporal-difference strategies: time between the compared "
                             "readings, in periods T (a whole number of --dt).")


def gain_option() -> Decorator:
    return click.option("--gain", type=float, default=1.0, help="Proportional strategy: gain K.")


def swimmer_options() -> Decorator:
    """--strategy, --omega, --speed, --tau, --gain."""
    return compose(strategy_option(), omega_option(), speed_option(), tau_option(),
                   gain_option())


def agent_option(help: str, default: str = "unicycle",
                 old_names: Sequence[str] = ()) -> Decorator:
    """``--agent``: the body (:data:`swimmer.agent.AGENTS`)."""
    return click.option("--agent", *old_names, "agent", cls=AliasedOption,
                        type=click.Choice(AGENTS), default=default, help=help)


def dt_option(default: float | None = DT,
              help: str = "Decision step, in periods T (at most 1).") -> Decorator:
    return click.option("--dt", type=float, default=default, help=help)


def protocol_option() -> Decorator:
    from trailtrack.dynamics.protocol import PROTOCOLS

    return click.option(
        "--protocol", type=click.Choice(tuple(PROTOCOLS)), default="text", show_default=True,
        help="Evaluation protocol: 'text', as the study's text gives it (docs/science.md "
             "section 5), or 'study', as its public code runs it (section 5.7: its domain, "
             "time limit, decision step, start grid and phases).")


def time_limit_option(default: float = TIME_LIMIT,
                      help: str = "Time limit per trial, in periods T.") -> Decorator:
    return click.option("--time-limit", type=float, default=default, help=help)


# ---------------------------------------------------------------------------- runs and output

def _trials(ctx, param, value: str) -> int | None:
    if value == "full":
        return None
    try:
        count = int(value)
    except ValueError:
        raise click.BadParameter(
            f"must be 'full' or a whole number of trials (got {value!r})"
        ) from None
    if count < 1:
        raise click.BadParameter(f"must be 'full' or at least 1 (got {count})")
    return count


def trials_option(default: str = "full",
                  help: str = "'full' for the 76,500-trial protocol, or a number of trials "
                              "drawn from it at random (seeded by --seed).") -> Decorator:
    return click.option("--trials", default=default, callback=_trials, help=help)


def seed_option(help: str = "Seed of every random choice: trial subset, sensor noise, "
                            "turbulent plume.") -> Decorator:
    return click.option("--seed", type=int, default=0, callback=checked(check_seed), help=help)


def workers_option() -> Decorator:
    return click.option("--workers", type=click.IntRange(1), default=None,
                        help="Worker processes. [default: one per core]")


def ray_option(what: str = "cells") -> Decorator:
    """``--ray ADDRESS``: run the ``what`` as Ray tasks (:mod:`core.pool`)."""

    def check(value: str) -> str:
        check_ray(value)
        return value

    return click.option("--ray", metavar="ADDRESS", default=None, callback=checked(check),
                        help=f"Run the {what} as Ray tasks: 'local' starts a Ray cluster on "
                             "this machine (--workers: its CPUs), 'auto' joins the one "
                             "RAY_ADDRESS names, else a cluster's host:port (needs Ray: pip "
                             "install 'trailtrack[ray]'; docs/guide/ray.md).")


def device_option() -> Decorator:
    """``--device``: where the compiled rules run (:data:`dynamics.rollout_cuda.DEVICES`)."""
    return click.option("--device", type=click.Choice(DEVICES), default="cpu",
                        help="Run the compiled rules on the CPU's cores or on an NVIDIA GPU "
                             "(cuda: needs numba-cuda, pip install 'trailtrack[cuda]').")


def precision_option() -> Decorator:
    return click.option("--precision", type=click.Choice(PRECISIONS), default="float64",
                        help="How the field's arrays are held in GPU memory (the arithmetic "
                             "is float64 either way).")


def restart_option(what: str = "the record") -> Decorator:
    return click.option("--restart", is_flag=True,
                        help=f"Discard {what} an earlier run left in its output and start over. "
                             "Without it a run resumes one made with the same parameters, and "
                             "refuses one made with others.")


def progress_option() -> Decorator:
    return click.option("--progress/--no-progress", default=True, help="Show a progress bar.")


def output_path(suffixes: tuple[str, ...] | None):
    """A callback checking an output path before the command's work: a file with one of
    ``suffixes``, or a folder (None); see :func:`core.validation.output_file`."""

    def check(ctx, param, value):
        if value is None:
            return None
        name = f"--{param.name.removesuffix('_path').replace('_', '-')}"
        try:
            return output_folder(name, value) if suffixes is None else \
                output_file(name, value, suffixes)
        except ParameterError as error:
            message = str(error).removeprefix(f"{name}: ").removeprefix(f"{name} ")
            raise click.BadParameter(message, ctx, param) from None

    return check


def json_option(help: str = "Write every parameter and the results here as JSON.") -> Decorator:
    return click.option("--json", "json_path", type=click.Path(),
                        callback=output_path((".json",)), default=None, help=help)


def plot_option(help: str) -> Decorator:
    return click.option("--plot", "plot_path", type=click.Path(),
                        callback=output_path((".png",)), default=None, help=help)


def out_option(help: str, folder: bool = True, required: bool = True,
               suffixes: tuple[str, ...] = ()) -> Decorator:
    """``--out``: a folder (``folder``) or a file with one of ``suffixes``."""
    return click.option("--out", type=click.Path(), required=required,
                        callback=output_path(None if folder else suffixes), default=None,
                        help=help)


def policy_option(help: str, multiple: bool = False) -> Decorator:
    """``--policy`` and ``--trust-pickle``: trailtrack reads a policy's pickle-free ``.npz``
    (:mod:`train.weights`), and an SB3 zip only when told that it may run code."""
    name = "policies" if multiple else "policy"
    return compose(
        click.option("--policy", name, type=click.Path(exists=True, path_type=Path),
                     default=None, multiple=multiple, help=help),
        click.option("--trust-pickle", is_flag=True,
                     help="Load a policy that is only a stable-baselines3 .zip (no .npz beside "
                          "it) with SB3's loader, which unpickles the zip and so runs any code "
                          "it carries: only for files you made. Otherwise convert the run "
                          "with 'trailtrack train-convert', which reads only its weights."))


# ---------------------------------------------------------------------------- callbacks

def _ppo_settings(ctx, param, values: tuple[str, ...]) -> dict:
    """``KEY=VALUE`` pairs naming fields of :class:`train.settings.PPOSettings`."""
    from dataclasses import fields

    from trailtrack.train.settings import TRAINERS, PPOSettings

    types = {f.name: f.type for f in fields(PPOSettings) if f.name != "fixed_std"}
    settings = {}
    for item in values:
        key, _, text = item.partition("=")
        if key not in types or not text:
            raise click.BadParameter(f"expected KEY=VALUE with KEY one of {', '.join(types)} "
                                     f"(got {item!r})")
        if types[key] == "str":
            settings[key] = text
            continue
        try:
            settings[key] = int(text) if types[key] == "int" else float(text)
        except ValueError:
            kind = "an integer" if types[key] == "int" else "a number"
            raise click.BadParameter(f"{key} takes {kind} (got {text!r})") from None
    try:  # each setting's range, as the command line is read (the trainer's needs: later)
        choice("trainer", settings.get("trainer", TRAINERS[0]), TRAINERS)
        PPOSettings(**{k: v for k, v in settings.items() if k != "trainer"})
    except ParameterError as error:
        raise click.BadParameter(str(error)) from None
    return settings


def _floats(ctx, param, value: str, spacing=np.linspace) -> tuple[float, ...]:
    """A comma-separated list of finite numbers, or ``start:stop:count`` for an even grid;
    each value is a cell of a study at least, so a list whose cells would not fit in memory
    is refused before it is made."""
    try:
        if ":" in value:
            start, stop, count = value.split(":")
            if int(count) < 1:
                raise ValueError
            _fits_in_memory(int(count))
            values = tuple(float(v) for v in spacing(float(start), float(stop), int(count)))
        else:
            values = tuple(float(v) for v in value.split(","))
            _fits_in_memory(len(values))
    except ValueError:
        raise click.BadParameter(f"expected numbers separated by commas, or start:stop:count "
                                 f"(got {value!r})") from None
    if not np.isfinite(values).all():
        raise click.BadParameter(f"expected finite numbers (got {value!r}); leave out nan and "
                                 "inf")
    return values


def _fits_in_memory(count: int) -> None:
    """Refuse ``count`` values of a grid option whose cells would not fit in memory."""
    from trailtrack.analysis.cells import CELL_BYTES
    from trailtrack.core.memory import check_memory

    try:
        check_memory(f"{count:,} values (a cell of the study each, at least)",
                     count * CELL_BYTES, "the count")
    except ParameterError as error:
        raise click.BadParameter(str(error)) from None


def _log_floats(ctx, param, value: str) -> tuple[float, ...]:
    """As :func:`_floats`, ``start:stop:count`` spaced evenly in the logarithm."""
    return _floats(ctx, param, value, np.geomspace)


def _names(ctx, param, value: str | None) -> tuple[str, ...] | None:
    """A comma-separated list of names (blanks dropped)."""
    return None if value is None else tuple(v.strip() for v in value.split(",") if v.strip())


# ---------------------------------------------------------------------------- option rules

Rule = Callable[[click.Context], None]


def _given(ctx: click.Context, names: Sequence[str]) -> list[str]:
    """The options among ``names`` (parameter names) given on the command line (or in the
    environment), as their flags."""
    flags = {p.name: p.opts[0] for p in ctx.command.params}
    return [flags[name] for name in names if ctx.get_parameter_source(name) in _GIVEN]


def exclusive(*names: str) -> Rule:
    """At most one of the options ``names`` may be given."""

    def rule(ctx: click.Context) -> None:
        given = _given(ctx, names)
        if len(given) > 1:
            raise ParameterError(f"{' and '.join(given)} exclude each other: give one")

    return rule


def together(*names: str) -> Rule:
    """The options ``names`` go together: all of them or none."""

    def rule(ctx: click.Context) -> None:
        given = _given(ctx, names)
        if given and len(given) < len(names):
            flags = {p.name: p.opts[0] for p in ctx.command.params}
            listed = [flags[name] for name in names]
            raise ParameterError(f"give all of {', '.join(listed[:-1])} and {listed[-1]}")

    return rule


def belongs_to(option: str, table: dict[str, Sequence[str]]) -> Rule:
    """Options that only the values of ``option`` listed in ``table`` take: given with another
    value, they are refused."""

    def rule(ctx: click.Context) -> None:
        value = ctx.params[option]
        other = list(dict.fromkeys(name for key, names in table.items() if key != value
                                   for name in names if name not in table.get(value, ())))
        given = _given(ctx, other)
        if given:
            flag = next(p.opts[0] for p in ctx.command.params if p.name == option)
            raise ParameterError(f"{', '.join(given)}: not an option of {flag} {value}")

    return rule


def _refuse_given(ctx: click.Context, option: str, names: Sequence[str], reason: str) -> None:
    """Refuse those of the options ``names`` given on the command line: ``reason`` says why,
    with ``{flag}`` for ``option``'s flag and ``{pronoun}`` for "it" or "them"."""
    given = _given(ctx, names)
    if given:
        flag = next(p.opts[0] for p in ctx.command.params if p.name == option)
        pronoun = "it" if len(given) == 1 else "them"
        raise ParameterError(f"{', '.join(given)}: " + reason.format(flag=flag, pronoun=pronoun))


def ignored_with(option: str, names: Sequence[str], why: str) -> Rule:
    """With ``option`` given, the options ``names`` would have no effect (``why``): given,
    they are refused rather than silently dropped."""

    def rule(ctx: click.Context) -> None:
        if ctx.params[option] not in (None, (), False):
            _refuse_given(ctx, option, names, f"no effect with {{flag}}, {why}; leave {{pronoun}} "
                                              "out")

    return rule


def only_with(option: str, names: Sequence[str]) -> Rule:
    """The options ``names`` act on ``option`` alone: given without it, they are refused."""

    def rule(ctx: click.Context) -> None:
        if ctx.params[option] in (None, (), False):
            _refuse_given(ctx, option, names, "only with {flag}; give {flag} or leave {pronoun} "
                                              "out")

    return rule


def field_takes(names: Sequence[str], fields: Sequence[str], whose: str) -> Rule:
    """Options that only the fields ``fields`` take (``whose``: "the traveling wave's"): given
    with another --field, or with none and no --policy (the default wake), they are refused.
    Without --field, a --policy's own field decides; the library checks that one."""

    def rule(ctx: click.Context) -> None:
        field = ctx.params["field"] or (None if ctx.params.get("policy") else "default")
        given = _given(ctx, names) if field is not None and field not in fields else []
        if given:
            one = len(given) == 1
            raise ParameterError(f"{', '.join(given)}: not {'an option' if one else 'options'} "
                                 f"of --field {field}, {whose} alone; leave "
                                 f"{'it' if one else 'them'} out")

    return rule


def needs(option: str, value: str, name: str, why: str = "") -> Rule:
    """With ``option`` at ``value``, the option ``name`` must have a value."""

    def rule(ctx: click.Context) -> None:
        if ctx.params[option] == value and ctx.params[name] is None:
            flags = {p.name: p.opts[0] for p in ctx.command.params}
            raise ParameterError(f"{flags[option]} {value} needs {flags[name]}"
                                 + (f", {why}" if why else ""))

    return rule


def rules(*checks: Rule) -> Decorator:
    """Check ``checks`` (:func:`exclusive`, :func:`together`, :func:`belongs_to`,
    :func:`ignored_with`, :func:`only_with`, :func:`field_takes`, :func:`needs`) before the
    command runs; place it right above the function."""

    def decorate(function: Callable) -> Callable:
        @functools.wraps(function)
        def checked(*args, **kwargs):
            ctx = click.get_current_context()
            for check in checks:
                check(ctx)
            return function(*args, **kwargs)

        return checked

    return decorate
