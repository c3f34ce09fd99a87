"""Wakes by name or by file: the shipped default wake, wake files, and named wakes that are
generated on first use into a cache folder and load instantly afterwards."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import platformdirs

from flows.gridded import GriddedWake, WakeFileError

DEFAULT_WAKE = Path(__file__).parent / "data" / "cylinder-re200.npz"
"""The wake shipped with the package (see its metadata for the command that made it)."""

CACHE_ENV = "TRAILTRACK_CACHE"
"""Environment variable that moves the cache of generated wakes."""


@dataclass(frozen=True)
class WakeRecipe:
    """How to generate a named wake with the project's CFD generator (:mod:`flows.lbm`):
    ``source`` names its simulation (``simulate_<source>``)."""

    name: str
    description: str
    source: str
    reynolds: float
    cells_per_length: int = 20

    def generate(self, progress: bool = True, **overrides) -> GriddedWake:
        """Run the simulation (minutes) and return the wake, its command recorded."""
        from flows import lbm

        options = {"reynolds": self.reynolds, "cells_per_length": self.cells_per_length,
                   "progress": progress, **overrides}
        frames = getattr(lbm, f"simulate_{self.source}")(**options)
        wake = frames.to_wake()
        extra = " ".join(f"--{k.replace('_', '-')} {v}" for k, v in overrides.items())
        wake.metadata["command"] = f"trailtrack wake generate {self.name} {extra}".strip()
        wake.metadata["name"] = self.name
        return wake


CATALOGUE: dict[str, WakeRecipe] = {
    recipe.name: recipe
    for recipe in (
        WakeRecipe(f"cylinder-re{re}", f"fixed cylinder at Re {re}, 2S drag wake", "cylinder",
                   float(re))
        for re in (200, 300, 400, 500)
    )
}


def cache_dir() -> Path:
    """Folder of generated wakes: ``$TRAILTRACK_CACHE`` or the user cache folder."""
    folder = os.environ.get(CACHE_ENV)
    return Path(folder) if folder else platformdirs.user_cache_path("trailtrack") / "wakes"


def cached_path(name: str) -> Path:
    return cache_dir() / f"{name}.npz"


def open_wake(name_or_path: str | Path, progress: bool = True) -> GriddedWake:
    """The wake a name stands for: ``default``, a catalogue name (generated into the cache on
    first use) or a wake file (``.npz``)."""
    name = str(name_or_path)
    if name == "default":
        return GriddedWake.load(DEFAULT_WAKE)
    if name in CATALOGUE:
        path = cached_path(name)
        if not path.exists():
            CATALOGUE[name].generate(progress=progress).save(path)
        return GriddedWake.load(path)
    path = Path(name)
    if path.suffix == ".npz" or path.exists():
        return GriddedWake.load(path)
    raise WakeFileError(f"unknown wake {name!r}; choose default, one of "
                        f"{', '.join(CATALOGUE)}, or a wake file (.npz)")


def is_wake_name(name: str) -> bool:
    """Whether ``name`` names a wake (default, catalogue, or a file)."""
    return name == "default" or name in CATALOGUE or name.endswith(".npz") or Path(name).exists()
