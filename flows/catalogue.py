"""Wakes by name or by file: the shipped default wake, wake files, and named wakes that are
generated into a cache folder (on first use, or on request) and load instantly afterwards.

The cache holds one entry per recipe and parameters: ``NAME.npz`` for the recipe as catalogued,
``NAME--cells-per-length-40.npz`` for a generation with other parameters. A process that
generates an entry holds a lock on it (``ENTRY.npz.lock``), so a second one asking for the
same entry waits and then loads it instead of generating it again.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from trailtrack.core import mpi
from trailtrack.core.compiled import CACHE_ENV, cache_root
from trailtrack.core.records import parse_json, regular_file
from trailtrack.core.validation import ParameterError
from trailtrack.flows.cfd.cylinder import simulate_cylinder
from trailtrack.flows.cfd.fish3d import DEFAULT_OPTIONS as FISH3D_OPTIONS
from trailtrack.flows.cfd.fish3d import CarangiformMotion, FishBody, simulate_fish3d
from trailtrack.flows.cfd.foil import FoilMotion, simulate_foil
from trailtrack.flows.cfd.frames import WakeFrames
from trailtrack.flows.cfd.options import SOLVERS, WakeOptions
from trailtrack.flows.gridded import GriddedWake, WakeFileError
from trailtrack.flows.volume import GriddedVolume

DEFAULT_WAKE = Path(__file__).parent / "data" / "cylinder-re200.npz"
"""The wake shipped with the package (see its metadata for the command that made it)."""

SHIPPED: dict[str, Path] = {
    "default": DEFAULT_WAKE,
    "cylinder-re200": DEFAULT_WAKE,
    "foil-re5000-st0.25": DEFAULT_WAKE.parent / "foil-re5000-st0.25.npz",
}
"""The wakes the package carries, by name, stored coarser than generated (see each file's
``pack_command``): they load without generating anything. A catalogued wake generated into the
cache (at full resolution) takes precedence over its shipped copy."""

_OPTION_FIELDS = frozenset(f.name for f in dataclasses.fields(WakeOptions))


COMMAND_OPTIONS = frozenset({"cells_per_length", "solver", "box", "mach", "transient",
                             "frames_per_period"})
"""The parameters ``trailtrack wake generate`` takes as options (``--box=X0,X1,Y0,Y1``)."""


XLB_SLOWER = 5
"""How many times longer a recipe takes on XLB than on pylbm, on one core (the Re 200
cylinder: 2,922 s against 588 s, docs/validation.md)."""


class WakeNotGeneratedError(ParameterError):
    """A catalogued wake is asked for without generating it, and it is not in the cache."""


@dataclass(frozen=True)
class WakeRecipe:
    """How to generate a named wake with the project's CFD generator (:mod:`flows.cfd`):
    ``simulate`` is its simulation (:func:`flows.cfd.cylinder.simulate_cylinder`,
    :func:`flows.cfd.foil.simulate_foil`), called as ``simulate(options, progress=...,
    **body)``: ``options`` the shared :class:`flows.cfd.options.WakeOptions`, ``body`` the
    body's own keyword arguments (the foil's ``motion``, ``store_stride``, ...). The cfd
    modules import pylbm only when a simulation runs."""

    name: str
    description: str
    simulate: Callable[..., WakeFrames]
    options: WakeOptions
    body: Mapping[str, Any] = field(default_factory=dict)
    minutes: int = 60
    """About how long the simulation takes on one core (docs/benchmarks.md)."""
    dimensions: int = 2
    """2: a wake (:class:`flows.gridded.GriddedWake`); 3: a volume
    (:class:`flows.volume.GriddedVolume`, for the 3D agent)."""

    def changed(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """The ``overrides`` that differ from the recipe's own values, sorted by name."""
        own = {**dataclasses.asdict(self.options), **self.body}
        unknown = sorted(set(overrides) - set(own) - _OPTION_FIELDS)
        if unknown:
            raise ParameterError(f"{self.name} has no parameter {', '.join(unknown)}; it takes "
                                 f"{', '.join(sorted(own))}")
        return {k: overrides[k] for k in sorted(overrides) if overrides[k] != own.get(k)}

    def entry(self, **overrides) -> str:
        """The cache entry's name: the recipe's own name, or it with the changed parameters
        (``cylinder-re200--cells-per-length-40``)."""
        def text(value) -> str:
            if isinstance(value, (tuple, list)):
                return "_".join(text(v) for v in value)
            return f"{value:g}" if isinstance(value, float) else str(value)

        return "--".join([self.name, *(f"{k.replace('_', '-')}-{text(v)}"
                                       for k, v in self.changed(overrides).items())])

    def command(self, **overrides) -> str:
        """The command that generates the entry of these parameters: ``trailtrack wake
        generate`` where it takes every changed parameter (:data:`COMMAND_OPTIONS`), else the
        Python call."""
        changed = self.changed(overrides)
        if not set(changed) <= COMMAND_OPTIONS:
            arguments = "".join(f", {k}={v!r}" for k, v in changed.items())
            return (f"python -c \"from trailtrack.flows.catalogue import generate_wake; "
                    f"generate_wake('{self.name}'{arguments})\"")

        def option(key: str, value) -> str:
            if isinstance(value, (tuple, list)):
                return f"--{key.replace('_', '-')}={','.join(f'{v:g}' for v in value)}"
            return f"--{key.replace('_', '-')} {value}"

        extra = " ".join(option(k, v) for k, v in changed.items())
        return f"trailtrack wake generate {self.name} {extra}".strip()

    def describe(self) -> dict[str, Any]:
        """What the recipe makes, without making it: its options and body, JSON-ready."""
        def plain(value):
            if dataclasses.is_dataclass(value):
                return plain(dataclasses.asdict(value))
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            if isinstance(value, type):  # a dtype
                return value.__name__
            return list(value) if isinstance(value, tuple) else value

        return {"name": self.name, "description": self.description,
                "simulate": f"{self.simulate.__module__}.{self.simulate.__name__}",
                "options": plain(self.options), **plain(dict(self.body)),
                "minutes_on_one_core": self.minutes, "command": self.command()}

    def time_limit_s(self, overrides: Mapping[str, Any]) -> float:
        """A bound on the wall time of a generation with ``overrides``: ten times
        :attr:`minutes` scaled to its cells and steps (the cells per length cubed, over the
        Mach number and the box's area), and ten minutes for pylbm's build."""
        options = dataclasses.replace(
            self.options, **{k: v for k, v in overrides.items() if k in _OPTION_FIELDS})

        def area(box) -> float:
            return (box[1] - box[0]) * (box[3] - box[2])

        work = ((options.cells_per_length / self.options.cells_per_length) ** 3
                * (self.options.mach / options.mach) * area(options.box) / area(self.options.box))
        return 600.0 + 10.0 * 60.0 * self.minutes * work

    def generate(self, progress: bool = True, processes: int = 1,
                 **overrides) -> GriddedWake | GriddedVolume | None:
        """Run the simulation (minutes) and return the wake, its command recorded.
        ``overrides`` replace fields of ``options`` (``cells_per_length``, ...) or the body's
        keyword arguments. ``processes`` > 1 runs it on that many MPI processes
        (:func:`generate_in_parallel`), or on one, saying so, when fewer cores than that are
        free (:func:`core.mpi.free_cores`). Run under MPI itself, it returns the wake on the
        first process and None on the others."""
        self.changed(overrides)  # a clear error for a parameter the recipe lacks
        if processes > 1 and self.dimensions == 3:
            raise ParameterError(f"{self.name} is a 3D lattice, which runs on one process "
                                 "(leave --processes out)")
        if processes > 1:
            free = mpi.free_cores()
            if free < processes - 0.5:
                print(f"{self.name}: only {free:.1f} of this machine's cores are free, fewer "
                      f"than {processes} processes; running on one process instead (MPI "
                      "processes that share a busy core wait for each other: slower than one; "
                      "docs/notes/cfd.md)", file=sys.stderr, flush=True)
            else:
                return generate_in_parallel(self.name, processes, progress, overrides)
        shared = {k: v for k, v in overrides.items() if k in _OPTION_FIELDS}
        body = {**self.body, **{k: v for k, v in overrides.items() if k not in _OPTION_FIELDS}}
        frames = self.simulate(dataclasses.replace(self.options, **shared), progress=progress,
                               **body)
        if frames is None:
            return None
        wake = frames.to_wake() if isinstance(frames, WakeFrames) else frames
        wake.metadata["command"] = self.command(**overrides)
        wake.metadata["name"] = self.name
        wake.metadata["cache_entry"] = self.entry(**overrides)
        return wake


def generate_in_parallel(name: str, processes: int, progress: bool,
                         overrides: Mapping[str, Any]) -> GriddedWake:
    """The catalogued wake ``name`` (with ``overrides``) simulated on ``processes`` MPI
    processes by :mod:`flows.mpi_generate`; their output (the first one's progress) goes to
    this process's. A failing process ends the job (:func:`core.mpi.run`), and so does a run
    far longer than the recipe's estimate (:meth:`WakeRecipe.time_limit_s`)."""
    recipe = CATALOGUE[name]
    with tempfile.TemporaryDirectory(prefix="trailtrack-mpi-") as folder:
        out = Path(folder) / f"{name}.npz"
        mpi.run(["-m", "trailtrack.flows.mpi_generate", name, str(out), json.dumps(dict(overrides)),
                 "1" if progress else "0"], processes, recipe.time_limit_s(overrides),
                f"the wake {name}")
        if not out.exists():
            raise mpi.JobFailed(f"the {processes}-process run of {name} wrote no wake")
        return GriddedWake.load(out)


def _recipes() -> list[WakeRecipe]:
    cylinders = [WakeRecipe(f"cylinder-re{re}", f"fixed cylinder at Re {re}, 2S drag wake",
                            simulate_cylinder, WakeOptions(reynolds=float(re), cells_per_length=20),
                            minutes=5)
                 for re in (100, 200, 300, 400, 500)]

    # the foil needs 50 cells per chord (at 25 its street smears within 3 chords); frames
    # keep every third lattice cell (0.06 L), every fourth for the long cycles (0.08 L)
    def foil(name: str, description: str, re: float, stride: int, **motion) -> WakeRecipe:
        return WakeRecipe(name, description, simulate_foil,
                          WakeOptions(reynolds=float(re), cells_per_length=50),
                          {"motion": FoilMotion(**motion), "store_stride": stride}, minutes=60)

    pitching = [
        foil(f"foil-re{re}-st{st:g}", f"pitching foil at Re {re}, St {st:g}, {kind}", re, 3,
             frequency=st / 0.2, amplitude=0.2)
        for re, st, kind in ((500, 0.25, "2S balanced wake"), (500, 0.1, "2S drag wake"),
                             (5000, 0.25, "2S thrust wake (the training wake)"),
                             (5000, 0.1, "2P+2S wake"))
    ]
    variants = [
        foil("foil-re1000-intermittent", "foil at Re 1000, St 0.25, burst and coast "
             "(pitching 3 of every 5 periods, duty 0.6)", 1000, 4,
             frequency=1.25, amplitude=0.2, duty=0.6, cycle_periods=5),
        foil("foil-re1000-curved", "foil at Re 1000, St 0.25, on a course that turns "
             "left and right (+-0.5 rad over 8 periods)", 1000, 4,
             frequency=1.25, amplitude=0.2, turn=0.5, cycle_periods=8),
    ]
    fish = [WakeRecipe("fish3d-re2400-st0.42", "undulating 3D fish (carangiform) at Re 2400, "
                       "St 0.42, held in the stream: its wake as a volume for the 3D agent",
                       simulate_fish3d, FISH3D_OPTIONS,
                       {"motion": CarangiformMotion(), "body": FishBody(), "store_stride": 2},
                       minutes=35, dimensions=3)]
    return cylinders + pitching + variants + fish


CATALOGUE: dict[str, WakeRecipe] = {recipe.name: recipe for recipe in _recipes()}


def cache_dir() -> Path:
    """Folder of generated wakes: ``$TRAILTRACK_CACHE`` itself, or ``wakes`` in the user
    cache folder (:func:`core.compiled.cache_root`)."""
    return cache_root() if os.environ.get(CACHE_ENV) else cache_root() / "wakes"


def cached_path(name: str, **overrides) -> Path:
    """Where the cache holds the catalogued wake ``name`` generated with ``overrides``."""
    return cache_dir() / f"{_recipe(name).entry(**overrides)}.npz"


def _recipe(name: str) -> WakeRecipe:
    if name not in CATALOGUE:
        raise WakeFileError(f"unknown wake {name!r}; the catalogue has {', '.join(CATALOGUE)}")
    return CATALOGUE[name]


@contextmanager
def _generation_lock(path: Path) -> Iterator[None]:
    """Hold the lock of the cache entry ``path`` (waiting, with a word, while another process
    holds it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"another process is generating {path.name}; waiting for it "
                  f"(lock: {handle.name})", file=sys.stderr, flush=True)
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def generate_wake(name: str, progress: bool = True, processes: int = 1, **overrides) -> Path:
    """Generate the catalogued wake ``name`` with ``overrides`` into its cache entry (unless
    it is there already, or another process is making it: then wait for that one), on
    ``processes`` MPI processes, and return the entry's path. The file is written atomically
    when the simulation ends."""
    path = cached_path(name, **overrides)
    with _generation_lock(path):
        if not path.exists():
            CATALOGUE[name].generate(progress=progress, processes=processes,
                                     **overrides).save(path)
    return path


def not_generated_message(name: str, **overrides) -> str:
    """What to run to generate the catalogued wake ``name`` (with ``overrides``), and how long
    it takes."""
    recipe = _recipe(name)
    minutes = recipe.minutes * (XLB_SLOWER if overrides.get("solver") == "xlb" else 1)
    return (f"the wake {recipe.entry(**overrides)} is not generated yet: run "
            f"`{recipe.command(**overrides)}` (about {minutes} min of CFD on one core; "
            f"it is cached in {cache_dir()})")


def solver_variant(name: str) -> tuple[str, dict[str, str]] | None:
    """A catalogued recipe on another solver, named as its cache entry is
    (``cylinder-re200--solver-xlb``): the recipe's name and its overrides; None for any other
    name."""
    recipe, marker, solver = name.partition("--solver-")
    if marker and recipe in CATALOGUE and solver in SOLVERS and solver != "pylbm":
        return recipe, {"solver": solver}
    return None


def open_volume_wake(name: str, progress: bool = True, generate: bool = True) -> GriddedVolume:
    """The catalogued 3D wake ``name`` from the cache, else generated into it (or with
    ``generate=False`` a :class:`WakeNotGeneratedError` that says how)."""
    if _recipe(name).dimensions != 3:
        raise WakeFileError(f"{name} is a 2D wake; the 3D agent swims in a volume: "
                            f"{', '.join(n for n, r in CATALOGUE.items() if r.dimensions == 3)}")
    path = cached_path(name)
    if not path.exists():
        if not generate:
            raise WakeNotGeneratedError(not_generated_message(name))
        path = generate_wake(name, progress=progress)
    return GriddedVolume.load(path)


def open_wake(name_or_path: str | Path, progress: bool = True,
              generate: bool = True) -> GriddedWake:
    """The wake a name stands for: ``default``, a catalogue name (from the cache, else the
    shipped copy, else generated into the cache, or with ``generate=False`` a
    :class:`WakeNotGeneratedError` that says how), a recipe on the second solver
    (:func:`solver_variant`, from the cache or generated) or a wake file (``.npz``)."""
    name = str(name_or_path)
    if name in CATALOGUE and CATALOGUE[name].dimensions == 3:
        raise WakeFileError(f"{name} is a 3D wake (a volume): the 3D agent swims in it "
                            f"(trailtrack evaluate3d --field {name})")
    if name in CATALOGUE and cached_path(name).exists():
        return GriddedWake.load(cached_path(name))
    if name in SHIPPED:
        return GriddedWake.load(SHIPPED[name])
    variant = solver_variant(name)
    if name in CATALOGUE or variant:
        recipe, overrides = variant or (name, {})
        path = cached_path(recipe, **overrides)
        if not path.exists():
            if not generate:
                raise WakeNotGeneratedError(not_generated_message(recipe, **overrides))
            path = generate_wake(recipe, progress=progress, **overrides)
        return GriddedWake.load(path)
    path = Path(name)
    if path.suffix == ".npz" or path.exists():
        return GriddedWake.load(path)
    raise WakeFileError(f"unknown wake {name!r}; choose default, one of "
                        f"{', '.join(CATALOGUE)} (NAME--solver-xlb: on the second solver), or "
                        "a wake file (.npz)")


def is_available(name: str) -> bool:
    """Whether the wake ``name`` loads without generating it: shipped, or generated already."""
    variant = solver_variant(name)
    if variant:
        return cached_path(variant[0], **variant[1]).exists()
    return name in SHIPPED or (name in CATALOGUE and cached_path(name).exists())


def is_wake_name(name: str) -> bool:
    """Whether ``name`` names a wake (default, catalogue, on the second solver, or a file)."""
    return (name in SHIPPED or name in CATALOGUE or solver_variant(name) is not None
            or name.endswith(".npz") or Path(name).exists())


@dataclass(frozen=True)
class CacheEntry:
    """A generated wake in the cache: its recipe, the command that made it, its size and
    when it was written."""

    path: Path
    name: str
    command: str
    size_bytes: int
    modified: float

    @property
    def age_days(self) -> float:
        return (time.time() - self.modified) / 86400.0


def cache_entries() -> list[CacheEntry]:
    """Every wake in the cache, by entry name (a file that is not a readable wake is
    listed under its file name with the error as its command)."""
    entries = []
    for path in sorted(cache_dir().glob("*.npz")):
        try:
            with np.load(regular_file(path), allow_pickle=False) as data:
                metadata = parse_json(str(data["metadata"]))
            name, command = metadata.get("name", path.stem), metadata.get("command", "")
        except (OSError, ValueError, KeyError, EOFError, AttributeError,
                zipfile.BadZipFile) as error:
            name, command = path.stem, f"unreadable: {error}"
        stat = path.stat()
        entries.append(CacheEntry(path, name, command, stat.st_size, stat.st_mtime))
    return entries


def remove_wake(entry: str) -> Path:
    """Delete the cache entry ``entry`` (a recipe's name, or a non-default entry's name as
    ``wake list`` shows it) and its lock; the shipped copies cannot be removed."""
    held = {e.path.stem: e.path for e in cache_entries()}
    if entry not in held:  # a name only, never a path out of the cache
        raise ParameterError(f"the cache holds no wake {entry!r} (it holds "
                             f"{', '.join(held) or 'nothing'}); `trailtrack wake list` shows "
                             "its entries")
    path = held[entry]
    with _generation_lock(path):
        path.unlink()
    path.with_name(path.name + ".lock").unlink(missing_ok=True)
    return path
