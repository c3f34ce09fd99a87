"""What a finding of the study is, for ``trailtrack reproduce`` (:mod:`analysis.reproduce`):
what it published, how trailtrack measures it under a protocol (:class:`Run`), and how close
counts as agreeing; the constants every group of findings shares. The findings themselves:
:mod:`analysis.findings` (table III, the robust region, the temporal rules, the vorticity and
the text's statements) and :mod:`analysis.table2` (table II and its policies).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from trailtrack.train.settings import STUDY_PPO

TOLERANCE = 0.10
"""A success rate agrees with the published one within this many (absolute), 10 points: the
published rates are given to the percent, and a seeded subset of 5,000 trials has a sampling
error under one point."""

GROUPS = ("table3", "table2", "robust", "temporal", "vorticity", "text")
"""The groups of findings, in report order."""

TRAINING_WAKE = "foil-re5000-st0.25"
"""The study's training wake, where its figures 2, 3 and 7 are measured (shipped)."""

TRAINING = (20, 30_000)
"""Table II's training budget: instances per cue, episodes per instance (the study's)."""

TRAINER = STUDY_PPO.trainer
"""The trainer table II's runs use (the study preset's, :data:`train.settings.STUDY_PPO`):
it names their folders and cached cells, so that runs of another trainer are never mixed in."""

@dataclass(frozen=True)
class Run:
    """What one measurement runs under: the ``protocol``'s name, ``trials`` per evaluation
    (None: all), the ``folder`` it keeps its work in (trained policies, sweeps, fields), the
    training budget (``instances`` per cue, ``episodes`` each), the worker processes of
    sweeps and trainings (None: one per core), the ``device`` the rules run on (``cuda``:
    evaluations and sweeps on the GPU; training stays on the CPU), and the Ray address
    ``ray`` that runs sweeps' cells and trainings' instances as Ray tasks (None: processes
    here)."""

    protocol: str
    trials: int | None
    folder: Path
    instances: int = TRAINING[0]
    episodes: int = TRAINING[1]
    workers: int | None = None
    device: str = "cpu"
    ray: str | None = None


@dataclass(frozen=True)
class Finding:
    """One published finding.

    ``measure(run)`` (a :class:`Run`) returns the measured value (None where there is none,
    e.g. the classes when no instance converged) and the details that explain it; ``unit``
    says what the value is (``rate``: a success rate or a share; ``points``: a difference of
    success rates; ``L``: a distance; ``T``: a time in the field's periods);
    ``agrees(published, measured)`` is the verdict;
    ``reason`` says, for a difference, what explains it and where the evidence is, or
    ``explain(measured)`` does from the measurements (protocol -> record, None where not
    measured) where they are the evidence; ``field`` is the wake it needs (None: an analytic
    field); ``trains``: it trains policies, which ``quick`` never does.
    """

    key: str
    group: str
    statement: str
    published: float | None
    measure: Callable[[Run], dict] | None
    agrees: Callable[[float | None, float | None], bool]
    reason: str
    field: str | None = None
    unit: str = "rate"
    trains: bool = False
    explain: Callable[[dict[str, dict | None]], str] | None = None


def rate_close(published: float | None, measured: float | None) -> bool:
    return published is not None and measured is not None and \
        abs(published - measured) <= TOLERANCE


