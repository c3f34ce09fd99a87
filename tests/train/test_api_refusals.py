"""The batched training environment refuses actions and switches it cannot take with a one-line
ParameterError naming the environment or the argument, as the Gymnasium adapter refuses them
(:func:`tasks.trail.checked_action`), instead of stepping an agent with a NaN turn rate."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.sensors import make_sensors
from trailtrack.train.batched_env import BatchedTrailEnv
from trailtrack.train.ppo import make_vec_env


def _env():
    env = make_vec_env("traveling_wave", n_envs=3, seed=1, time_limit=5.0)
    env.reset()
    return env


@pytest.mark.parametrize(("actions", "message"), [
    ([0.0, np.nan, 0.5], r"the action of environment 1 is nan; actions must be finite"),
    ([0.0, 0.5, np.inf], r"the action of environment 2 is inf; actions must be finite"),
    ([-np.inf, np.nan, np.nan], r"the action of environment 0 is -inf \(and 2 more\)"),
    ([0.0, 0.5], r"one turn rate per environment, 3 in all \(got shape \(2, 1\)\)"),
])
def test_a_non_finite_action_is_refused_naming_its_environment_and_nothing_moves(actions,
                                                                               message):
    """A NaN once moved its agent nowhere and returned a NaN reward, an infinity was clipped;
    now both are refused as the Gymnasium adapter refuses them, and the next finite step is the
    step an environment that never saw them takes."""
    env, fresh = _env(), _env()
    with pytest.raises(ParameterError, match=message) as error:
        env.step(np.asarray(actions, np.float32).reshape(-1, 1))
    assert "\n" not in str(error.value)
    step = np.array([[0.5], [-0.5], [1.0]], np.float32)
    for got, expected in zip(env.step(step)[:3], fresh.step(step)[:3], strict=True):
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("name", ["normalize_actions", "hold_when_blank"])
def test_the_batched_environment_takes_its_switches_as_bools_only(name):
    field = TravelingWave()
    with pytest.raises(ParameterError, match=rf"{name} must be True or False \(got 'no'\)"):
        BatchedTrailEnv(field, make_sensors(field, "speed"), 2, **{name: "no"})
