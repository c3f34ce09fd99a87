"""Hostile input to the suite and the Gymnasium adapter gets a one-line ParameterError that names
the argument and what it takes, raised where the argument is given: at load or make, before
any episode (never a MemoryError, a numpy casting error or a failure at reset)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import trailtrack  # noqa: F401  (registers the Gymnasium ids)
from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.protocol import Trials, protocol_trials
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.tasks import suite
from trailtrack.tasks.gym import make_gym

WAVE_ID = "trailtrack/Unicycle-TravelingWave-v0"
NO_TRIALS = Trials(*(np.empty(0) for _ in range(4)), np.empty(0, np.int64))


def _refused(message, *args, **kwargs) -> str:
    """The one-line message ``suite.load(*args, **kwargs)`` refuses with."""
    with pytest.raises(ParameterError, match=message) as error:
        suite.load(*args, **kwargs)
    assert "\n" not in str(error.value)
    return str(error.value)


def test_parameter_errors_are_value_errors():
    assert issubclass(ParameterError, ValueError)


@pytest.mark.parametrize("domain", ["unicycle", "fish"])
@pytest.mark.parametrize("delay", [1e9, 200.05])  # time units; the trial lasts 200 of them
def test_a_sensor_delay_longer_than_the_trial_is_refused_at_load_as_the_cli_refuses_it(domain,
                                                                                     delay):
    """Once a 298 GiB MemoryError: the delay line would hold a reading of every step."""
    _refused(r"sensor delay tau \(.*\) must be at most the time limit \(200, in time units\)",
             domain, "traveling_wave", task_kwargs={"delay": delay})


def test_a_delay_as_long_as_the_trial_still_loads():
    env = suite.load("unicycle", "traveling_wave", task_kwargs={"delay": 3.0, "time_limit": 3.0})
    assert env.reset().observation["sensors"].tolist() == [0.0, 0.0]  # nothing read yet


@pytest.mark.parametrize("domain", ["unicycle", "fish"])
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"offsets": (1e308, 0)}, r"sensor offset l \(1e\+308 L\) must be within the field's length"),
    ({"offsets": (float("nan"), 0.0)}, r"sensor offset must be a finite number \(got nan\)"),
    ({"offsets": "abc"}, r"sensor offsets must be a sequence of numbers.*\(got str\)"),
    ({"offsets": 0.25}, r"sensor offsets must be a sequence of numbers.*\(got float\)"),
    ({"offsets": (0.25, "tail")}, "sensor offset must be a number"),
    ({"starts": "abc"}, r"starts must be None or a dynamics.protocol.Trials.*\(got str\)"),
    ({"starts": [(0.0, 0.0, 0.0, 0.0, 0)]}, r"starts must be None or a .*\(got list\)"),
    ({"starts": NO_TRIALS}, "starts holds no trials"),
])
def test_offsets_and_starts_a_task_cannot_use_are_refused_at_load_not_at_reset(domain, kwargs,
                                                                               message):
    _refused(message, domain, "traveling_wave", task_kwargs=kwargs)


@pytest.mark.parametrize("random", ["abc", -1, 2**32, 1.5, True, np.random.default_rng(0)])
def test_random_is_refused_unless_it_is_what_dm_control_takes(random):
    message = _refused("random must be None, a numpy.random.RandomState or a whole-number seed "
                       "from 0 to 2", "unicycle", "traveling_wave",
                       task_kwargs={"random": random})
    assert message.endswith(")")  # one line, the value shown at the end


@pytest.mark.parametrize("random", [None, 2**32 - 1, np.int64(7), np.random.RandomState(7)])
def test_random_takes_a_seed_a_random_state_or_none(random):
    env = suite.load("unicycle", "traveling_wave", task_kwargs={"random": random})
    assert np.isfinite(env.reset().observation["sensors"]).all()


def test_fixed_starts_are_taken_in_turn():
    field = TravelingWave()
    starts = protocol_trials(field).take(np.array([0, 1]))
    env = suite.load("unicycle", "traveling_wave", task_kwargs={"starts": starts})
    for i in (0, 1, 0):
        env.reset()
        assert env.physics.pose()[:2] == pytest.approx((starts.x[i], starts.y[i]))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"task_kwargs": "x"}, r"task_kwargs must be a dict of keyword options or None \(got str\)"),
    ({"task_kwargs": [("delay", 0.1)]}, r"task_kwargs must be a dict .*\(got list\)"),
    ({"environment_kwargs": "x"}, r"environment_kwargs must be a dict .*\(got str\)"),
    ({"task_kwargs": {"generate": "no"}}, r"generate must be True or False \(got 'no'\)"),
])
def test_option_dicts_and_switches_of_the_wrong_kind_are_refused_at_load(kwargs, message):
    _refused(message, "unicycle", "traveling_wave", **kwargs)


@pytest.mark.parametrize("seed", [2**70, 2**31 - 1, 2**32, -1, 1.5])
def test_a_reset_seed_the_noise_keys_cannot_hold_is_refused_with_the_range(seed):
    """numpy's RandomState takes seeds below 2^32, and an episode's noise key, (seed + 1) 2^32
    plus the episode, must fit a signed 64-bit integer: seeds from 0 to 2^31 - 2."""
    env = make_gym("unicycle", "traveling_wave", time_limit=3.0)
    with pytest.raises(ParameterError, match=r"seed must be a whole number from 0 to 2147483646"):
        env.reset(seed=seed)


def test_the_largest_reset_seed_replays_its_episode():
    env = make_gym("unicycle", "traveling_wave", time_limit=3.0, noise=0.1)
    runs = []
    for _ in range(2):
        observation, _ = env.reset(seed=2**31 - 2)
        runs.append([observation, *(env.step(np.full(1, 0.5, np.float32))[0]
                                    for _ in range(5))])
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("value", ["no", "False", 1, None])
def test_normalize_actions_takes_a_bool_only_through_gymnasium_make(value):
    """``"no"`` was taken as true, so actions were scaled to a range the caller did not ask."""
    with pytest.raises(ParameterError, match=r"normalize_actions must be True or False"):
        gymnasium.make(WAVE_ID, normalize_actions=value)


@pytest.mark.parametrize(("normalize", "high"), [(True, 1.0), (np.bool_(False), 3.0)])
def test_normalize_actions_chooses_the_action_bounds(normalize, high):
    env = gymnasium.make(WAVE_ID, normalize_actions=normalize)
    assert env.action_space.high.tolist() == [high]  # the turn rate Omega = 3 U/L unscaled
