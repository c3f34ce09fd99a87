"""Signal fields sampled at many points at once: values and spatial gradients of flow speed,
pressure, vorticity and odor.

``LaminarPlume`` is imported when first named (its Bessel functions come from scipy, a quarter
of a second that a command in another field need not pay).
"""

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


def __getattr__(name: str):
    if name == "LaminarPlume":
        from trailtrack.flows.laminar_plume import LaminarPlume

        return LaminarPlume
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
