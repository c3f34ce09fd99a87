"""Parameter checks shared by every layer: one clear, one-line error per bad input."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it and the range."""


def finite(name: str, value: float) -> float:
    """Return ``value`` as a float, refusing NaN and infinities."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number (got {value!r})") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be a finite number (got {value})")
    return value


def positive(name: str, value: float) -> float:
    """A finite number > 0."""
    value = finite(name, value)
    if value <= 0:
        raise ParameterError(f"{name} must be > 0 (got {value:g})")
    return value


def non_negative(name: str, value: float) -> float:
    """A finite number >= 0."""
    value = finite(name, value)
    if value < 0:
        raise ParameterError(f"{name} must be >= 0 (got {value:g})")
    return value


def in_range(name: str, value: float, low: float, high: float) -> float:
    """A finite number in the closed interval [low, high]."""
    value = finite(name, value)
    if not low <= value <= high:
        raise ParameterError(f"{name} must be in [{low:g}, {high:g}] (got {value:g})")
    return value


def choice(name: str, value: str, allowed: Iterable[str]) -> str:
    """One of a fixed set of names."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ParameterError(f"unknown {name} {value!r}; choose one of: {', '.join(allowed)}")
    return value


def finite_array(name: str, values: np.ndarray) -> np.ndarray:
    """A float64 array with no NaN or infinity."""
    array = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        bad = np.flatnonzero(~np.isfinite(array.ravel()))
        raise ParameterError(
            f"{name} must be finite; {bad.size} entries are NaN or infinite "
            f"(first at flat index {bad[0]})"
        )
    return array


def seed(value: int) -> int:
    """A random seed: a whole number >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ParameterError(f"seed must be a whole number >= 0 (got {value!r})")
    return int(value)
