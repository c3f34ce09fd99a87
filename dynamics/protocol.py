"""The evaluation protocol's initial conditions (docs/science.md section 5).

A grid of start positions beginning ``L`` downstream of the source's trailing edge, ``45 x 17``
points ``0.2 L`` apart (spanning about 9 L in x and 3.2 L in y, centred on the source), times 20
equally spaced headings in ``[0, 2 pi)`` and 5 equally spaced wake phases in ``[0, T)``: 76,500
trials per policy and field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trailtrack.core.constants import START_X, START_Y
from trailtrack.core.validation import ParameterError, positive
from trailtrack.core.validation import seed as check_seed
from trailtrack.flows.base import Field

FULL_TRIALS = 76_500


@dataclass(frozen=True)
class Trials:
    """Initial conditions of a batch of trials; ``trial_id`` indexes the full protocol grid."""

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    trial_id: np.ndarray

    def __len__(self) -> int:
        return self.x.size

    def subset(self, n: int, seed: int) -> Trials:
        """``n`` trials drawn without replacement (seeded), kept in protocol order."""
        if not 1 <= n <= len(self):
            raise ParameterError(f"number of trials must be in [1, {len(self)}] (got {n})")
        rng = np.random.default_rng(check_seed(seed))
        keep = np.sort(rng.choice(len(self), size=n, replace=False))
        return self.take(keep)

    def take(self, index: np.ndarray) -> Trials:
        """The trials at ``index``."""
        return Trials(self.x[index], self.y[index], self.heading[index], self.phase[index],
                      self.trial_id[index])


def protocol_trials(
    field: Field,
    length: float = 1.0,
    nx: int = 45,
    ny: int = 17,
    spacing: float = 0.2,
    n_headings: int = 20,
    n_phases: int = 5,
) -> Trials:
    """The protocol grid placed relative to ``field``'s source, in units of the body ``length`` L.

    Trials are ordered by x (nearest the source first), then y, heading and phase.
    """
    positive("body length L", length)
    positive("grid spacing", spacing)
    for name, count in (("nx", nx), ("ny", ny), ("n_headings", n_headings),
                        ("n_phases", n_phases)):
        if int(count) != count or count < 1:
            raise ParameterError(f"{name} must be a positive whole number (got {count})")
    sx, sy = field.source
    xs = sx - length * (1.0 + spacing * np.arange(nx))
    ys = sy + length * spacing * (np.arange(ny) - (ny - 1) / 2)
    headings = 2.0 * np.pi * np.arange(n_headings) / n_headings
    phases = field.period * np.arange(n_phases) / n_phases
    grid = np.meshgrid(xs, ys, headings, phases, indexing="ij")
    x, y, heading, phase = (g.ravel() for g in grid)
    bounds = field.bounds
    if not (bounds.contains(np.column_stack([x, y])).all()):
        raise ParameterError(
            f"the protocol grid (x in [{xs.min():g}, {xs.max():g}], y in [{ys.min():g}, "
            f"{ys.max():g}]) does not fit in the field's domain {bounds.as_tuple()}"
        )
    return Trials(x, y, heading, phase, np.arange(x.size, dtype=np.int64))


def draw_starts(field: Field, n: int, random: np.random.RandomState | np.random.Generator,
                length: float = 1.0) -> Trials:
    """``n`` initial conditions drawn uniformly from the protocol's region: positions in the
    rectangle the grid spans (``L`` to ``9.8 L`` downstream of the source, ``+-1.6 L`` across),
    headings in ``[0, 2 pi)`` and wake phases in ``[0, T)``."""
    sx, sy = field.source
    x = sx - length * random.uniform(*START_X, size=n)
    y = sy + length * random.uniform(-START_Y, START_Y, size=n)
    heading = random.uniform(0.0, 2.0 * np.pi, size=n)
    phase = random.uniform(0.0, field.period, size=n)
    return Trials(x, y, heading, phase, np.full(n, -1, dtype=np.int64))
