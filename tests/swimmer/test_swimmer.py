"""The unicycle's exact arcs, body sensors and their impairments, and the controllers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from trailtrack.core.validation import ParameterError
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.agent import Swimmer, make_swimmer
from trailtrack.swimmer.controllers import Braitenberg, Proportional, TemporalDifference
from trailtrack.swimmer.sensors import Sensor, gaussian, impair, reading_of, sensor_position
from trailtrack.swimmer.unicycle import arc_step, arc_steps, wrap_angle


@pytest.mark.parametrize("turn_rate", [3.0, -1.7, 1e-9, 0.0, 40.0])
def test_arc_matches_a_fine_integration(turn_rate):
    speed, dt = 0.25, 0.3
    x0, y0, theta0 = 0.4, -1.2, 2.5

    def rhs(t, state):
        return [speed * math.cos(state[2]), speed * math.sin(state[2]), turn_rate]

    fine = solve_ivp(rhs, (0, dt), [x0, y0, theta0], rtol=1e-12, atol=1e-13, method="DOP853")
    x, y, theta = arc_step(x0, y0, theta0, turn_rate, speed, dt)
    assert x == pytest.approx(fine.y[0, -1], abs=1e-11)
    assert y == pytest.approx(fine.y[1, -1], abs=1e-11)
    expected = (fine.y[2, -1] + math.pi) % (2 * math.pi) - math.pi
    assert math.cos(theta - expected) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(-50, 50), turn_rate=st.floats(-20, 20), dt=st.floats(0.001, 1.0))
def test_arc_keeps_its_turning_circle_and_wraps_the_heading(theta, turn_rate, dt):
    speed = 0.25
    x, y, new_theta = arc_step(0.0, 0.0, theta, turn_rate, speed, dt)
    assert -math.pi <= new_theta < math.pi
    if abs(turn_rate) > 1e-3:
        radius = speed / turn_rate
        centre = (-radius * math.sin(theta), radius * math.cos(theta))
        assert math.hypot(x - centre[0], y - centre[1]) == pytest.approx(abs(radius), rel=1e-9)


@settings(max_examples=300, deadline=None)
@given(theta=st.floats(-1e308, 1e308))
def test_any_heading_wraps_at_once_to_the_same_direction(theta):
    """A turn rate of 1e12 once looped 1e12 times per step: the wrap takes whole turns off at
    once."""
    wrapped = wrap_angle(theta)
    assert -math.pi <= wrapped < math.pi
    if abs(theta) < 1e6:  # beyond, the heading's own rounding exceeds any tolerance
        assert math.cos(wrapped) == pytest.approx(math.cos(theta), abs=1e-9)
        assert math.sin(wrapped) == pytest.approx(math.sin(theta), abs=1e-9)
    if -3 * math.pi < theta < 3 * math.pi:  # one step's turn: exactly one subtraction
        assert wrapped in (theta, theta - 2 * math.pi, theta + 2 * math.pi)


def test_zero_turn_rate_is_a_straight_line():
    x, y, theta = 1.0, 2.0, 0.3
    for _ in range(100):
        x, y, theta = arc_step(x, y, theta, 0.0, 0.25, 0.05)
    assert theta == 0.3
    assert x == pytest.approx(1.0 + 1.25 * math.cos(0.3), abs=1e-13)
    assert y == pytest.approx(2.0 + 1.25 * math.sin(0.3), abs=1e-13)


def test_batched_arcs_equal_single_arcs():
    rng = np.random.default_rng(0)
    x, y, theta = rng.normal(size=(3, 1000))
    turn = rng.uniform(-3, 3, 1000)
    bx, by, btheta = arc_steps(x, y, theta, turn, 0.25, 0.05)
    for i in range(0, 1000, 97):
        assert (bx[i], by[i], btheta[i]) == arc_step(x[i], y[i], theta[i], turn[i], 0.25, 0.05)


def test_sensor_readings_are_gradients_across_and_along_the_body():
    wave = TravelingWave()
    x, y, theta, t, offset = -2.3, 0.4, 0.7, 0.35, -0.25
    c, s = math.cos(theta), math.sin(theta)
    px, py = sensor_position(x, y, c, s, offset)
    assert (px, py) == pytest.approx((x + offset * c, y + offset * s), abs=1e-15)
    field = wave.sample("speed", np.array([[px, py]]), t)
    value, (gx, gy) = field.value[0], field.gradient[0]
    normal, tangent = np.array([-s, c]), np.array([c, s])
    assert reading_of(value, gx, gy, c, s, 0) == pytest.approx(normal @ (gx, gy), abs=1e-15)
    assert reading_of(value, gx, gy, c, s, 1) == pytest.approx(tangent @ (gx, gy), abs=1e-15)
    assert reading_of(value, gx, gy, c, s, 2) == value


def test_threshold_and_noise():
    assert impair(0.09, 0.1, 0.0, 0, 0, 0, 0) == 0.0
    assert impair(-0.2, 0.1, 0.0, 0, 0, 0, 0) == -0.2
    draws = np.array([impair(1.0, 0.0, 0.3, 7, trial, 5, 0) for trial in range(20000)])
    assert draws.mean() == pytest.approx(1.0, abs=0.01)
    assert draws.std() == pytest.approx(0.3, rel=0.03)
    assert gaussian(7, 3, 5, 0) == gaussian(7, 3, 5, 0)
    assert gaussian(7, 3, 5, 0) != gaussian(8, 3, 5, 0)
    assert gaussian(7, 3, 5, 0) != gaussian(7, 3, 5, 1)


def test_sensor_delay_must_be_whole_steps():
    assert Sensor(delay=0.15).delay_steps(0.05) == 3
    with pytest.raises(ParameterError, match=r"whole number of decision steps.*nearest allowed"):
        Sensor(delay=0.12).delay_steps(0.05)


def test_rules_turn_the_right_way():
    readings = np.array([[0.3], [-2.0], [0.0]])
    np.testing.assert_array_equal(Braitenberg(3.0)(readings), [3.0, -3.0, 0.0])
    np.testing.assert_array_equal(Braitenberg(3.0, excitatory=False)(readings), [-3.0, 3.0, 0.0])
    np.testing.assert_array_equal(Proportional(3.0, gain=4.0)(readings), [1.2, -3.0, 0.0])
    pairs = np.array([[1.0, 0.5], [0.5, 1.0]])
    np.testing.assert_array_equal(TemporalDifference(2.0)(pairs), [2.0, -2.0])
    np.testing.assert_array_equal(TemporalDifference(2.0, inverse=True)(pairs), [-2.0, 2.0])
    with pytest.raises(ParameterError, match=r"shape \(N, 2\)"):
        TemporalDifference(2.0)(readings)


def test_temporal_difference_reads_its_sensor_twice():
    swimmer = make_swimmer("temporal-difference", Sensor("odor", "raw", 0.1, delay=0.05),
                           tau=0.2)
    assert [s.delay for s in swimmer.sensors] == [0.05, pytest.approx(0.25)]
    assert {s.offset for s in swimmer.sensors} == {0.1}


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Braitenberg(0.0), "turn rate Omega must be > 0"),
        (lambda: Braitenberg(-3.0), "turn rate Omega must be > 0"),
        (lambda: make_swimmer("excitatory", Sensor(), speed=-0.25), "swimming speed V must be > 0"),
        (lambda: make_swimmer("excitatory", Sensor(), speed=float("nan")), "swimming speed V"),
        (lambda: make_swimmer("spiral", Sensor()), "unknown strategy 'spiral'"),
        (lambda: Sensor(quantity="salinity"), "unknown sensor quantity 'salinity'"),
        (lambda: Sensor(reading="diagonal"), "unknown sensor reading 'diagonal'"),
        (lambda: Sensor(threshold=-1.0), "threshold s_min must be >= 0"),
        (lambda: Sensor(offset=float("nan")), "sensor offset must be a finite"),
        (lambda: Proportional(3.0, gain=0.0), "gain K must be a finite non-zero"),
        (lambda: Swimmer(Braitenberg(3.0), (Sensor(), Sensor())), "takes 1 sensor readings"),
    ],
)
def test_bad_swimmer_parameters_are_refused(make, message):
    with pytest.raises(ParameterError, match=message):
        make()
