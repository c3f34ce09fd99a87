"""The atomic counter: threads that add to it concurrently lose no addition, and every value it
hands out is handed out once."""

from __future__ import annotations

import numba as nb
import numpy as np

from trailtrack.core.atomic import fetch_add


@nb.njit(parallel=True)
def _take_all(n):
    counter, taken = np.zeros(1, np.int64), np.empty(n, np.int64)
    for i in nb.prange(n):
        taken[i] = fetch_add(counter, 1)
    return counter, taken  # read the count in Python: numba takes np.zeros for unchanged here


def test_concurrent_additions_all_land_and_each_value_is_handed_out_once():
    counter, taken = _take_all(100_000)
    assert counter[0] == 100_000
    assert np.array_equal(np.sort(taken), np.arange(100_000))
