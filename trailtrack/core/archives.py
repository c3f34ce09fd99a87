"""``.npz`` files: written the same byte for byte for the same arrays, and, from elsewhere,
sized before they are read.

``np.load(..., allow_pickle=False)`` keeps an archive from running code, but not from
exhausting memory: a member may inflate to gigabytes (a zip bomb), or declare in its header an
array far larger than the file (numpy allocates it before reading). :func:`declared_bytes`
reads only the zip's directory and each member's ``.npy`` header, so a reader can refuse such a
file before it inflates anything. :func:`write_arrays` writes what ``np.savez`` does, but with
a fixed date on every member (``np.savez`` stamps the time of writing), so that the same arrays
give the same file: a resumed run's policies equal an uninterrupted run's, byte for byte.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from trailtrack.core.records import atomic_path, regular_file

_HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0,
                   (2, 0): np.lib.format.read_array_header_2_0}


_DATE = (1980, 1, 1, 0, 0, 0)
"""The date of every member :func:`write_arrays` writes: the zip format's earliest."""


def write_arrays(path: str | Path, arrays: dict, compress: bool = False) -> None:
    """Write ``arrays`` (name -> array-like) to the ``.npz`` at ``path``, atomically, as
    ``np.savez`` (``compress``: ``np.savez_compressed``) would, with a fixed date."""
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with atomic_path(path, suffix=".npz") as tmp, \
            zipfile.ZipFile(tmp, "w", compression=method, allowZip64=True) as archive:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_DATE)
            info.compress_type = method
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def declared_bytes(path: str | Path, loaded: Mapping[str, int] | None = None) -> int:
    """The most memory reading the ``.npz`` at ``path`` could take: the larger of its members'
    inflated sizes and the arrays their headers declare, where ``loaded`` (a dtype's name ->
    bytes per element) says what a reader widens a dtype to: each such member counts at that
    width, and the largest of them once more as read (it is widened after it is read). Raises
    ``zipfile.BadZipFile`` for a file that is not a zip, ``ValueError`` for a member that is
    not a plain ``.npy`` array (an object array would need pickles) or a path that is no
    regular file (:func:`core.records.regular_file`)."""
    loaded = loaded or {}
    inflated = declared = widened = 0
    with zipfile.ZipFile(regular_file(path)) as archive:
        for info in archive.infolist():
            inflated += info.file_size
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                reader = _HEADER_READERS.get(version)
                if reader is None:
                    raise ValueError(f"member {info.filename} has .npy version {version}")
                shape, _, dtype = reader(member)
            if dtype.hasobject:
                raise ValueError(f"member {info.filename} holds Python objects")
            count = int(np.prod(shape, dtype=object))
            declared += count * max(dtype.itemsize, loaded.get(dtype.name, 0))
            if dtype.name in loaded:
                widened = max(widened, count * dtype.itemsize)
    return max(inflated, declared + widened)


def open_arrays(path: str | Path, limit: int, kind: str, error: type[Exception],
                loaded: Mapping[str, int] | None = None) -> np.lib.npyio.NpzFile:
    """The ``.npz`` at ``path`` (a ``kind`` file: ``wake``, ``volume``) opened without pickles,
    once :func:`declared_bytes` (with ``loaded``) shows it takes at most ``limit`` bytes; a
    missing, unreadable or oversized file is one line of ``error``."""
    try:
        size = declared_bytes(path, loaded)  # before anything inflates
    except FileNotFoundError:
        raise error(f"{kind} file {path} does not exist") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as failure:
        raise error(f"{kind} file {path} is not a readable .npz archive of arrays "
                    f"({failure})") from None
    if size > limit:
        raise error(f"{kind} file {path} declares {size / 1e9:.3g} GB of arrays, more than "
                    f"the {limit / 1e9:g} GB a {kind} may hold")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as failure:
        raise error(f"{kind} file {path} is not a readable .npz archive ({failure})") from None
