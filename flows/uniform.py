"""Uniform flow with no signal: the null case, where a gradient-following swimmer goes straight."""

from __future__ import annotations

import numba as nb
import numpy as np

from trailtrack.core.validation import positive
from trailtrack.flows.base import EMPTY_DATA, QUANTITIES, Bounds, ConvectiveField, FieldKernel


@nb.njit(cache=True, inline="always")
def _sample(params, data, x, y, t, q):
    # speed is the free-stream speed U; pressure, vorticity and odor are zero; no gradients.
    if q == 0:
        return params[0], 0.0, 0.0
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, inline="always")
def _velocity(params, data, x, y, t):
    return -params[0], 0.0, 0.0


class UniformFlow(ConvectiveField):
    """A uniform stream of speed ``U`` toward -x: constant speed, zero pressure, vorticity, odor.

    It has no wave, so its length scale is the body length L = 1 and its period the convective
    time L / U.
    """

    name = "uniform"
    quantities = QUANTITIES
    has_velocity = True

    def __init__(
        self,
        free_stream: float = 1.0,
        source: tuple[float, float] = (0.0, 0.0),
        bounds: Bounds | None = None,
    ) -> None:
        self.free_stream = positive("free-stream speed U", free_stream)
        params = np.array([self.free_stream])
        super().__init__(FieldKernel(_sample, _velocity, params, EMPTY_DATA), source, bounds)

    @property
    def repeat_time(self) -> float:
        return 0.0  # steady

    def parameters(self) -> dict:
        return {"free_stream": self.free_stream}
