"""A trained actor as compiled code: the readings of a batch of agents to their turn rates, in
single precision as torch computes the network, on all cores.

The network is an MLP with ``tanh`` after every hidden layer (and after the action layer when
its mean action is squashed, the study's actor); its readings are compressed first as it was
trained (``asinh(s / s0)``, or raw). ``tanh`` is a rational approximation accurate to a few
float32 units in the last place (:func:`tanh32`, the one Eigen and XLA use), so that the
agents' layers vectorise; a turn rate differs from torch's by float rounding.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_CLAMP = np.float32(7.90531110763549805)
_TINY = np.float32(0.0004)
_ALPHA = tuple(np.float32(a) for a in (
    4.89352455891786e-03, 6.37261928875436e-04, 1.48572235717979e-05, 5.12229709037114e-08,
    -8.60467152213735e-11, 2.00018790482477e-13, -2.76076847742355e-16))
_BETA = tuple(np.float32(b) for b in (
    4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06))


@nb.njit(cache=True, inline="always", error_model="numpy")
def tanh32(x):
    """``tanh`` of a float32 as a 13/6 rational function of ``x`` clamped to +-7.9 (where
    float32's tanh is 1): a few units in the last place from the exact value."""
    a1, a3, a5, a7, a9, a11, a13 = _ALPHA
    b0, b2, b4, b6 = _BETA
    c = min(max(x, -_CLAMP), _CLAMP)
    x2 = c * c
    p = ((((((a13 * x2 + a11) * x2 + a9) * x2 + a7) * x2 + a5) * x2 + a3) * x2 + a1) * c
    q = ((b6 * x2 + b4) * x2 + b2) * x2 + b0
    return x if abs(x) < _TINY else p / q


BLOCK = 64
"""Agents computed together: each layer's products run over them in vector instructions."""


@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath=True)
def actor_means(readings, flat, sizes, scale, squash):
    """The actor's mean action of each agent's ``readings`` ``(N, sizes[0])``: the layers'
    weights ``flat`` (float32; per layer the ``(in, out)`` weight row by row, then the bias),
    ``sizes`` the layers' widths (the last 1), ``scale`` the readings' ``s0`` (0: raw), with
    ``squash`` a ``tanh`` after the action layer. Returns float32 ``(N,)``; an agent's value
    does not depend on the others."""
    n, depth = readings.shape[0], sizes.shape[0] - 1
    width = 0
    for k in range(sizes.shape[0]):
        width = max(width, sizes[k])
    out = np.empty(n, np.float32)
    for block in nb.prange((n + BLOCK - 1) // BLOCK):
        lo = block * BLOCK
        m = min(BLOCK, n - lo)
        h = np.zeros((width, BLOCK), np.float32)
        z = np.zeros((width, BLOCK), np.float32)
        acc = np.empty(BLOCK, np.float32)
        for i in range(sizes[0]):
            for j in range(m):
                s = readings[lo + j, i]
                h[i, j] = np.float32(np.arcsinh(s / scale)) if scale > 0.0 else np.float32(s)
        at = 0
        for layer in range(depth):
            fan_in, fan_out = sizes[layer], sizes[layer + 1]
            bias = at + fan_in * fan_out
            for o in range(fan_out):
                b = flat[bias + o]
                for j in range(BLOCK):
                    acc[j] = b
                for i in range(fan_in):
                    w = flat[at + i * fan_out + o]
                    for j in range(BLOCK):
                        acc[j] += h[i, j] * w
                for j in range(BLOCK):
                    z[o, j] = acc[j]
            if layer < depth - 1 or squash:
                for o in range(fan_out):
                    for j in range(BLOCK):
                        h[o, j] = tanh32(z[o, j])
            else:
                for o in range(fan_out):
                    for j in range(BLOCK):
                        h[o, j] = z[o, j]
            at = bias + fan_out
        for j in range(m):
            out[lo + j] = h[0, j]
    return out


def pack(layers: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``(flat, sizes)`` of :func:`actor_means` from the layers ``(weight (in, out), bias)``."""
    sizes = np.array([layers[0][0].shape[0]] + [w.shape[1] for w, _ in layers], np.int64)
    flat = np.concatenate([part for w, b in layers for part in (np.ravel(w), np.ravel(b))])
    return flat.astype(np.float32), sizes
