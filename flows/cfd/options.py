"""The options every wake simulation shares: Reynolds number, resolution, box, sponges, odor,
duration and sampling (:class:`WakeOptions`), with their defaults defined once.

The body-specific parameters live with their body: the cylinder's starting circulation
(:func:`flows.cfd.cylinder.simulate_cylinder`), the foil's section and motion
(:class:`flows.cfd.foil.FoilMotion`). Each body module has its ``DEFAULT_OPTIONS`` (the
Reynolds number and resolution it needs); ``dataclasses.replace`` changes any field.
This module imports neither pylbm nor numba.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from trailtrack.core.validation import ParameterError, finite, non_negative, positive

__all__ = ["SOLVERS", "WakeOptions"]

SOLVERS = ("pylbm", "xlb")
"""The lattice-Boltzmann solvers a wake is generated with: pylbm (the recipes' own) and XLB,
the second, independent one (:mod:`flows.cfd.xlb_lattice`)."""


def _whole(name: str, value: Any, low: int) -> None:
    try:
        whole = not isinstance(value, bool) and int(value) == value and value >= low
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole:
        raise ParameterError(f"{name} must be a whole number >= {low} (got {value})")


@dataclass(frozen=True)
class WakeOptions:
    """How a wake is simulated and sampled, whatever the body (lengths in the body length
    ``L``, times in ``L / U``).

    - ``reynolds`` ``U L / nu`` and ``cells_per_length`` (lattice cells per ``L``): no default
      here, each body has its own (``DEFAULT_OPTIONS`` of its module);
    - ``box``: the stored region ``(xmin, xmax, ymin, ymax)`` in the reference frame (free stream
      toward ``-x``, the wake at ``x < 0``); its sides must be whole numbers of cells;
    - ``mach``: the lattice Mach number (weak compressibility: sound speed ``U / mach``);
    - ``peclet``: the odor's Peclet number ``U L / kappa``, or ``schmidt`` (``kappa = nu /
      schmidt``), which overrides it when given (see :mod:`flows.cfd.lattice` on the noise at
      high Pe);
    - ``sponge``: thickness ``(inflow, outflow, sides)`` of the absorbing layers outside
      ``box``, and ``sponge_rate`` their maximum relaxation rate per unit time;
    - ``odor_rate``: the odor released per unit time;
    - ``transient``: the time run before the frames; ``None``: the body's default, which
      grows with ``|xmin|`` (the street must cross the box);
    - ``frames_per_period`` frames per (shedding or forcing) period, over ``cycles`` whole
      cycles of the source (the cylinder's cycle is one shedding period, the foil's
      ``cycle_periods`` pitching periods); ``dtype`` the frames' floating type;
    - ``solver``: which of :data:`SOLVERS` steps the lattice.
    """

    reynolds: float
    cells_per_length: int
    box: tuple[float, float, float, float] = (-24.0, 8.0, -8.0, 8.0)
    mach: float = 0.05
    peclet: float = 1000.0
    schmidt: float | None = None
    sponge: tuple[float, float, float] = (1.0, 3.0, 1.5)
    sponge_rate: float = 20.0
    odor_rate: float = 1.0
    transient: float | None = None
    frames_per_period: int = 40
    cycles: int = 1
    dtype: Any = np.float32
    solver: str = "pylbm"

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ParameterError(f"solver must be one of {', '.join(SOLVERS)} (got "
                                 f"{self.solver!r})")
        positive("reynolds", self.reynolds)
        _whole("cells_per_length", self.cells_per_length, 1)
        positive("mach", self.mach)
        positive("peclet", self.peclet)
        if self.schmidt is not None:
            positive("schmidt", self.schmidt)
        non_negative("sponge_rate", self.sponge_rate)
        non_negative("odor_rate", self.odor_rate)
        if self.transient is not None:
            positive("transient", self.transient)
        _whole("frames_per_period", self.frames_per_period, 1)
        _whole("cycles", self.cycles, 1)
        if len(self.box) != 4 or len(self.sponge) != 3:
            raise ParameterError(f"box needs 4 numbers and sponge 3 (got {len(self.box)} and "
                                 f"{len(self.sponge)})")
        object.__setattr__(self, "box", tuple(self.box))
        object.__setattr__(self, "sponge", tuple(self.sponge))
        for side, value in zip(("xmin", "xmax", "ymin", "ymax"), self.box, strict=True):
            finite(f"box {side}", value)
        for side, value in zip(("inflow", "outflow", "side"), self.sponge, strict=True):
            non_negative(f"sponge {side}", value)
        xmin, xmax, ymin, ymax = self.box
        for name, length in (("x", xmax - xmin), ("y", ymax - ymin)):
            cells = length * self.cells_per_length
            if length <= 0 or abs(cells - round(cells)) > 1e-6:
                raise ParameterError(f"the box's {name} length ({length:g}) must be a positive "
                                     f"multiple of the cell size 1/{self.cells_per_length}")
        try:
            kind = np.dtype(self.dtype).kind
        except TypeError:
            kind = None
        if kind != "f":
            raise ParameterError(f"dtype must be a floating type (got {self.dtype!r})")

    @property
    def odor_peclet(self) -> float:
        """The Peclet number used: ``schmidt * reynolds`` where ``schmidt`` is given."""
        return self.schmidt * self.reynolds if self.schmidt is not None else self.peclet

    def default_transient(self, base: float, per_length: float) -> float:
        """``transient``, or ``base + per_length |xmin|`` where it is ``None``."""
        if self.transient is not None:
            return self.transient
        return base + per_length * abs(self.box[0])
