"""The task suite, in dm_control's manner: ``load(domain_name, task_name)``, ``ALL_TASKS``,
``BENCHMARKING``, ``TASKS_BY_DOMAIN`` and tags.

Domains are bodies (``unicycle``, ``fish``); tasks are the fields to follow: ``traveling_wave``,
``laminar_plume``, ``turbulent_plume``, ``wake`` (the shipped default) and every catalogued
wake (``cylinder_re200``, ``foil_re500_st0_25``, ...). Tasks tagged ``benchmarking`` load from
the package's own data; those tagged ``cfd`` need a wake generated first (``trailtrack wake
generate NAME``, minutes to an hour of CFD), and loading one that is not generated raises a
:class:`flows.catalogue.WakeNotGeneratedError` saying so, unless ``task_kwargs={"generate":
True}`` (then the wake is generated into the cache first). Task kwargs choose the sensors and
the swimmer:

- ``quantity`` (default ``speed``; ``odor`` in the plumes), ``reading`` (``transverse``;
  ``raw`` in the turbulent plume, whose gradients are ill-defined),
- ``offsets`` (default ``(0.25, -0.25)``: head and tail) in ``offset_units`` (``L`` or
  ``lambda``, the field's wavelength), ``threshold``, ``noise``, ``delay`` (for every sensor),
- unicycle: ``omega``, ``speed``, ``dt``; fish: ``control_timestep`` (time units),
  ``forcing`` (``disturbance`` or ``full``), ``heading_window``, ``density``, ``viscosity``;
- ``time_limit`` (periods T), ``starts`` (fixed initial
  conditions, a :class:`dynamics.protocol.Trials`), ``noise_seed``, ``seed`` (the turbulent
  plume's), ``generate``, and ``random`` (a seed or a ``numpy.random.RandomState``) as in
  dm_control.

``environment_kwargs`` are dm_control's: ``flat_observation`` (the spec follows),
``time_limit`` (time units, in place of the task's in periods), ``control_timestep`` and, for
the fish, ``n_sub_steps``.
"""

from __future__ import annotations

import os
from collections.abc import Callable

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering on headless machines

from dm_control.rl import control

from trailtrack.core.constants import TIME_LIMIT
from trailtrack.core.validation import (
    ParameterError,
    choice,
    flag,
    mapping,
    positive,
    random_state,
)
from trailtrack.flows.catalogue import (
    CATALOGUE,
    SHIPPED,
    WakeNotGeneratedError,
    not_generated_message,
)
from trailtrack.flows.catalogue import is_available as catalogue_available
from trailtrack.flows.named import ANALYTIC_FIELDS, build_field, suite_spelling
from trailtrack.swimmer.agent import default_quantity, default_reading
from trailtrack.swimmer.sensors import make_sensors
from trailtrack.tasks import fish, unicycle
from trailtrack.tasks.trail import checked_starts

FIELDS: dict[str, str] = {
    suite_spelling(name): name
    for name in (*ANALYTIC_FIELDS, "default", *CATALOGUE)
}
"""Task names and the field each follows (as :func:`trailtrack.flows.named.build_field` names
it; :func:`trailtrack.flows.named.field_name` maps either spelling to it)."""

DOMAINS: dict[str, Callable[..., control.Environment]] = {
    "unicycle": unicycle.make_environment,
    "fish": fish.make_environment,
}

BENCHMARKING_TAG, CFD_TAG = "benchmarking", "cfd"

TAGS: dict[str, tuple[str, ...]] = {
    task: (BENCHMARKING_TAG,) if flow not in CATALOGUE or flow in SHIPPED else (CFD_TAG,)
    for task, flow in FIELDS.items()
}
"""Each task's tags: ``benchmarking`` for the tasks that load from the package's data (the
analytic fields, the shipped wakes), ``cfd`` for those that need a wake generated first."""

ALL_TASKS: tuple[tuple[str, str], ...] = tuple(
    (domain, task) for domain in DOMAINS for task in FIELDS)
"""Every ``(domain_name, task_name)`` pair."""


def tasks_by_tag(tag: str) -> tuple[tuple[str, str], ...]:
    """The ``(domain_name, task_name)`` pairs whose task carries ``tag``."""
    choice("tag", tag, (BENCHMARKING_TAG, CFD_TAG))
    return tuple((domain, task) for domain, task in ALL_TASKS if tag in TAGS[task])


BENCHMARKING = tasks_by_tag(BENCHMARKING_TAG)
"""The tasks that load without a CFD run: the ones to loop over."""

TASKS_BY_DOMAIN: dict[str, tuple[str, ...]] = {
    domain: tuple(task for d, task in ALL_TASKS if d == domain) for domain in DOMAINS}
"""Each domain's task names."""


def is_available(task_name: str) -> bool:
    """Whether the task's field loads without running a CFD simulation first."""
    flow = FIELDS.get(task_name)
    return flow is not None and (flow not in CATALOGUE or catalogue_available(flow))


def load(domain_name: str, task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None) -> control.Environment:
    """The environment of ``task_name`` (a field) in ``domain_name`` (a body)."""
    choice("domain", domain_name, tuple(DOMAINS))
    choice("task", task_name, tuple(FIELDS))
    kwargs = mapping("task_kwargs", task_kwargs)
    options = mapping("environment_kwargs", environment_kwargs)
    # what needs no field is refused before it is built (a wake may be generated first)
    checked_starts(kwargs.get("starts"))
    random_state("random", kwargs.get("random"))
    flow = FIELDS[task_name]
    if not flag("generate", kwargs.pop("generate", False)) and not is_available(task_name):
        raise WakeNotGeneratedError(f"{not_generated_message(flow)}; or load the task with "
                                    "task_kwargs={'generate': True}")
    limit = options.pop("time_limit", None)  # time units, as dm_control counts it
    if limit is not None and "time_limit" in kwargs:
        raise ParameterError("give the time limit once: task_kwargs time_limit (periods T) "
                             "or environment_kwargs time_limit (time units)")
    time_limit = kwargs.pop("time_limit", TIME_LIMIT)
    seed = kwargs.pop("seed", 0)
    # the turbulent plume is simulated ahead for the episode; its period is the time unit
    duration = (time_limit if limit is None else limit) * 1.05 + 2.0
    field = build_field(flow, seed=seed, duration=duration)
    if limit is not None:
        time_limit = positive("environment_kwargs time_limit", limit) / field.period
    sensor_options = {k: kwargs.pop(k) for k in ("reading", "offsets", "offset_units",
                                                 "threshold", "noise", "delay") if k in kwargs}
    quantity = kwargs.pop("quantity", default_quantity(flow))
    sensor_options.setdefault("reading", default_reading(flow))
    sensors = make_sensors(field, quantity, **sensor_options)
    return DOMAINS[domain_name](field, sensors, time_limit=time_limit,
                                environment_kwargs=options, **kwargs)
