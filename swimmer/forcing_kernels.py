"""The water's forces on a swimmer's links in one field: the template of the kernels that
:class:`swimmer.fish.FlowForcing` binds to each field's velocity function
(:func:`core.compiled.bound_module`; here the uniform flow's)."""

import numba as nb

from trailtrack.flows.uniform import _velocity as velocity
from trailtrack.swimmer.fish import _add_to_body, _geom_wrench


@nb.njit(cache=True)
def water(params, data, stream, times, xpos, index, out):
    """The water's velocity (the free stream ``stream`` added) at every link geom's centre."""
    for n in range(index.shape[0]):
        g = index[n, 0]
        u, v, _ = velocity(params, data, xpos[g, 0], xpos[g, 1], times[n])
        out[n, 0], out[n, 1] = u + stream, v


@nb.njit(cache=True)
def step(params, data, stream, times, xmat, xpos, cvel, subtree_com, index, coef, xipos, rho,
         mu, xfrc):
    """The water's wrench on every link, into ``xfrc`` (per body)."""
    xfrc[:] = 0.0
    for n in range(index.shape[0]):
        g = index[n, 0]
        u, v, _ = velocity(params, data, xpos[g, 0], xpos[g, 1], times[n])
        t0, t1, t2, f0, f1, f2 = _geom_wrench(n, xmat, xpos, cvel, subtree_com, index, coef,
                                              u + stream, v, 0.0, rho, mu)
        _add_to_body(n, xmat, xpos, xipos, index, t0, t1, t2, f0, f1, f2, xfrc)
