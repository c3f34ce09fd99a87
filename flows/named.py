"""Fields by name, as the command line and the task suite spell them: the analytic fields and
the wakes (shipped, catalogued or from a file)."""

from __future__ import annotations

import os
from pathlib import Path

from trailtrack.core.validation import ParameterError, instance
from trailtrack.flows.base import Field
from trailtrack.flows.catalogue import CATALOGUE, is_wake_name, open_volume_wake, open_wake
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.turbulent_plume import TurbulentPlume, plumetracknets_plume
from trailtrack.flows.uniform import UniformFlow
from trailtrack.flows.volume import (
    EXTRUDED_WIDTH,
    EXTRUDED_Z,
    VOLUME_FIELDS,
    GriddedVolume,
    TravelingWave3D,
    VolumeField,
)

ANALYTIC_FIELDS = ("traveling-wave", "laminar-plume", "turbulent-plume",
                   "turbulent-plume-plumetracknets", "uniform")
"""The analytic fields' names."""

SEEDED_FIELDS = ("turbulent-plume", "turbulent-plume-plumetracknets")
"""The fields whose realisation is drawn from a seed (:func:`build_field`'s ``seed``)."""

FIELD_NAMES: tuple[str, ...] = (*ANALYTIC_FIELDS, "default", *CATALOGUE, *VOLUME_FIELDS)
"""Every named field, as :func:`build_field` (and :func:`open_volume`) spell them:
the command line's spelling."""


def suite_spelling(name: str) -> str:
    """A field's name as the task suite spells its task (``traveling_wave``, ``wake`` for the
    shipped default, ``foil_re500_st0_25``)."""
    return "wake" if name == "default" else name.replace("-", "_").replace(".", "_")


_SPELLINGS = {suite_spelling(name): name for name in FIELD_NAMES}


def field_name(name: str) -> str:
    """A field's name in either spelling, the command line's (``traveling-wave``,
    ``cylinder-re200``, ``default``) or the task suite's (``traveling_wave``, ``cylinder_re200``,
    ``wake``), as the library's functions take it; a wake file's path unchanged."""
    if not str(name).strip():
        raise ParameterError("a field must be named (got an empty name): "
                             f"{', '.join(FIELD_NAMES)}, a named wake or a wake file")
    return name if name in FIELD_NAMES else _SPELLINGS.get(name, name)




def build_field(name: str, amplitude: float = 1.0, wavelength: float = 1.0,
                frequency: float = 1.0, seed: int = 0, duration: float = 201.0,
                generate: bool = True) -> Field:
    """The field ``name`` stands for, a name or a wake file's path (``duration``: the turbulent
    plume's simulated time). A catalogued wake not generated yet is generated first (minutes
    to an hour of CFD), or with ``generate=False`` refused in one line naming the command that
    generates it (:class:`flows.catalogue.WakeNotGeneratedError`)."""
    if isinstance(name, os.PathLike):
        name = os.fspath(name)
    instance("field name", name, str, "a string (traveling-wave, laminar-plume, default, a "
             "wake's name, ...) or a wake file's path")
    if name == "traveling-wave":
        return TravelingWave(amplitude=amplitude, wavelength=wavelength, frequency=frequency)
    if name == "laminar-plume":
        return LaminarPlume()
    if name == "turbulent-plume":
        return TurbulentPlume(seed=seed, duration=duration)
    if name == "turbulent-plume-plumetracknets":
        return plumetracknets_plume(seed=seed, duration=duration)
    if name == "uniform":
        return UniformFlow()
    if is_wake_name(name):
        return open_wake(name, generate=generate)
    raise ParameterError(f"unknown field {name!r}; choose one of: {', '.join(ANALYTIC_FIELDS)}, "
                         f"default, {', '.join(CATALOGUE)}, or a wake file (.npz)")


def open_volume(name: str) -> VolumeField:
    """The volume field a name stands for: ``wave3d`` (:class:`flows.volume.TravelingWave3D`),
    ``extruded-default`` (the shipped 2D wake's flow speed extruded across z, see
    :meth:`flows.volume.GriddedVolume.extruded`), a catalogued 3D wake or a volume file
    (``.npz``)."""
    if name == "wave3d":
        return TravelingWave3D()
    if name == "extruded-default":
        return GriddedVolume.extruded(open_wake("default"), EXTRUDED_Z, EXTRUDED_WIDTH)
    if name in CATALOGUE and CATALOGUE[name].dimensions == 3:
        return open_volume_wake(name)
    if name.endswith(".npz") or Path(name).exists():
        return GriddedVolume.load(name)
    wakes = [n for n, recipe in CATALOGUE.items() if recipe.dimensions == 3]
    raise ParameterError(f"unknown 3D flow {name!r}; choose one of: "
                         f"{', '.join((*VOLUME_FIELDS, *wakes))}, or a volume file (.npz)")
