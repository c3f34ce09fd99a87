"""A field's quantities and velocity at many points: the template of the point samplers that
:func:`flows.base.point_samplers` binds to each field (:func:`core.compiled.bound_module`).

The field's functions are imported under the names ``sample`` and ``velocity`` (here the
uniform flow's); each bound copy imports its field's instead, so numba inlines them into the
loops and caches the copy on disk. Each sampler comes on all cores and on one.
"""

import numba as nb
import numpy as np

from trailtrack.flows.uniform import _sample as sample
from trailtrack.flows.uniform import _velocity as velocity


@nb.njit(inline="always")
def _sample_into(params, data, x, y, t, q, i, value, gradient):
    g, gx, gy = sample(params, data, x[i], y[i], t[i], q)
    value[i] = g
    gradient[i, 0] = gx
    gradient[i, 1] = gy


@nb.njit(inline="always")
def _velocity_into(params, data, x, y, t, i, uv, vorticity):
    u, v, w = velocity(params, data, x[i], y[i], t[i])
    uv[i, 0] = u
    uv[i, 1] = v
    vorticity[i] = w


@nb.njit(cache=True, parallel=True)
def sample_points(params, data, x, y, t, q):
    """Value and gradient of quantity ``q`` at the points ``(x, y)`` at times ``t``."""
    value, gradient = np.empty(x.size), np.empty((x.size, 2))
    for i in nb.prange(x.size):
        _sample_into(params, data, x, y, t, q, i, value, gradient)
    return value, gradient


@nb.njit(cache=True)
def sample_points_serial(params, data, x, y, t, q):
    """:func:`sample_points` on one core."""
    value, gradient = np.empty(x.size), np.empty((x.size, 2))
    for i in range(x.size):
        _sample_into(params, data, x, y, t, q, i, value, gradient)
    return value, gradient


@nb.njit(cache=True, parallel=True)
def velocity_points(params, data, x, y, t):
    """Velocity and signed vorticity at the points ``(x, y)`` at times ``t``."""
    uv, vorticity = np.empty((x.size, 2)), np.empty(x.size)
    for i in nb.prange(x.size):
        _velocity_into(params, data, x, y, t, i, uv, vorticity)
    return uv, vorticity


@nb.njit(cache=True)
def velocity_points_serial(params, data, x, y, t):
    """:func:`velocity_points` on one core."""
    uv, vorticity = np.empty((x.size, 2)), np.empty(x.size)
    for i in range(x.size):
        _velocity_into(params, data, x, y, t, i, uv, vorticity)
    return uv, vorticity
