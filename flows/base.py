"""The one interface every signal field implements, and its compiled form.

A field provides, for any of its quantities, the value and the spatial gradient at many points at
once. Each field is backed by a compiled scalar function ``sample(params, data, x, y, t, q) ->
(g, dg/dx, dg/dy)``; the Python methods here, the batched evaluator and the RL environments all call
that same function, so they cannot disagree about the physics.
"""

from __future__ import annotations

import copy
import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Generic, NamedTuple, Self, TypeVar

import numba as nb
import numpy as np

from trailtrack.core.validation import ParameterError, finite, finite_array

QUANTITIES: tuple[str, ...] = ("speed", "pressure", "vorticity", "odor", "vorticity-magnitude",
                               "cross-stream-velocity")
"""Sensed scalars (docs/science.md section 3.2): flow speed ``|u|``, pressure ``p``, signed
vorticity ``omega = dv/dx - du/dy`` (as the study's methods define it and its code reads it),
odor concentration ``c``, the vorticity magnitude ``|omega|``, and the cross-stream velocity
``v`` (the flow's component along ``y``, across the free stream: like the signed vorticity, a
cue whose sign flips from one side of a street to the other)."""

QUANTITY_ID: dict[str, int] = {name: i for i, name in enumerate(QUANTITIES)}


class MissingQuantityError(ParameterError):
    """A field was asked for a quantity it does not carry."""


@dataclass(frozen=True)
class Bounds:
    """An axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` (the flow domain)."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax"):
            finite(f"bounds.{name}", getattr(self, name))
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            raise ParameterError(
                f"bounds must satisfy xmin < xmax and ymin < ymax (got {self.as_tuple()})"
            )

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points (N x 2) inside the rectangle."""
        x, y = points[:, 0], points[:, 1]
        return (x >= self.xmin) & (x <= self.xmax) & (y >= self.ymin) & (y <= self.ymax)


class Sample(NamedTuple):
    """A quantity at N points: ``value`` (N,) and spatial ``gradient`` (N, 2)."""

    value: np.ndarray
    gradient: np.ndarray


class VelocitySample(NamedTuple):
    """The flow at N points: ``velocity`` (N, 2) and signed vorticity (N,)."""

    velocity: np.ndarray
    vorticity: np.ndarray


class FieldKernel(NamedTuple):
    """What compiled code needs to evaluate a field.

    ``sample(params, data, x, y, t, q) -> (g, gx, gy)`` and ``velocity(params, data, x, y, t) ->
    (u, v, omega)`` are numba-compiled scalar functions, best declared ``inline="always"`` (see
    :func:`point_samplers`); ``params`` is a float64 array and ``data`` a tuple of arrays
    (gridded or particle data), both passed back unchanged.
    """

    sample: Any
    velocity: Any
    params: np.ndarray
    data: tuple


@nb.njit(cache=True, inline="always")
def no_velocity(params, data, x, y, t):
    """The ``velocity`` function of fields that carry no velocity."""
    return np.nan, np.nan, np.nan


KernelT = TypeVar("KernelT")
BoundsT = TypeVar("BoundsT")


class SignalField(ABC, Generic[KernelT, BoundsT]):
    """What the plane fields and the 3D volumes share: a compiled kernel, a source (the
    swimmers' goal) in a bounded domain, a wavelength and a period, and the parameters that
    define them. Subclasses set ``quantities`` and give ``_domain_around``, the domain when
    none is passed (the reference CFD box around the source)."""

    name: str = "field"
    quantities: tuple[str, ...] = ()

    def __init__(self, kernel: KernelT, source: tuple[float, ...],
                 bounds: BoundsT | None) -> None:
        self._kernel = kernel
        self._source = tuple(finite(f"source {axis}", value)
                             for axis, value in zip("xyz", source, strict=False))
        self._bounds = bounds or self._domain_around(self._source)

    @staticmethod
    @abstractmethod
    def _domain_around(source: tuple[float, ...]) -> BoundsT:
        """The domain around ``source`` when none is given."""

    @property
    @abstractmethod
    def wavelength(self) -> float:
        """Characteristic wavelength ``lambda`` of the signal (length units of L)."""

    @property
    @abstractmethod
    def period(self) -> float:
        """Characteristic period ``T`` (time units of L/U)."""

    @property
    def source(self) -> tuple[float, ...]:
        """Position of the source, the swimmers' goal (a trailing edge for the wakes)."""
        return self._source

    @property
    def bounds(self) -> BoundsT:
        """The flow domain; a swimmer that leaves it has failed."""
        return self._bounds

    def with_domain(self, bounds: BoundsT) -> Self:
        """The same field with another flow domain (the rectangle a swimmer fails on leaving),
        sharing its data; sensors outside the field's data read as before (gridded wakes: the
        edge values)."""
        view = copy.copy(self)
        view._bounds = bounds
        return view

    @property
    def kernel(self) -> KernelT:
        """The compiled form used by every sampler."""
        return self._kernel

    @abstractmethod
    def parameters(self) -> dict[str, Any]:
        """Every parameter that defines the field, for the records of results."""

    def describe(self) -> dict[str, Any]:
        """Name, parameters and geometry, JSON-ready."""
        return {
            "name": self.name,
            "parameters": self.parameters(),
            "quantities": list(self.quantities),
            "wavelength": self.wavelength,
            "period": self.period,
            "source": list(self.source),
            "bounds": list(self.bounds.as_tuple()),
        }

    def quantity_id(self, quantity: str) -> int:
        """The integer code of ``quantity``, with a clear error if this field lacks it."""
        if quantity not in QUANTITY_ID:
            raise ParameterError(
                f"unknown quantity {quantity!r}; choose one of: {', '.join(QUANTITIES)}"
            )
        if quantity not in self.quantities:
            raise MissingQuantityError(
                f"{type(self).__name__} has no {quantity!r} signal; it provides: "
                f"{', '.join(self.quantities)}"
            )
        return QUANTITY_ID[quantity]


class Field(SignalField[FieldKernel, Bounds]):
    """A signal field in the plane: values and spatial gradients of its quantities, sampled in
    batches.

    Subclasses set ``quantities`` (which of :data:`QUANTITIES` they carry) and ``has_velocity``,
    pass their compiled kernel, source and domain to ``__init__`` (the domain defaults to the
    reference CFD box around the source), and give their wavelength, period and parameters.
    """

    has_velocity: bool = False

    @staticmethod
    def _domain_around(source: tuple[float, ...]) -> Bounds:
        return default_bounds(source)

    @property
    def repeat_time(self) -> float | None:
        """Time after which the field repeats exactly: 0 for a steady field, None (the
        default) for one that never repeats. Lets pictures reuse what they computed."""
        return None

    @property
    def time_span(self) -> tuple[float, float] | None:
        """Times over which the field is defined, or None when it is defined for all times."""
        return None

    def gradient_scale(self, quantity: str, n: int = 40_000, phases: int = 8) -> float:
        """The largest gradient magnitude of ``quantity`` over the domain: the maximum over a
        regular grid of about ``n`` points at ``phases`` times in one period. A scale for
        detection thresholds, which differ by orders of magnitude between quantities."""
        b = self.bounds
        side = max(int(np.sqrt(n * (b.xmax - b.xmin) / (b.ymax - b.ymin))), 2)
        gx, gy = np.meshgrid(np.linspace(b.xmin, b.xmax, side),
                             np.linspace(b.ymin, b.ymax, max(n // side, 2)))
        points = np.column_stack([gx.ravel(), gy.ravel()])
        start = 0.0 if self.time_span is None else self.time_span[0]
        return float(max(np.hypot(*self.sample(quantity, points, start + k * self.period
                                               / phases).gradient.T).max()
                         for k in range(phases)))

    def sample(self, quantity: str, points: np.ndarray, t: float | np.ndarray) -> Sample:
        """Value and spatial gradient of ``quantity`` at ``points`` (N x 2) and time(s) ``t``."""
        q = self.quantity_id(quantity)
        x, y, times = _points_and_times(points, t)
        k = self.kernel
        sample_points, _ = point_samplers(k.sample, k.velocity, x.size >= PARALLEL_POINTS)
        value, gradient = sample_points(k.params, k.data, x, y, times, q)
        return Sample(value, gradient)

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> VelocitySample:
        """Velocity and signed vorticity at ``points`` (N x 2) and time(s) ``t``."""
        if not self.has_velocity:
            raise MissingQuantityError(f"{type(self).__name__} carries no velocity field")
        x, y, times = _points_and_times(points, t)
        k = self.kernel
        _, velocity_points = point_samplers(k.sample, k.velocity, x.size >= PARALLEL_POINTS)
        velocity, vorticity = velocity_points(k.params, k.data, x, y, times)
        return VelocitySample(velocity, vorticity)


class ConvectiveField(Field):
    """A field carried by a stream ``free_stream`` (U) that has no wave of its own.

    Its length scale is the body length L = 1 and its period the convective time L / U.
    """

    free_stream: float

    @property
    def wavelength(self) -> float:
        return 1.0

    @property
    def period(self) -> float:
        return 1.0 / self.free_stream


def _points_and_times(points: np.ndarray, t: float | np.ndarray):
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ParameterError(f"points must be an N x 2 array of (x, y) (got shape {points.shape})")
    points = finite_array("points", points)
    times = np.asarray(t, dtype=np.float64)
    if times.ndim == 0:
        times = np.full(points.shape[0], float(times))
    elif times.shape != (points.shape[0],):
        raise ParameterError(
            f"t must be a scalar or one time per point, shape ({points.shape[0]},) "
            f"(got shape {times.shape})"
        )
    times = finite_array("t", times)
    return np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]), times


PARALLEL_POINTS = 4096
"""Batches at least this large are sampled on all cores; smaller ones on one (starting the
worker threads costs more than a few thousand samples, and far more on a busy machine)."""


@functools.cache
def point_samplers(sample, velocity, parallel: bool = True):
    """Batched samplers of one field's compiled functions: ``(sample_points, velocity_points)``,
    on all cores (``parallel``) or on one.

    They are :mod:`flows.point_kernels` bound to the field's functions, which numba then inlines
    into the loops (saving the reference counting of its arrays at every call, tens of ns a
    sample), compiled once per machine and cached on disk (:func:`core.compiled.bound_module`).
    """
    from trailtrack.core.compiled import bound_module

    kernels = bound_module("trailtrack.flows.point_kernels", sample=sample, velocity=velocity)
    if parallel:
        return kernels.sample_points, kernels.velocity_points
    return kernels.sample_points_serial, kernels.velocity_points_serial


def default_bounds(source: tuple[float, float]) -> Bounds:
    """The reference CFD domain ``[-24, 8] x [-8, 8]`` (docs/science.md section 1), placed at
    ``source``."""
    sx, sy = source
    return Bounds(sx - 24.0, sx + 8.0, sy - 8.0, sy + 8.0)


EMPTY_DATA: tuple = (np.zeros(1),)
"""The ``data`` of analytic fields, which need none (numba wants a concrete tuple type)."""
