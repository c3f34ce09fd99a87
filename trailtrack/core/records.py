"""Results on disk, written atomically, so an interrupted job never leaves a torn file; and
files from elsewhere read within bounds: only regular files (a device or a FIFO would be read
without end or block for ever), JSON of bounded size and depth."""

from __future__ import annotations

import glob
import json
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` if all went well.

    ``suffix`` ends the temporary name, for writers that insist on an extension.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.",
                                suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the permissions open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _remove_orphans(path: Path) -> None:
    """Delete the temporaries of ``path`` that a killed writer left (their names carry the
    writer's process id; a live writer's are kept)."""
    for orphan in path.parent.glob(f".{glob.escape(path.name)}.*"):
        pid = orphan.name[len(path.name) + 2:].split(".", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            orphan.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON to ``path``, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


MAX_JSON_BYTES = 64 * 2**20
"""The largest JSON file or string read from elsewhere (a study's record holds kilobytes)."""
MAX_JSON_DEPTH = 64
"""The deepest nesting of lists and objects in JSON read from elsewhere (records nest 5)."""


def regular_file(path: str | Path) -> Path:
    """``path``, once it names a regular file (through any symlinks); raises
    ``FileNotFoundError`` if nothing is there and ``ValueError`` for a folder, a device, a
    FIFO or a socket."""
    mode = os.stat(path).st_mode
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a device or a FIFO)"
        raise ValueError(f"{path} is {kind}")
    return Path(path)


def parse_json(text: str) -> Any:
    """``json.loads(text)`` within :data:`MAX_JSON_BYTES` and :data:`MAX_JSON_DEPTH`; raises
    ``ValueError`` (one line) for anything else."""
    if len(text) > MAX_JSON_BYTES:
        raise ValueError(f"{len(text)} characters of JSON, more than {MAX_JSON_BYTES}")
    try:
        data = json.loads(text)
    except RecursionError:
        raise ValueError(f"JSON nested deeper than {MAX_JSON_DEPTH} levels") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"not JSON ({error})") from None
    level, todo = 0, [data]
    while todo:  # breadth first, without recursion
        level += 1
        if level > MAX_JSON_DEPTH:
            raise ValueError(f"JSON nested deeper than {MAX_JSON_DEPTH} levels")
        todo = [v for item in todo if isinstance(item, dict | list)
                for v in (item.values() if isinstance(item, dict) else item)]
    return data


def read_json(path: str | Path) -> Any:
    """The JSON in the regular file at ``path``, within the bounds of :func:`parse_json`;
    ``ValueError`` (one line) for a file that is too large, no text or no such JSON."""
    path = regular_file(path)
    if path.stat().st_size > MAX_JSON_BYTES:
        raise ValueError(f"{path.stat().st_size} bytes, more than {MAX_JSON_BYTES} of JSON")
    try:
        text = path.read_text()
    except UnicodeDecodeError as error:
        raise ValueError(f"not text ({error})") from None
    return parse_json(text)


def read_record(path: str | Path, recovery: str = "delete it to start that work over") -> Any:
    """The JSON record at ``path``; one that is damaged (truncated, not JSON, not text, too
    large or deep, not a file) is a one-line :class:`ParameterError` naming it and
    ``recovery``, never a traceback."""
    from trailtrack.core.validation import ParameterError

    try:
        return read_json(path)
    except ValueError as error:
        raise ParameterError(f"{path} is damaged ({error}); {recovery}") from None
    except OSError as error:
        raise ParameterError(f"{path} cannot be read ({error.strerror}); {recovery}") from None


def resumed_record(path: str | Path | None, parameters: dict) -> dict:
    """The record of a cell-by-cell job: ``{"parameters": ..., "cells": [...]}``, read back
    from ``path`` when it holds one (so its finished cells are not run again), else a new one.
    A record made with other ``parameters``, or a file that is no such record, is a one-line
    error before any work: its cells are kept, never overwritten."""
    from trailtrack.core.validation import ParameterError

    parameters = json.loads(json.dumps(parameters))
    if path is None or not Path(path).exists():
        return {"parameters": parameters, "cells": []}
    previous = read_record(path, "delete it to run its cells again")
    if not (isinstance(previous, dict) and isinstance(previous.get("parameters"), dict)
            and isinstance(previous.get("cells"), list)):
        raise ParameterError(f"{path} is not a study record; choose another output, or "
                             "--restart to replace it")
    if previous["parameters"] != parameters:
        changed = sorted(k for k in previous["parameters"].keys() | parameters.keys()
                         if previous["parameters"].get(k) != parameters.get(k))
        raise ParameterError(f"{path} holds a record made with other parameters (they differ "
                             f"in {', '.join(changed)}); choose another output, or --restart "
                             "to discard it")
    return previous
