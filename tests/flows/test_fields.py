"""Analytic signal fields: exact formulas, exact gradients, symmetry, decay and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import special

from trailtrack.core.validation import ParameterError
from trailtrack.flows.base import MissingQuantityError
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.uniform import UniformFlow


def _central_difference(field, quantity, points, t, h=1e-6):
    grad = np.empty_like(points)
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        up = field.sample(quantity, points + step, t).value
        down = field.sample(quantity, points - step, t).value
        grad[:, axis] = (up - down) / (2 * h)
    return grad


def test_laminar_plume_matches_the_bessel_formula():
    plume = LaminarPlume(release_rate=0.25, free_stream=1.0, diffusivity=0.1, source=(0.5, -0.2))
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-4, 1.5, 500), rng.uniform(-1.5, 1.0, 500)])
    dx, dy = points[:, 0] - 0.5, points[:, 1] + 0.2
    r = np.hypot(dx, dy)
    k = 1.0 / (2 * 0.1)
    expected = 0.25 / (2 * np.pi * 0.1) * np.exp(-k * dx) * special.k0(k * r)
    np.testing.assert_allclose(plume.sample("odor", points, 0.0).value, expected, rtol=1e-12)


def test_laminar_plume_gradient_is_exact():
    plume = LaminarPlume()
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-8, 2, 300), rng.uniform(-2, 2, 300)])
    points = points[np.hypot(points[:, 0], points[:, 1]) > 0.1]
    sample = plume.sample("odor", points, 0.0)
    numeric = _central_difference(plume, "odor", points, 0.0)
    np.testing.assert_allclose(sample.gradient, numeric, rtol=1e-5, atol=1e-9)


def test_laminar_plume_is_stable_far_downstream():
    plume = LaminarPlume()
    points = np.array([[-50.0, 0.0], [-200.0, 0.0], [-200.0, 3.0], [-1000.0, 0.5]])
    sample = plume.sample("odor", points, 0.0)
    assert np.all(np.isfinite(sample.value)) and np.all(sample.value > 0)
    assert np.all(np.isfinite(sample.gradient))
    # Far downstream on the centreline c ~ R / (2 pi D) sqrt(pi / (2 k r)): the decay of a
    # diffusing line source, with k = U / (2 D).
    k = 5.0
    asymptote = 0.25 / (2 * np.pi * 0.1) * np.sqrt(np.pi / (2 * k * 1000.0))
    far = plume.sample("odor", np.array([[-1000.0, 0.0]]), 0.0).value[0]
    assert far == pytest.approx(asymptote, rel=1e-3)


@settings(max_examples=50, deadline=None)
@given(x=st.floats(-20, 5), y=st.floats(0.01, 5))
def test_laminar_plume_is_symmetric_in_y(x, y):
    plume = LaminarPlume()
    sample = plume.sample("odor", np.array([[x, y], [x, -y]]), 0.0)
    assert sample.value[0] == pytest.approx(sample.value[1], rel=1e-14)
    assert sample.gradient[0, 0] == pytest.approx(sample.gradient[1, 0], rel=1e-12)
    assert sample.gradient[0, 1] == pytest.approx(-sample.gradient[1, 1], rel=1e-12)


def test_laminar_plume_decays_downstream_on_its_centreline():
    plume = LaminarPlume()
    x = -np.linspace(0.5, 20, 200)
    sample = plume.sample("odor", np.column_stack([x, np.zeros_like(x)]), 0.0)
    assert np.all(np.diff(sample.value) < 0)
    assert np.all(sample.gradient[:, 0] > 0)  # rising toward the source (+x)


def test_traveling_wave_matches_its_formula_in_every_quantity():
    wave = TravelingWave(amplitude=0.7, wavelength=2.0, frequency=0.5)
    rng = np.random.default_rng(2)
    points = np.column_stack([rng.uniform(-10, 5, 100), rng.uniform(-3, 3, 100)])
    t = rng.uniform(0, 10, 100)
    phase = 2 * np.pi * (points[:, 0] + 2.0 * 0.5 * t) / 2.0
    for quantity in ("speed", "pressure", "vorticity", "odor"):
        sample = wave.sample(quantity, points, t)
        np.testing.assert_allclose(sample.value, 0.7 * np.cos(phase), atol=1e-14)
        np.testing.assert_allclose(sample.gradient[:, 0], -0.7 * np.pi * np.sin(phase),
                                   atol=1e-13)
        np.testing.assert_array_equal(sample.gradient[:, 1], 0.0)
    assert wave.period == 2.0 and wave.wavelength == 2.0 and wave.source == (0.0, 0.0)


def test_traveling_wave_travels_toward_minus_x_at_lambda_f():
    wave = TravelingWave(wavelength=1.5, frequency=2.0)
    points = np.array([[-3.0, 0.0], [-1.0, 2.0]])
    later = points - np.array([1.5 * 2.0 * 0.3, 0.0])
    np.testing.assert_allclose(wave.sample("speed", later, 0.3).value,
                               wave.sample("speed", points, 0.0).value, atol=1e-12)


def test_uniform_flow_has_no_signal():
    flow = UniformFlow(free_stream=1.5)
    points = np.random.default_rng(3).uniform(-5, 5, (50, 2))
    for quantity in ("speed", "pressure", "vorticity", "odor"):
        np.testing.assert_array_equal(flow.sample(quantity, points, 1.0).gradient, 0.0)
    np.testing.assert_array_equal(flow.sample("speed", points, 0.0).value, 1.5)
    velocity, vorticity = flow.velocity(points, 0.0)
    np.testing.assert_array_equal(velocity, np.tile([-1.5, 0.0], (50, 1)))
    np.testing.assert_array_equal(vorticity, 0.0)


def test_a_missing_quantity_is_named():
    with pytest.raises(MissingQuantityError, match=r"LaminarPlume has no 'speed'.*odor"):
        LaminarPlume().sample("speed", np.zeros((1, 2)), 0.0)
    with pytest.raises(ParameterError, match="unknown quantity 'salinity'"):
        TravelingWave().sample("salinity", np.zeros((1, 2)), 0.0)
    with pytest.raises(MissingQuantityError, match="no velocity"):
        TravelingWave().velocity(np.zeros((1, 2)), 0.0)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: TravelingWave(wavelength=-1.0), "wavelength lambda must be > 0"),
        (lambda: TravelingWave(frequency=float("nan")), "frequency f must be a finite"),
        (lambda: LaminarPlume(diffusivity=0.0), "diffusivity D must be > 0"),
        (lambda: UniformFlow(free_stream=-1.0), "free-stream speed U must be > 0"),
        (lambda: TravelingWave(source=(float("nan"), 0.0)), "source x must be a finite"),
    ],
)
def test_bad_field_parameters_are_refused(make, message):
    with pytest.raises(ParameterError, match=message):
        make()


def test_bad_points_and_times_are_refused():
    wave = TravelingWave()
    with pytest.raises(ParameterError, match="N x 2"):
        wave.sample("speed", np.zeros(3), 0.0)
    with pytest.raises(ParameterError, match="points must be finite"):
        wave.sample("speed", np.array([[0.0, np.nan]]), 0.0)
    with pytest.raises(ParameterError, match="t must be finite"):
        wave.sample("speed", np.zeros((2, 2)), np.array([0.0, np.inf]))
    with pytest.raises(ParameterError, match="one time per point"):
        wave.sample("speed", np.zeros((2, 2)), np.zeros(3))
