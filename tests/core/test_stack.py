"""Arrays on a compiled function's stack: each holds what was written to it, apart from any
other, for as long as the function runs."""

from __future__ import annotations

import numba as nb
import numpy as np

from trailtrack.core.stack import reserve

N = 64


@nb.njit
def _two_arrays(values):
    first = nb.carray(reserve(N, np.float64), (N,))
    second = nb.carray(reserve(N, np.float64), (N,))
    for i in range(N):
        first[i] = values[i]
        second[i] = -values[i]
    out = np.empty(2 * N)
    out[:N], out[N:] = first, second
    return out


def test_two_stack_arrays_hold_their_own_values():
    values = np.random.default_rng(1).normal(size=N)
    out = _two_arrays(values)
    assert np.array_equal(out[:N], values) and np.array_equal(out[N:], -values)
