"""Parameter checks shared by every layer: one clear, one-line error per bad input."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Mapping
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


def _shown(value) -> str:
    """``value``'s repr on one line and at most 80 characters, for a one-line message."""
    return _clipped(" ".join(repr(value).split()), 80)


def _whole_below(value, limit: int) -> bool:
    """Whether ``value`` is a whole number (not a bool) in ``[0, limit)``."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer)) and \
        0 <= value < limit


def seed(value: int, limit: int = SEED_LIMIT) -> int:
    """A random seed: a whole number in ``[0, limit)`` (default ``2^63``)."""
    if not _whole_below(value, limit):
        power = limit.bit_length() - 1
        top = f"2^{power} - 1" if limit == 2**power else f"{limit - 1}"
        raise ParameterError(f"seed must be a whole number from 0 to {top} (got {_shown(value)})")
    return int(value)


RANDOM_STATE_LIMIT = 2**32
"""Seeds of ``numpy.random.RandomState`` (dm_control's ``random``) lie below this."""


def random_state(name: str, value):
    """dm_control's ``random``: None, a ``numpy.random.RandomState`` or a seed in
    ``[0, 2^32)``, the seeds the RandomState it is turned into takes."""
    if value is None or isinstance(value, np.random.RandomState):
        return value
    if not _whole_below(value, RANDOM_STATE_LIMIT):
        raise ParameterError(f"{name} must be None, a numpy.random.RandomState or a whole-number "
                             f"seed from 0 to 2^32 - 1 (got {_shown(value)})")
    return int(value)


def flag(name: str, value) -> bool:
    """A switch: ``True`` or ``False`` only, since any other value (``"no"``) is truthy."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be True or False (got {_shown(value)})")
    return bool(value)


def instance(name: str, value, kind: type | tuple[type, ...], what: str):
    """``value`` when it is a ``kind``; else an error saying that ``name`` takes ``what``."""
    if not isinstance(value, kind):
        raise ParameterError(f"{name} must be {what} (got {type(value).__name__})")
    return value


def mapping(name: str, value) -> dict:
    """A copy of keyword options given as a mapping (None: none)."""
    if value is None:
        return {}
    return dict(instance(name, value, Mapping, "a dict of keyword options or None"))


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
    _short_enough(name, path, _TEMPORARY_NAME, _TEMPORARY_NAME)
    try:
        if path.is_dir():
            raise ParameterError(f"{name} {str(path)!r} is a folder; name a file in it")
        suffixes = tuple(suffixes)
        if suffixes and path.suffix.lower() not in suffixes:
            raise ParameterError(f"{name} must end in {' or '.join(suffixes)} (got "
                                 f"{str(path)!r})")
        if path.exists() and not os.access(path, os.W_OK):
            raise ParameterError(f"{name} {str(path)!r} may not be written; choose another "
                                 "path")
        _writable_folder(name, path.parent)
    except OSError as error:  # a folder on the way that may not be searched, ...
        raise ParameterError(f"{name} {_clipped(str(path))!r} cannot be checked "
                             f"({error.strerror}); choose another path") from None
    return path


def output_folder(name: str, path: str | os.PathLike) -> Path:
    """A folder a job will write into, checked before it starts: named, not a file, and
    existing or makeable where it may be written."""
    if not str(path).strip():
        raise ParameterError(f"{name} must name a folder (got an empty path)")
    path = Path(path)
    _short_enough(name, path, 0, _FILES_INSIDE)
    try:
        _writable_folder(name, path)
    except OSError as error:
        raise ParameterError(f"{name} {_clipped(str(path))!r} cannot be checked "
                             f"({error.strerror}); choose another path") from None
    return path


_TEMPORARY_NAME = 22
"""The bytes the atomic write adds to a file's name for the temporary file it writes first
(:func:`core.records.atomic_path`: ``.NAME.PID.XXXXXXXX.tmp``)."""
_FILES_INSIDE = 64
"""The bytes a job's files add to the path of the folder it writes them in (``/sweep.json``
and its temporary name)."""


def _clipped(text: str, most: int = 40) -> str:
    return text if len(text) <= most else text[:most - 3] + "..."


def _pathconf(folder: Path, limit: str, default: int) -> int:
    try:
        return int(os.pathconf(folder, limit))
    except (OSError, ValueError, TypeError):
        return default


def _short_enough(name: str, path: Path, last: int, longer: int) -> None:
    """Every name along ``path`` within the file system's limit on a name (``last`` bytes less
    for its final name), and the whole path, ``longer`` bytes longer, within its limit on a
    path: a longer one would fail only as the job writes it ("File name too long")."""
    absolute = Path(os.path.abspath(path))
    existing = absolute
    while existing != existing.parent:
        try:
            if existing.exists():
                break
        except OSError:  # a name too long, a folder that may not be searched: go up
            pass
        existing = existing.parent
    name_max = _pathconf(existing, "PC_NAME_MAX", 255)
    path_max = _pathconf(existing, "PC_PATH_MAX", 4096)
    parts = absolute.parts[1:]
    for i, part in enumerate(parts):
        allowed = name_max - (last if i == len(parts) - 1 else 0)
        size = len(os.fsencode(part))
        if size > allowed:
            spare = f" ({name_max} less the {last} its temporary file adds)" \
                if allowed < name_max else ""
            raise ParameterError(f"{name}: the name {_clipped(part)!r} is {size} bytes long; "
                                 f"names there take at most {allowed} bytes{spare}; choose a "
                                 "shorter name")
    size = len(os.fsencode(str(absolute))) + longer
    if size >= path_max:
        raise ParameterError(f"{name}: the path {_clipped(str(absolute))!r} is {size} bytes "
                             f"long with what is written there; paths there take at most "
                             f"{path_max - 1} bytes; choose a shorter path")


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
