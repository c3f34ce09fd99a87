"""The one rule for a job's memory: a job whose estimate of the memory it needs (made from its
parameters, before it allocates anything) exceeds what this machine has available is refused in
one line, saying how much it would need and what to lower."""

from __future__ import annotations

import os
from pathlib import Path

from trailtrack.core.validation import ParameterError

_CGROUP = Path("/sys/fs/cgroup")
"""Where a container's memory limit shows (cgroup v2: ``memory.max``; v1: ``memory/``)."""


def _read_int(path: Path) -> int | None:
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None  # absent, unreadable or "max": no limit there


def _meminfo_available() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (Linux), in bytes."""
    try:
        with open("/proc/meminfo") as lines:
            for line in lines:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_available() -> int | None:
    """What this process's container may still allocate (its cgroup's limit less its use),
    in bytes; None outside a limited container."""
    for limit, used in ((_CGROUP / "memory.max", _CGROUP / "memory.current"),
                        (_CGROUP / "memory" / "memory.limit_in_bytes",
                         _CGROUP / "memory" / "memory.usage_in_bytes")):
        cap = _read_int(limit)
        if cap is not None and cap < 2**60:  # v1 writes "no limit" as about 2^63
            return max(0, cap - (_read_int(used) or 0))
    return None


def available_memory() -> int | None:
    """The bytes of memory a new job can have on this machine now: the system's available
    memory (``/proc/meminfo``, else the free physical pages of ``os.sysconf``), or the
    container's remaining limit where that is lower; None where nothing says."""
    system = _meminfo_available()
    if system is None:
        try:
            system = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            system = None
    known = [v for v in (system, _cgroup_available()) if v is not None]
    return min(known) if known else None


def size_text(count: float) -> str:
    """``count`` bytes in binary units, to three figures: ``"340 GiB"``."""
    value = float(count)
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if value < 1024:
            return f"{value:.3g} {unit}"
        value /= 1024
    return f"{value:.3g} PiB"


def check_memory(what: str, need: float, lower: str) -> None:
    """Refuse (:class:`ParameterError`) the job ``what`` describes ("a sweep of 3,200 cells")
    if the ``need`` bytes it is estimated to need exceed :func:`available_memory`; ``lower``
    names what to lower ("--starts"). Call it before allocating: every estimate of a job's
    memory goes through this one rule."""
    available = available_memory()
    if available is not None and need > available:
        raise ParameterError(f"{what} would need about {size_text(need)} of memory, more than "
                             f"the {size_text(available)} this machine has available; lower "
                             f"{lower}")
