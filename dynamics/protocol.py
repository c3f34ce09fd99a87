"""The evaluation protocol (docs/science.md section 5): its trial starts, and the two named
presets, the study's text and the study's code (:data:`PROTOCOLS`).

The text's grid begins ``L`` downstream of the source's trailing edge, ``45 x 17`` points ``0.2 L``
apart (spanning about 9 L in x and 3.2 L in y, centred on the source), times 20 equally spaced
headings in ``[0, 2 pi)`` and 5 equally spaced wake phases in ``[0, T)``: 76,500 trials per policy
and field. The study's code runs its own numbers (section 5.7): :data:`STUDY`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from dataclasses import field as dataclass_field

import numpy as np

from trailtrack.core.constants import DT, START_X, START_Y, TIME_LIMIT
from trailtrack.core.validation import ParameterError, choice, finite_array, positive
from trailtrack.core.validation import seed as check_seed
from trailtrack.flows.base import Bounds, Field

FULL_TRIALS = 76_500


@dataclass(frozen=True)
class Trials:
    """Initial conditions of a batch of trials; ``trial_id`` indexes the full protocol grid."""

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    trial_id: np.ndarray

    def __post_init__(self) -> None:
        # the compiled kernels index every column by the trial: all must be 1D of one length
        columns = {"x": self.x, "y": self.y, "heading": self.heading, "phase": self.phase,
                   "trial_id": self.trial_id}
        shapes = {name: np.shape(column) for name, column in columns.items()}
        if len(set(shapes.values())) > 1 or len(shapes["x"]) != 1:
            raise ParameterError("the trials' x, y, heading, phase and trial_id must be 1D "
                                 "arrays of one length (got shapes "
                                 + ", ".join(f"{k} {v}" for k, v in shapes.items()) + ")")
        for name in ("x", "y", "heading", "phase"):
            finite_array(f"trial {name}", columns[name])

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


@dataclass(frozen=True)
class StartGrid:
    """A grid of trial starts about the source, in body lengths L: ``nx`` positions from
    ``nearest`` downstream of the source, ``x_spacing`` apart; ``ny`` across, ``y_spacing`` apart
    and centred on the source; ``n_headings`` headings evenly spaced in ``[0, 2 pi)``; and
    ``n_phases`` wake phases, evenly spaced over one period T or, with ``phase_step``, that many
    time units ``L/U`` apart from 0."""

    nearest: float = 1.0
    x_spacing: float = 0.2
    nx: int = 45
    y_spacing: float = 0.2
    ny: int = 17
    n_headings: int = 20
    n_phases: int = 5
    phase_step: float | None = None

    def __post_init__(self) -> None:
        positive("nearest start", self.nearest)
        positive("grid spacing", self.x_spacing)
        positive("grid spacing", self.y_spacing)
        for name in ("nx", "ny", "n_headings", "n_phases"):
            count = getattr(self, name)
            if int(count) != count or count < 1:
                raise ParameterError(f"{name} must be a positive whole number (got {count})")
        if self.phase_step is not None:
            positive("phase step", self.phase_step)

    def trials(self, field: Field, length: float = 1.0) -> Trials:
        """The grid placed at ``field``'s source, in units of the body ``length`` L, ordered by
        x (nearest the source first), then y, heading and phase."""
        positive("body length L", length)
        sx, sy = field.source
        xs = sx - length * (self.nearest + self.x_spacing * np.arange(self.nx))
        ys = sy + length * self.y_spacing * (np.arange(self.ny) - (self.ny - 1) / 2)
        headings = 2.0 * np.pi * np.arange(self.n_headings) / self.n_headings
        if self.phase_step is None:
            phases = field.period * np.arange(self.n_phases) / self.n_phases
        else:
            phases = self.phase_step * np.arange(self.n_phases)
        grid = np.meshgrid(xs, ys, headings, phases, indexing="ij")
        x, y, heading, phase = (g.ravel() for g in grid)
        bounds = field.bounds
        if not (bounds.contains(np.column_stack([x, y])).all()):
            raise ParameterError(
                f"the protocol grid (x in [{xs.min():g}, {xs.max():g}], y in [{ys.min():g}, "
                f"{ys.max():g}]) does not fit in the field's domain {bounds.as_tuple()}"
            )
        return Trials(x, y, heading, phase, np.arange(x.size, dtype=np.int64))


def protocol_trials(
    field: Field,
    length: float = 1.0,
    nx: int = 45,
    ny: int = 17,
    spacing: float = 0.2,
    n_headings: int = 20,
    n_phases: int = 5,
) -> Trials:
    """The text protocol's grid (:class:`StartGrid` from ``L`` downstream, ``spacing`` apart
    both ways) placed relative to ``field``'s source, in units of the body ``length`` L.

    Trials are ordered by x (nearest the source first), then y, heading and phase.
    """
    grid = StartGrid(1.0, spacing, nx, spacing, ny, n_headings, n_phases)
    return grid.trials(field, length)


@dataclass(frozen=True)
class StartRegion:
    """Where random starts are drawn: uniformly from ``near`` to ``far`` downstream of the source
    and within ``half_width`` of it across (in L), any heading, and a wake phase uniform over one
    period T or, with ``phase_span``, over ``[0, phase_span)`` time units ``L/U``."""

    near: float = START_X[0]
    far: float = START_X[1]
    half_width: float = START_Y
    phase_span: float | None = None

    def draw(self, field: Field, n: int, random: np.random.RandomState | np.random.Generator,
             length: float = 1.0) -> Trials:
        """``n`` starts about ``field``'s source, drawn from ``random``."""
        sx, sy = field.source
        x = sx - length * random.uniform(self.near, self.far, size=n)
        y = sy + length * random.uniform(-self.half_width, self.half_width, size=n)
        heading = random.uniform(0.0, 2.0 * np.pi, size=n)
        span = field.period if self.phase_span is None else self.phase_span
        phase = random.uniform(0.0, span, size=n)
        return Trials(x, y, heading, phase, np.full(n, -1, dtype=np.int64))


def draw_starts(field: Field, n: int, random: np.random.RandomState | np.random.Generator,
                length: float = 1.0, region: StartRegion | None = None) -> Trials:
    """``n`` initial conditions drawn uniformly from ``region`` (default: the text protocol's,
    the rectangle its grid spans, ``L`` to ``9.8 L`` downstream of the source and ``+-1.6 L``
    across, with headings in ``[0, 2 pi)`` and wake phases in ``[0, T)``)."""
    return (region or StartRegion()).draw(field, n, random, length)


@dataclass(frozen=True)
class Protocol:
    """A named evaluation protocol: the decision step and time limit, the domain a swimmer
    fails on leaving, the grid of test starts, the region and length of training episodes, and
    what a swimmer does when every reading is exactly zero.

    Attributes:
        name: the preset's name (``text``, ``study``).
        dt: decision step, in periods T, or in time units ``L/U`` when ``convective``.
        time_limit: time limit of a test trial, in the same unit as ``dt``.
        convective: whether ``dt``, ``time_limit`` and ``episode_time`` are in ``L/U``.
        domain: ``(xmin, xmax, ymin, ymax)`` about the source, in L; None: the field's own.
        grid: the test starts.
        training: where training episodes start.
        episode_time: length of a training episode, in the unit of ``dt``.
        hold_when_blank: a swimmer whose every reading is exactly zero does not turn, whatever
            its policy asks (the rules of Eq. (2) already do: ``sgn 0 = 0``).
    """

    name: str
    dt: float = DT
    time_limit: float = TIME_LIMIT
    convective: bool = False
    domain: tuple[float, float, float, float] | None = None
    grid: StartGrid = dataclass_field(default_factory=StartGrid)
    training: StartRegion = dataclass_field(default_factory=StartRegion)
    episode_time: float = 100.0
    hold_when_blank: bool = False

    def _periods(self, field: Field, value: float) -> float:
        return value / field.period if self.convective else value

    def dt_periods(self, field: Field) -> float:
        """The decision step in ``field``'s periods T."""
        return self._periods(field, self.dt)

    def time_limit_periods(self, field: Field) -> float:
        """The test time limit in ``field``'s periods T."""
        return self._periods(field, self.time_limit)

    def episode_periods(self, field: Field) -> float:
        """The training-episode length in ``field``'s periods T."""
        return self._periods(field, self.episode_time)

    def field(self, field: Field) -> Field:
        """``field`` with this protocol's domain placed about its source."""
        if self.domain is None:
            return field
        sx, sy = field.source
        xmin, xmax, ymin, ymax = self.domain
        return field.with_domain(Bounds(sx + xmin, sx + xmax, sy + ymin, sy + ymax))

    def trials(self, field: Field) -> Trials:
        """The test grid about ``field``'s source (checked to lie inside this protocol's
        domain)."""
        return self.grid.trials(self.field(field))

    def describe(self) -> dict:
        """Every value of the preset, JSON-ready."""
        return asdict(self)


TEXT = Protocol("text")
"""The protocol as the study's text gives it (docs/science.md section 5): a decision step of
0.05 T, 200 T per trial, the field's own domain, the 76,500-trial grid, training episodes of
100 T from the grid's rectangle."""

STUDY = Protocol(
    "study",
    dt=0.05,
    time_limit=203.5,
    convective=True,
    domain=(-19.75, 3.25, -6.0, 6.0),
    grid=StartGrid(nearest=1.25, x_spacing=9.0 / 44.0, phase_step=0.2),
    training=StartRegion(near=1.25, far=10.25, half_width=1.5, phase_span=1.0),
    episode_time=95.0,
    hold_when_blank=True,
)
"""The protocol as the study's public code runs it (docs/science.md section 5.7 gives each
value's source in that code). Its frame puts the foil's pivot at 0 and its trailing edge at
``0.75 L`` downstream; the values here are about the trailing edge, the source, in trailtrack's
frame (stream toward -x). Times are in ``L/U``: steps of 0.05, a limit of 4,070 steps, training
episodes of 1,900 steps."""

PROTOCOLS: dict[str, Protocol] = {p.name: p for p in (TEXT, STUDY)}
"""The named presets."""


def named_protocol(name: str) -> Protocol:
    """The preset called ``name`` (one of :data:`PROTOCOLS`)."""
    choice("protocol", name, tuple(PROTOCOLS))
    return PROTOCOLS[name]
