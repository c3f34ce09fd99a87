"""Wakes by name or by file: the shipped default, files on disk, and generated named wakes."""

from __future__ import annotations

from pathlib import Path

from flows.gridded import GriddedWake, WakeFileError

DEFAULT_WAKE = Path(__file__).parent / "data" / "cylinder-re200.npz"
"""The wake shipped with the package, made by ``trailtrack wake generate cylinder-re200``."""


def open_wake(name_or_path: str | Path) -> GriddedWake:
    """The wake stored at a path (a ``.npz`` wake file)."""
    path = Path(name_or_path)
    if path.suffix == ".npz" or path.exists():
        return GriddedWake.load(path)
    raise WakeFileError(f"unknown flow or wake {str(name_or_path)!r}: not a wake file (.npz)")
