"""Signal fields sampled at many points at once: values and spatial gradients of flow speed,
pressure, vorticity and odor."""

from trailtrack.flows.base import (
    QUANTITIES,
    Bounds,
    Field,
    FieldKernel,
    MissingQuantityError,
    Sample,
    VelocitySample,
)
from trailtrack.flows.gridded import GriddedWake, WakeFileError
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.turbulent_plume import TurbulentPlume
from trailtrack.flows.uniform import UniformFlow
from trailtrack.flows.volume import GriddedVolume, TravelingWave3D, VolumeField, VolumeFileError

__all__ = [
    "QUANTITIES",
    "Bounds",
    "Field",
    "FieldKernel",
    "GriddedVolume",
    "GriddedWake",
    "LaminarPlume",
    "MissingQuantityError",
    "Sample",
    "TravelingWave",
    "TravelingWave3D",
    "TurbulentPlume",
    "UniformFlow",
    "VelocitySample",
    "VolumeField",
    "VolumeFileError",
    "WakeFileError",
]
