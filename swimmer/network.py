"""A trained actor as compiled code: the readings of a batch of agents to their turn rates, in
single precision as torch computes the network, on all cores.

The network is an MLP with ``tanh`` after every hidden layer (and after the action layer when
its mean action is squashed, the study's actor); its readings are compressed first as it was
trained (``asinh(s / s0)``, or raw). ``tanh`` is a rational approximation accurate to a few
float32 units in the last place (:func:`tanh32`, the one Eigen and XLA use), so that the
agents' layers vectorise; a turn rate differs from torch's by float rounding. The evaluator's
lanes run the same :func:`block_means` on their readings (:func:`policy_params`), so that a
policy decides in the compiled rollout what it decides stepped from Python.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from trailtrack.core.stack import reserve
from trailtrack.core.validation import ParameterError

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


BLOCK = 16
"""Agents computed together (:func:`block_means`): two vectors of float32 per value, which the
evaluator's lanes (16 trials a core) hand over in one call."""
MAX_WIDTH = 256
"""The widest layer :func:`block_means` computes (its scratch lives on the stack)."""
_SCRATCH = MAX_WIDTH * BLOCK
_ONE, _TWO, _THREE = nb.uint64(1), nb.uint64(2), nb.uint64(3)


@nb.njit(cache=True, inline="always")
def compressed(s, scale):
    """A reading as the actor sees it: in float32, ``asinh(s / s0)`` (``scale`` ``s0``; 0: raw),
    as torch is handed the compressed observation."""
    s32 = np.float32(s)
    return np.float32(np.arcsinh(s32 / scale)) if scale > 0.0 else s32


@nb.njit(cache=True, error_model="numpy")
def block_means(inputs, flat, sizes, squash, out):
    """The actor's mean actions of :data:`BLOCK` agents: ``inputs`` ``(sizes[0], BLOCK)``
    float32, the compressed readings (:func:`compressed`), into ``out`` ``(BLOCK,)``; ``flat``,
    ``sizes`` and ``squash`` as :func:`actor_means`. Each layer's products run over the agents
    in vector instructions, four outputs at a time in registers (the weights read at unsigned
    indices, so that no bounds wrap-around is computed); an agent's value does not depend on
    the others'. No fast-math: with it LLVM fuses products and sums differently once the
    function is linked into another, and the rollout's lanes and :func:`actor_means` would
    decide differently."""
    h_at, z_at = reserve(_SCRATCH, np.float32), reserve(_SCRATCH, np.float32)
    h, z = nb.carray(h_at, (MAX_WIDTH, BLOCK)), nb.carray(z_at, (MAX_WIDTH, BLOCK))
    h_flat, z_flat = nb.carray(h_at, (_SCRATCH,)), nb.carray(z_at, (_SCRATCH,))
    a0 = nb.carray(reserve(BLOCK, np.float32), (BLOCK,))
    a1 = nb.carray(reserve(BLOCK, np.float32), (BLOCK,))
    a2 = nb.carray(reserve(BLOCK, np.float32), (BLOCK,))
    a3 = nb.carray(reserve(BLOCK, np.float32), (BLOCK,))
    for i in range(sizes[0]):
        for j in range(BLOCK):
            h[i, j] = inputs[i, j]
    depth, at = sizes.shape[0] - 1, 0
    for layer in range(depth):
        fan_in, fan_out = sizes[layer], sizes[layer + 1]
        bias = at + fan_in * fan_out
        squashed = layer < depth - 1 or squash
        o = 0
        while o + 4 <= fan_out:
            for j in range(BLOCK):
                a0[j], a1[j] = flat[bias + o], flat[bias + o + 1]
                a2[j], a3[j] = flat[bias + o + 2], flat[bias + o + 3]
            for i in range(fan_in):
                r = nb.uint64(at + i * fan_out + o)
                w0, w1, w2, w3 = flat[r], flat[r + _ONE], flat[r + _TWO], flat[r + _THREE]
                for j in range(BLOCK):
                    x = h[i, j]
                    a0[j] += x * w0
                    a1[j] += x * w1
                    a2[j] += x * w2
                    a3[j] += x * w3
            if squashed:  # four outputs' activations together: chains that overlap
                for j in range(BLOCK):
                    z[o, j], z[o + 1, j] = tanh32(a0[j]), tanh32(a1[j])
                    z[o + 2, j], z[o + 3, j] = tanh32(a2[j]), tanh32(a3[j])
            else:
                for j in range(BLOCK):
                    z[o, j], z[o + 1, j], z[o + 2, j], z[o + 3, j] = a0[j], a1[j], a2[j], a3[j]
            o += 4
        while o < fan_out:  # an output alone: four partial sums over the inputs, then theirs
            for j in range(BLOCK):
                a0[j], a1[j], a2[j], a3[j] = flat[bias + o], 0.0, 0.0, 0.0
            i = 0
            while i + 4 <= fan_in:
                r = nb.uint64(at + i * fan_out + o)
                step = nb.uint64(fan_out)
                w0, w1 = flat[r], flat[r + step]
                w2, w3 = flat[r + _TWO * step], flat[r + _THREE * step]
                for j in range(BLOCK):
                    a0[j] += h[i, j] * w0
                    a1[j] += h[i + 1, j] * w1
                    a2[j] += h[i + 2, j] * w2
                    a3[j] += h[i + 3, j] * w3
                i += 4
            while i < fan_in:
                w0 = flat[nb.uint64(at + i * fan_out + o)]
                for j in range(BLOCK):
                    a0[j] += h[i, j] * w0
                i += 1
            for j in range(BLOCK):
                total = (a0[j] + a1[j]) + (a2[j] + a3[j])
                z[o, j] = tanh32(total) if squashed else total
            o += 1
        for k in range(fan_out * BLOCK):
            h_flat[k] = z_flat[k]
        at = bias + fan_out
    for j in range(BLOCK):
        out[j] = h[0, j]


_BLOCKS = 64
"""Blocks of agents one iteration of :func:`actor_means`' parallel loop takes."""


@nb.njit(cache=True, parallel=True, error_model="numpy")
def actor_means(readings, flat, sizes, scale, squash):
    """The actor's mean action of each agent's ``readings`` ``(N, sizes[0])``: the layers'
    weights ``flat`` (float32; per layer the ``(in, out)`` weight row by row, then the bias),
    ``sizes`` the layers' widths (the last 1, none over :data:`MAX_WIDTH`), ``scale`` the
    readings' ``s0`` (0: raw), with ``squash`` a ``tanh`` after the action layer. Returns
    float32 ``(N,)``, each agent's value :func:`block_means` gives it."""
    n, n_in = readings.shape
    if sizes.max() > MAX_WIDTH or n_in != sizes[0]:
        raise ValueError("actor_means takes readings of sizes[0] values and layers of at most "
                         "MAX_WIDTH")
    out = np.empty(n, np.float32)
    span = _BLOCKS * BLOCK
    for share in nb.prange((n + span - 1) // span):
        inputs = np.zeros((n_in, BLOCK), np.float32)
        means = np.empty(BLOCK, np.float32)
        for lo in range(share * span, min(n, (share + 1) * span), BLOCK):
            m = min(BLOCK, n - lo)
            for i in range(n_in):
                for j in range(m):
                    inputs[i, j] = compressed(readings[lo + j, i], scale)
            block_means(inputs, flat, sizes, squash, means)
            out[lo:lo + m] = means[:m]
    return out


def pack(layers: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``(flat, sizes)`` of :func:`actor_means` from the layers ``(weight (in, out), bias)``."""
    sizes = np.array([layers[0][0].shape[0]] + [w.shape[1] for w, _ in layers], np.int64)
    flat = np.concatenate([part for w, b in layers for part in (np.ravel(w), np.ravel(b))])
    return flat.astype(np.float32), sizes


MAX_INPUTS = 8
"""The most readings a compiled actor takes (the evaluator's lanes hold this many)."""
HOLD = 1
"""Where :func:`policy_params` holds whether a swimmer reading zeros everywhere does not turn
(0 or 1), which the evaluator sets from its protocol."""
_HEADER = 5


def compilable(sizes: np.ndarray) -> bool:
    """Whether :func:`block_means` computes the network of layer widths ``sizes``: one action,
    at most :data:`MAX_INPUTS` readings, no layer wider than :data:`MAX_WIDTH`."""
    return sizes[-1] == 1 and sizes[0] <= MAX_INPUTS and int(sizes.max()) <= MAX_WIDTH


def policy_params(omega: float, flat: np.ndarray, sizes: np.ndarray, scale: float,
                  squash: bool) -> np.ndarray:
    """The compiled form's parameters (code :data:`swimmer.controllers.POLICY`) of the actor
    ``(flat, sizes)`` of :func:`pack` turning at ``omega`` times its mean action clipped to
    [-1, 1]: ``(omega, hold, scale, squash, depth, sizes..., flat...)`` in float64, which holds
    every float32 weight exactly (:func:`policy_parts` reads them back)."""
    if not compilable(sizes):
        raise ParameterError(f"a compiled actor takes at most {MAX_INPUTS} readings, layers of "
                             f"at most {MAX_WIDTH} and one action (got widths {sizes.tolist()})")
    header = [float(omega), 0.0, float(scale), float(squash), float(sizes.size - 1)]
    return np.concatenate([header, sizes.astype(np.float64), flat.astype(np.float64)])


@nb.njit(cache=True)
def policy_parts(params):
    """``(omega, hold, scale, squash, sizes, flat)`` of a compiled actor's ``params``
    (:func:`policy_params`)."""
    layers = int(params[4])
    sizes = params[_HEADER:_HEADER + layers + 1].astype(np.int64)
    flat = params[_HEADER + layers + 1:].astype(np.float32)
    return params[0], params[HOLD] != 0.0, params[2], params[3] != 0.0, sizes, flat
