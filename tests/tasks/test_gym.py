"""The Gymnasium environments: registered ids that pass Gymnasium's and stable-baselines3's
checkers without a warning, actions in [-1, 1], compressed readings and exact replays."""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as check_sb3_env

import trailtrack
from trailtrack.tasks import suite
from trailtrack.tasks.gym import make_gym

SHORT = {"time_limit": 3.0}  # periods T


def test_every_benchmarking_task_has_a_registered_id():
    made = {pair for pair in trailtrack.GYMNASIUM_IDS.values()}
    tasks = {(domain, task) for domain, task in suite.BENCHMARKING}
    wakes = {(d, t) for d, t in tasks if suite.FIELDS[t] in ("default", "cylinder-re200",
                                                              "foil-re5000-st0.25")}
    uniform = {(d, t) for d, t in tasks if t == "uniform"}  # nothing to compress: zeros
    assert made == (tasks - wakes - uniform) | {(d, "wake") for d, _ in wakes}  # by wake=
    assert set(trailtrack.GYMNASIUM_IDS) <= set(gymnasium.registry)


@pytest.mark.parametrize("env_id", trailtrack.GYMNASIUM_IDS)
def test_registered_ids_pass_both_checkers_without_a_warning(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(env_id, render_mode="rgb_array", **SHORT)
        check_env(env.unwrapped)
        check_sb3_env(env.unwrapped, warn=True)
    observation, info = env.reset(seed=5)
    assert observation.shape == env.observation_space.shape and info["success"] is False
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.std() > 0
    assert env.action_space.low.min() == -1.0 and env.action_space.high.max() == 1.0


def test_a_full_action_turns_the_unicycle_at_its_largest_rate():
    env = make_gym("unicycle", "traveling_wave", omega=2.0, **SHORT)
    env.reset(seed=0)
    physics, step = env.unwrapped.env.physics, env.unwrapped.env.task.step_time

    def turned(action) -> float:
        heading = physics.pose()[2]
        env.step(np.array([action]))
        return float(np.angle(np.exp(1j * (physics.pose()[2] - heading))))

    assert turned(1.0) == pytest.approx(2.0 * step)
    assert turned(-5.0) == pytest.approx(-2.0 * step)  # beyond the box: clipped to -Omega
    assert turned(0.5) == pytest.approx(1.0 * step)


def test_readings_are_compressed_as_training_compresses_them():
    compressed = make_gym("fish", "wake", **SHORT)
    raw = make_gym("fish", "wake", observation="raw", **SHORT)
    a, _ = compressed.reset(seed=2)
    b, _ = raw.reset(seed=2)
    scale = compressed.reading_scale
    assert raw.reading_scale is None and scale > 0
    np.testing.assert_allclose(a[:2], np.arcsinh(b[:2] / scale), rtol=1e-6)
    np.testing.assert_array_equal(a[2:], b[2:])  # the joint state is not a reading


def test_reset_with_a_seed_replays_the_episode_noise_included():
    env = make_gym("unicycle", "traveling_wave", noise=0.5, **SHORT)
    actions = np.random.default_rng(1).uniform(-1, 1, (40, 1))

    def episode(seed):
        observations = [env.reset(seed=seed)[0]]
        observations += [env.step(a)[0] for a in actions]
        return np.array(observations)

    first, other, again = episode(3), episode(4), episode(3)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    # a fresh environment reset with the same seed replays it too
    np.testing.assert_array_equal(
        first[0], make_gym("unicycle", "traveling_wave", noise=0.5, **SHORT).reset(seed=3)[0])


def test_the_wake_ids_take_any_wake_by_name():
    env = gymnasium.make("trailtrack/Unicycle-Wake-v0", wake="foil_re5000_st0_25", **SHORT)
    field = env.unwrapped.env.task.field
    assert field.metadata["name"] == "foil-re5000-st0.25"
    assert math.isclose(field.period, 0.8)
    with pytest.raises(ValueError, match="Wake ids only"):
        gymnasium.make("trailtrack/Unicycle-TravelingWave-v0", wake="default")


def test_the_environments_register_when_gymnasium_loads_after_trailtrack(run_python):
    """``import trailtrack`` does not load Gymnasium (the CLI's commands need not pay for it),
    yet every id is registered once Gymnasium is imported, in either order."""
    script = ("import sys, trailtrack\n"
              "loaded = 'gymnasium' in sys.modules\n"
              "from gymnasium import spaces\n"
              "import gymnasium\n"
              "missing = [i for i in trailtrack.GYMNASIUM_IDS if i not in gymnasium.registry]\n"
              "print(loaded, missing, type(gymnasium.__loader__).__name__)")
    out = run_python(script, timeout=120)
    assert out.split() == ["False", "[]", "SourceFileLoader"], out
