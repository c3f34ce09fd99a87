"""Parameter checks shared by every layer: one clear, one-line error per bad input."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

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


SEED_LIMIT = 2**63
"""Seeds lie below this: the compiled kernels key their noise with 64-bit integers."""


def seed(value: int) -> int:
    """A random seed: a whole number in ``[0, 2^63)``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or \
            not 0 <= value < SEED_LIMIT:
        raise ParameterError(f"seed must be a whole number from 0 to 2^63 - 1 (got {value!r})")
    return int(value)


MAX_TURN_RATE = 1e3
"""The largest turn rate Omega taken, in U/L: a turning radius of a thousandth of the speed
(the study's swimmers turn at 3 U/L)."""
MIN_TURN_RATE = 1e-9
"""The smallest turn rate Omega taken, in U/L: a turning radius of a billion times the speed;
below, the radius ``V / Omega`` a record states can overflow to infinity."""
MAX_SPEED = 1e2
"""The largest swimming speed V taken, in U (the study's swimmers swim at 0.25 U)."""


def _positive_at_most(name: str, value: float, high: float, unit: str, study: str,
                      low: float = 0.0) -> float:
    """A finite number in ``(0, high]`` and at least ``low``; outside, the error says what the
    study used."""
    value = positive(name, value)
    if value > high or value < low:
        bound = f"at most {high:g}" if value > high else f"at least {low:g}"
        raise ParameterError(f"{name} must be {bound} {unit} (got {value:g}); the "
                             f"study's swimmers {study}")
    return value


def turn_rate(value: float) -> float:
    """A turn rate Omega in ``[MIN_TURN_RATE, MAX_TURN_RATE]`` U/L."""
    return _positive_at_most("turn rate Omega", value, MAX_TURN_RATE, "U/L", "turn at 3 U/L",
                             MIN_TURN_RATE)


def swimming_speed(value: float) -> float:
    """A swimming speed V in ``(0, MAX_SPEED]`` U."""
    return _positive_at_most("swimming speed V", value, MAX_SPEED, "U", "swim at 0.25 U")


def output_file(name: str, path: str | os.PathLike, suffixes: Iterable[str] = ()) -> Path:
    """A file a job will write when it is done, checked before it starts: named, with one
    of ``suffixes`` (any when empty), not a folder, and in a folder that exists or can be
    made and that may be written."""
    if not str(path).strip():
        raise ParameterError(f"{name} must name a file (got an empty path)")
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{name} {str(path)!r} is a folder; name a file in it")
    suffixes = tuple(suffixes)
    if suffixes and path.suffix.lower() not in suffixes:
        raise ParameterError(f"{name} must end in {' or '.join(suffixes)} (got {str(path)!r})")
    if path.exists() and not os.access(path, os.W_OK):
        raise ParameterError(f"{name} {str(path)!r} may not be written; choose another path")
    _writable_folder(name, path.parent)
    return path


def output_folder(name: str, path: str | os.PathLike) -> Path:
    """A folder a job will write into, checked before it starts: named, not a file, and
    existing or makeable where it may be written."""
    if not str(path).strip():
        raise ParameterError(f"{name} must name a folder (got an empty path)")
    path = Path(path)
    _writable_folder(name, path)
    return path


def _writable_folder(name: str, folder: Path) -> None:
    """``folder`` exists (or its first existing ancestor does) as a writable folder."""
    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ParameterError(f"{name}: {str(existing)!r} is a file, so no folder can be made "
                             "in it; choose another path")
    try:  # a probe, as permissions, read-only mounts and special file systems all decide
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        raise ParameterError(f"{name}: the folder {str(existing)!r} cannot be written "
                             f"({error.strerror}); choose another path") from None
