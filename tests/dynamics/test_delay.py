"""The one sensor delay line: each reading arrives exactly its lag later, zero before, for
agents whose episodes start at different steps (that the RL environment delays as the suite
does is checked beside its other episodes, in tests/train/test_batched_env.py)."""

from __future__ import annotations

import numpy as np

from trailtrack.dynamics.delay import DelayLine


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
