"""The steady laminar odor plume: a point source in a uniform stream (docs/science.md section 2).

``c(x, y) = R / (2 pi D) exp(-U dx / (2 D)) K0(U r / (2 D))`` with ``dx = x - x*`` and
``r = |x - x*|``, the flow running toward -x. Far downstream ``exp(-U dx / 2D)`` overflows while
``K0`` underflows; writing ``K0(z) = k0e(z) exp(-z)`` (the exponentially scaled Bessel
functions, :mod:`flows.bessel`) combines them into ``exp(-U (dx + r) / 2D)``, whose exponent
is never positive.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from trailtrack.core.validation import positive
from trailtrack.flows.base import EMPTY_DATA, Bounds, ConvectiveField, FieldKernel, no_velocity
from trailtrack.flows.bessel import scaled_k0_k1

_MIN_RADIUS = 1e-12
"""Distance below which the source's logarithmic singularity is clamped."""


@nb.njit(cache=True, inline="always")
def _sample(params, data, x, y, t, q):
    rate, speed, diffusivity, sx, sy = params[0], params[1], params[2], params[3], params[4]
    k = speed / (2.0 * diffusivity)
    dx = x - sx
    dy = y - sy
    r = max(math.sqrt(dx * dx + dy * dy), _MIN_RADIUS)
    scale = rate / (2.0 * math.pi * diffusivity) * math.exp(-k * (dx + r))
    k0, k1 = scaled_k0_k1(k * r)
    # d/dx [exp(-k dx) K0(k r)] = -k exp(-k dx) (K0 + K1 dx / r); d/dy = -k exp(-k dx) K1 dy / r
    return scale * k0, -k * scale * (k0 + k1 * dx / r), -k * scale * k1 * dy / r


class LaminarPlume(ConvectiveField):
    """Steady odor plume of a point source of rate ``R`` in a stream ``U`` with diffusivity ``D``.

    Only ``odor`` is defined. The field is steady and has no wave, so its length scale is the body
    length L = 1 and its period the convective time L / U.
    """

    name = "laminar-plume"
    quantities = ("odor",)

    def __init__(
        self,
        release_rate: float = 0.25,
        free_stream: float = 1.0,
        diffusivity: float = 0.1,
        source: tuple[float, float] = (0.0, 0.0),
        bounds: Bounds | None = None,
    ) -> None:
        self.release_rate = positive("release rate R", release_rate)
        self.free_stream = positive("free-stream speed U", free_stream)
        self.diffusivity = positive("diffusivity D", diffusivity)
        params = np.array([self.release_rate, self.free_stream, self.diffusivity, *source],
                          dtype=np.float64)
        super().__init__(FieldKernel(_sample, no_velocity, params, EMPTY_DATA), source, bounds)
        self._kernel.params[3:5] = self._source

    @property
    def peclet(self) -> float:
        """Peclet number ``U L / D``."""
        return self.free_stream / self.diffusivity

    @property
    def repeat_time(self) -> float:
        return 0.0  # steady

    def parameters(self) -> dict:
        return {"release_rate": self.release_rate, "free_stream": self.free_stream,
                "diffusivity": self.diffusivity}
