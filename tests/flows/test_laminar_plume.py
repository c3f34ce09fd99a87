"""The laminar plume's Bessel functions, and its concentration against the point source's."""

from __future__ import annotations

import numpy as np
import scipy.special as sp

from trailtrack.flows import LaminarPlume
from trailtrack.flows.bessel import scaled_k0_k1


def test_the_scaled_bessel_functions_match_scipys_to_a_few_ulp_from_1e_12_to_700():
    x = np.concatenate([np.geomspace(1e-12, 2.0, 3000), np.linspace(2.0, 30.0, 2000),
                        np.geomspace(30.0, 700.0, 500)])
    k0, k1 = np.array([scaled_k0_k1(v) for v in x]).T
    assert np.max(np.abs(k0 / sp.k0e(x) - 1.0)) < 1e-14
    assert np.max(np.abs(k1 / sp.k1e(x) - 1.0)) < 1e-14


def test_the_plume_is_the_point_source_solution_and_its_gradient_its_derivative():
    plume = LaminarPlume(release_rate=0.25, free_stream=1.0, diffusivity=0.1)
    points = np.array([[-3.0, 0.2], [-0.5, -0.4], [0.7, 0.1], [-8.0, 1.5]])
    sample = plume.sample("odor", points, 0.0)
    k = 1.0 / (2 * 0.1)
    r = np.hypot(*points.T)
    exact = 0.25 / (2 * np.pi * 0.1) * np.exp(-k * points[:, 0]) * sp.k0(k * r)
    assert np.allclose(sample.value, exact, rtol=1e-13, atol=0)
    h = 1e-6
    for axis in (0, 1):
        step = np.zeros(2)
        step[axis] = h
        central = (plume.sample("odor", points + step, 0.0).value
                   - plume.sample("odor", points - step, 0.0).value) / (2 * h)
        assert np.allclose(sample.gradient[:, axis], central, rtol=1e-6, atol=1e-12)
