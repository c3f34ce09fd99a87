"""A volume field's quantities at many points: the template of the sampler that
:func:`flows.volume.volume_sampler` binds to each volume field
(:func:`core.compiled.bound_module`; here bound to the 3D traveling wave's ``sample``)."""

import numba as nb
import numpy as np

from trailtrack.flows.volume import _wave_sample as sample


@nb.njit(inline="always")
def _sample_into(params, data, x, y, z, t, q, i, value, gradient):
    g, gx, gy, gz = sample(params, data, x[i], y[i], z[i], t[i], q)
    value[i] = g
    gradient[i, 0] = gx
    gradient[i, 1] = gy
    gradient[i, 2] = gz


@nb.njit(cache=True, parallel=True)
def sample_points(params, data, x, y, z, t, q):
    """Value and gradient of quantity ``q`` at the points ``(x, y, z)`` at times ``t``."""
    value, gradient = np.empty(x.size), np.empty((x.size, 3))
    for i in nb.prange(x.size):
        _sample_into(params, data, x, y, z, t, q, i, value, gradient)
    return value, gradient


@nb.njit(cache=True)
def sample_points_serial(params, data, x, y, z, t, q):
    """:func:`sample_points` on one core."""
    value, gradient = np.empty(x.size), np.empty((x.size, 3))
    for i in range(x.size):
        _sample_into(params, data, x, y, z, t, q, i, value, gradient)
    return value, gradient
