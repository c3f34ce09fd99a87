"""The vectorisable sine and cosine against the C library: within 1.2e-16 wherever the
argument reduction is exact, the right quadrant at every multiple of pi/2, NaN for NaN and
infinities."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from trailtrack.core.trig import sincos


@nb.njit
def _many(x):
    s, c = np.empty(x.size), np.empty(x.size)
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])
    return s, c


@pytest.mark.parametrize("scale", [1.0, 10.0, 1e3, 1e6])
def test_sincos_is_within_an_ulp_of_the_c_library(scale):
    x = np.random.default_rng(int(scale)).uniform(-scale, scale, 200_000)
    s, c = _many(x)
    assert np.abs(s - np.sin(x)).max() <= 1.2e-16
    assert np.abs(c - np.cos(x)).max() <= 1.2e-16


def test_the_quadrants_and_the_points_between_them():
    x = np.arange(-40, 41) * (math.pi / 4)
    s, c = _many(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=1e-15)
    assert _many(np.array([0.0]))[0][0] == 0.0 and _many(np.array([0.0]))[1][0] == 1.0


def test_nan_and_infinities_give_nan():
    s, c = _many(np.array([np.nan, np.inf, -np.inf]))
    assert np.isnan(s).all() and np.isnan(c).all()
