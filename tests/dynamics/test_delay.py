"""The one sensor delay line: each reading arrives exactly its lag later, zero before, for
agents whose episodes start at different steps; the RL environment delays as the suite does."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.dynamics.delay import DelayLine
from trailtrack.swimmer.sensors import make_sensors
from trailtrack.tasks import suite
from trailtrack.tasks.gym import make_gym
from trailtrack.train.batched_env import BatchedTrailEnv


def test_each_reading_arrives_exactly_its_lag_later_and_zero_before():
    lags = np.array([0, 1, 4])
    agents, steps = 5, 30
    rng = np.random.default_rng(0)
    readings = rng.normal(size=(steps, agents, lags.size))
    start = np.array([0, 0, 3, 7, 11])  # each agent's episode begins at its own step
    line = DelayLine(lags, agents)
    for k in range(steps):
        active = np.flatnonzero(start <= k)
        got = line.push(readings[k, active], k - start[active], active)
        for row, a in enumerate(active):
            for c, lag in enumerate(lags):
                step = k - start[a]
                expected = readings[k - lag, a, c] if step >= lag else 0.0
                assert got[row, c] == expected, (k, a, c)


def test_a_new_episode_starts_from_zeros_whatever_the_last_one_left():
    line = DelayLine([2], 1)
    for k in range(5):
        line.push([[10.0 + k]], k)
    assert [line.push([[v]], k)[0, 0] for k, v in enumerate((1.0, 2.0, 3.0))] == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("task", ["traveling_wave", "wake"])
def test_the_batched_environment_delays_and_perturbs_as_the_suite_task_does(task):
    """Delayed, noisy sensors: the RL environment's episodes are the Gymnasium adapter's."""
    n, seed, time_limit = 3, 5, 20.0
    field = suite.build_field(suite.FIELDS[task])
    step = 0.05 * field.period
    options = {"offsets": (0.25, -0.25), "noise": 0.002, "delay": 3 * step}
    sensors = make_sensors(field, "speed", **options)
    batched = BatchedTrailEnv(field, sensors, n, time_limit=time_limit, normalize_actions=False)
    batched.seed(seed)
    gyms = [make_gym("unicycle", task, time_limit=time_limit, **options) for _ in range(n)]
    obs_b = batched.reset()
    obs_g = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(gyms)])
    np.testing.assert_array_equal(obs_b, 0.0)  # nothing has arrived yet
    np.testing.assert_array_equal(obs_g, 0.0)
    ends = 0
    for k in range(900):
        actions = -3.0 * np.sign(obs_b[:, 1]) if k % 5 else np.full(n, 2.0)
        obs_b, rew_b, done_b, _ = batched.step(actions[:, None])
        for i, env in enumerate(gyms):
            obs, reward, terminated, truncated, _ = env.step(actions[i:i + 1])
            assert rew_b[i] == pytest.approx(reward, rel=1e-5, abs=1e-6), (k, i)
            assert done_b[i] == (terminated or truncated), (k, i)
            if terminated or truncated:
                ends += 1
                obs = env.reset()[0]
            np.testing.assert_allclose(obs_b[i], obs, rtol=1e-5, atol=1e-7)
    assert ends >= n
