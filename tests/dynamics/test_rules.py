"""The step's rules that every runner shares: the goal and domain rule for one body, a school
and the arc step, the crossing point, the timing checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.rules import (
    LEFT_DOMAIN,
    RUNNING,
    SUCCESS,
    advance,
    check_timing,
    crossing,
    goal_rule,
    goal_rules,
)
from trailtrack.swimmer.unicycle import arc_chord

GEOMETRY = (0.0, -12.0, 2.0, -3.0, 3.0)  # goal x, then the domain x and y ranges


def _steps(n: int, seed: int = 0):
    """Steps from random points to random points around the goal line and the domain's edges."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-2.0, 0.5, n)
    x = x0 + rng.normal(0.0, 1.5, n)
    y = rng.uniform(-4.0, 4.0, n)
    x[:5] = [0.0, 2.0, -12.0, 2.5, math.nan]  # on the line, on the edges, outside, not a number
    return x0, x, y


def test_one_body_and_a_school_meet_the_same_fate_on_every_step():
    x0, x, y = _steps(2000)
    status, fraction = goal_rules(x0, x, y, *GEOMETRY)
    for i in range(x.size):
        assert (status[i], fraction[i]) == goal_rule(x0[i], x[i], y[i], *GEOMETRY), i
    inside = (x >= -12.0) & (x <= 2.0) & (np.abs(y) <= 3.0)
    np.testing.assert_array_equal(status == LEFT_DOMAIN, ~inside)
    np.testing.assert_array_equal(status == SUCCESS, inside & (x >= 0.0))
    assert {RUNNING, SUCCESS, LEFT_DOMAIN} == set(status.tolist())


def test_a_successful_step_crosses_the_goal_line_within_the_step():
    x0, x, y = _steps(2000, seed=1)
    y0 = y - 0.3
    status, fraction = goal_rules(x0, x, y, *GEOMETRY)
    won = (status == SUCCESS) & (x > x0) & (x0 < 0.0)
    assert won.sum() > 100
    assert ((fraction[won] > 0.0) & (fraction[won] <= 1.0)).all()
    np.testing.assert_allclose(crossing(x0[won], x[won], fraction[won]), 0.0, atol=1e-12)
    y_cross = crossing(y0[won], y[won], fraction[won])
    assert ((y_cross - y0[won]) * (y[won] - y_cross) >= 0.0).all()  # between the step's ends
    # the compiled scalar form gives the array form's numbers
    i = np.flatnonzero(won)[0]
    assert crossing(y0[i], y[i], fraction[i]) == y_cross[0]


@pytest.mark.parametrize("turn_rate", [0.0, 3.0, -1.7])
def test_the_arc_step_ends_with_the_goal_rule_of_its_own_endpoints(turn_rate):
    rng = np.random.default_rng(2)
    dt, speed = 0.4, 2.0
    chord, cos_half, sin_half = arc_chord(turn_rate, speed, dt)
    for _ in range(500):
        x, y, theta = rng.uniform(-2.0, 0.5), rng.uniform(-3.5, 3.5), rng.uniform(-np.pi, np.pi)
        x1, y1, _, _, _, status, fraction = advance(
            x, y, theta, math.cos(theta), math.sin(theta), turn_rate, dt, chord, cos_half,
            sin_half, *GEOMETRY)
        assert (status, fraction) == goal_rule(x, x1, y1, *GEOMETRY)


@pytest.mark.parametrize("dt, time_limit, message", [
    (0.0, 10.0, "decision step dt must be > 0"),
    (1.5, 10.0, "at most one period"),
    (0.05, 0.01, "at least one step"),
    (math.nan, 10.0, "decision step dt must be a finite number"),
    (0.05, math.inf, "time limit must be a finite number"),
])
def test_bad_timing_is_refused_with_what_to_change(dt, time_limit, message):
    with pytest.raises(ParameterError, match=message):
        check_timing(dt, time_limit)
