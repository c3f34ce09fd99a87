"""Boundaries of the lattice box and the sponge layers inside them.

The stored box is surrounded by sponge layers (inflow, outflow and both sides) in which the
D2Q9 distributions are blended toward the free-stream equilibrium (``rho = 1``, ``u = U``) at
a rate that rises quadratically from 0 at the stored box to its maximum at the lattice edge.
They damp the wake before it reaches the outflow and, above all, the acoustic modes of the box
that the oscillating lift and drag would otherwise ring up (the swimmers act on the sign of
tiny far-field gradients). Beyond the sponges: a velocity inflow (Bouzidi-Firdaouss-Lallemand,
BFL, bounce-back at ``U``), walls moving at ``U`` on both sides (periodic sides slosh under the
oscillating lift) and a Neumann outflow. The scalar has ``c = 0`` at the inflow, zero flux at
walls and bodies and a Neumann outflow.

pylbm's BFL conditions copy all the distributions every step; the subclasses here skip
the copy, with bit-identical results (the share of the step it took: docs/notes/cfd.md).

The lattice runs in the mirrored frame ``x_lattice = -x`` (see :mod:`flows.cfd.lattice`), with
the inflow on its left: labels 0 (inflow), 1 (outflow), 2 (bodies), 3 (sides).
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

__all__ = ["BOX_LABELS", "boundary_conditions", "relax_toward", "sponge_layers"]

BOX_LABELS = [0, 1, 3, 3]
"""pylbm's labels of the lattice box's edges (left, right, bottom, top, mirrored frame)."""


@nb.njit(cache=True)
def relax_toward(f, ii, jj, rate, feq, nq):
    """``f[i, j, :nq] += rate * (feq - f[i, j, :nq])`` at the listed cells."""
    for n in range(ii.size):
        i, j, r = ii[n], jj[n], rate[n]
        for k in range(nq):
            f[i, j, k] += r * (feq[k] - f[i, j, k])


def _bfl_classes(pylbm):
    """pylbm's Bouzidi-Firdaouss-Lallemand bounce-back and anti-bounce-back: named
    ``BFLBounceBack`` and ``BFLAntiBounceBack`` since pylbm 0.12 (the old ``Bouzidi*`` names
    are deprecated there), ``BouzidiBounceBack`` and ``BouzidiAntiBounceBack`` before."""
    bc = pylbm.bc
    if hasattr(bc, "BFLBounceBack"):
        return bc.BFLBounceBack, bc.BFLAntiBounceBack
    return bc.BouzidiBounceBack, bc.BouzidiAntiBounceBack


_NO_COPY = None


def _no_copy_classes(pylbm):
    """The BFL conditions without pylbm's full copy of the distributions (``fcopy``) each step:
    a condition writes only at solid or halo points and reads only at fluid points one or two
    links away from them, which it never writes, so the copy changes nothing here (checked bit
    for bit: tests/flows/test_lbm.py). Every other argument of the generated function is
    pylbm's own (the anti-bounce-back's ``sign`` since 0.12 among them).

    They also tell pylbm (0.12) that no link reads the node beyond the fluid node: pylbm checks
    whether that node is fluid with a halo exchange that only the processes holding such links
    make, so under MPI the others never join it and the job hangs (docs/notes/cfd.md). No link
    here needs the check: the box's walls lie half a link out, and a cylinder spans cells
    enough that the next node of its links is fluid."""
    global _NO_COPY
    if _NO_COPY is None:

        def without_copy(base):
            def _get_args(self, ff):
                args = pylbm.bc.BoundaryMethod._get_args(self, ff)
                args["fcopy"] = ff.array
                return args

            def needs_next_node(cls, distance):
                return np.zeros(np.shape(distance), dtype=bool)

            return type(base.__name__, (base,), {"_get_args": _get_args,
                                                 "needs_next_node": classmethod(needs_next_node)})

        _NO_COPY = tuple(without_copy(base) for base in _bfl_classes(pylbm))
    return _NO_COPY


def boundary_conditions(pylbm, rho, qx, qy, c, copy_bc: bool = False) -> dict[int, Any]:
    """pylbm's ``boundary_conditions`` for the labels of :data:`BOX_LABELS` and the bodies (2),
    in the moments ``rho, qx, qy, c`` (sympy symbols); ``copy_bc`` keeps pylbm's own BFL
    conditions (with their per-step copy)."""
    bounce, anti_bounce = _bfl_classes(pylbm) if copy_bc else _no_copy_classes(pylbm)

    def bc_free(f, m, x, y):
        m[rho] = 1.0
        m[qx] = 1.0
        m[qy] = 0.0
        m[c] = 0.0

    def bc_body(f, m, x, y):
        m[rho] = 1.0
        m[qx] = 0.0
        m[qy] = 0.0
        m[c] = 0.0

    return {
        0: {"method": {0: bounce, 1: anti_bounce}, "value": bc_free},
        1: {"method": {0: pylbm.bc.NeumannX, 1: pylbm.bc.NeumannX}},
        2: {"method": {0: bounce, 1: bounce}, "value": bc_body},
        3: {"method": {0: bounce, 1: bounce}, "value": bc_free},
    }


def sponge_layers(xl: np.ndarray, yl: np.ndarray, box, pad, dx: float, dt: float,
                  sponge_rate: float, halo: int):
    """The sponge's cells (array indices, with ``halo``) and their relaxation rates per step:
    ``sponge_rate dt depth^2``, ``depth`` rising from 0 at the stored ``box`` (the reference frame)
    to 1 at the lattice edge, ``pad`` (inflow, outflow, sides) away; ``xl``, ``yl`` the lattice's
    cell centres (mirrored frame)."""
    xmin, xmax, ymin, ymax = box
    p_in, p_out, p_side = pad
    depth_x = np.maximum.reduce([np.zeros_like(xl), (-xmax - xl) / max(p_in, dx),
                                 (xl + xmin) / max(p_out, dx)])
    depth_y = np.maximum.reduce([np.zeros_like(yl), (ymin - yl) / max(p_side, dx),
                                 (yl - ymax) / max(p_side, dx)])
    depth = np.maximum(depth_x[:, None], depth_y[None, :])
    rate = sponge_rate * dt * np.clip(depth, 0.0, 1.0) ** 2
    ii, jj = np.nonzero(rate > 0)
    return ((ii + halo).astype(np.int64), (jj + halo).astype(np.int64),
            rate[ii, jj].astype(np.float64))
