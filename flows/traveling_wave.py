"""The 1D traveling wave of the stability analysis (docs/science.md sections 2 and 6), embedded in
2D."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from trailtrack.core.trig import sincos
from trailtrack.core.validation import ParameterError, positive
from trailtrack.flows.base import EMPTY_DATA, QUANTITIES, Bounds, Field, FieldKernel, no_velocity


@nb.njit(cache=True, error_model="numpy", inline="always")
def _sample(params, data, x, y, t, q):
    # sincos, not math's: loops over agents that sample the wave then vectorise
    amplitude, k, phase_speed = params[0], params[1], params[2]
    sine, cosine = sincos(k * (x + phase_speed * t))
    return amplitude * cosine, -amplitude * k * sine, 0.0


MIN_WAVELENGTH = 1e-3
"""The shortest wavelength taken, in L: a thousandth of the body (the protocol's is 1 L)."""


class TravelingWave(Field):
    """``g = A cos(2 pi (x + lambda f t) / lambda)``, uniform in y, moving toward -x.

    The wave travels at speed ``lambda f``; every quantity name maps to the same signal ``g``.
    It has no body: its virtual source (trailing edge) sits at ``source`` (x = 0 by default) and
    its domain is the reference CFD box around it, so the evaluation protocol applies unchanged.
    """

    name = "traveling-wave"
    quantities = QUANTITIES

    def __init__(
        self,
        amplitude: float = 1.0,
        wavelength: float = 1.0,
        frequency: float = 1.0,
        source: tuple[float, float] = (0.0, 0.0),
        bounds: Bounds | None = None,
    ) -> None:
        self.amplitude = positive("amplitude A", amplitude)
        self._wavelength = positive("wavelength lambda", wavelength)
        self.frequency = positive("frequency f", frequency)
        # amplitude, wavenumber 2 pi / lambda, phase speed lambda f
        params = np.array([self.amplitude, 2.0 * math.pi / self._wavelength,
                           self._wavelength * self.frequency])
        super().__init__(FieldKernel(_sample, no_velocity, params, EMPTY_DATA), source, bounds)
        extent = self.bounds.xmax - self.bounds.xmin
        if not MIN_WAVELENGTH <= wavelength <= extent:
            raise ParameterError(f"wavelength lambda must lie in [{MIN_WAVELENGTH:g}, "
                                 f"{extent:g}] L, from a thousandth of the body to the "
                                 f"domain's length (got {wavelength:g})")

    @property
    def wavelength(self) -> float:
        return self._wavelength

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    @property
    def repeat_time(self) -> float:
        return self.period

    def parameters(self) -> dict:
        return {"amplitude": self.amplitude, "wavelength": self._wavelength,
                "frequency": self.frequency}
