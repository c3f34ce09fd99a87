"""Fields by name, as the command line and the task suite spell them: the analytic fields and
the wakes (shipped, catalogued or from a file)."""

from __future__ import annotations

from trailtrack.core.validation import ParameterError
from trailtrack.flows.base import Field
from trailtrack.flows.catalogue import CATALOGUE, is_wake_name, open_wake
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.turbulent_plume import TurbulentPlume
from trailtrack.flows.uniform import UniformFlow

ANALYTIC_FLOWS = ("traveling-wave", "laminar-plume", "turbulent-plume", "uniform")


def build_field(name: str, amplitude: float = 1.0, wavelength: float = 1.0,
                frequency: float = 1.0, seed: int = 0, duration: float = 201.0) -> Field:
    """The field ``name`` stands for (``duration``: the turbulent plume's simulated time)."""
    if name == "traveling-wave":
        return TravelingWave(amplitude=amplitude, wavelength=wavelength, frequency=frequency)
    if name == "laminar-plume":
        return LaminarPlume()
    if name == "turbulent-plume":
        return TurbulentPlume(seed=seed, duration=duration)
    if name == "uniform":
        return UniformFlow()
    if is_wake_name(name):
        return open_wake(name)
    raise ParameterError(f"unknown flow {name!r}; choose one of: {', '.join(ANALYTIC_FLOWS)}, "
                         f"default, {', '.join(CATALOGUE)}, or a wake file (.npz)")
