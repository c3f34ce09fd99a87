"""The batched training environment gives the suite task's episodes (same seeds, same actions)."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecMonitor

from trailtrack.swimmer.sensors import make_sensors
from trailtrack.tasks import suite
from trailtrack.tasks.gym import make_gym
from trailtrack.train.batched_env import BatchedTrailEnv

KWARGS = {"offsets": (0.25, -0.25), "time_limit": 30.0}


def _batched(task: str, n: int, impairments: dict | None = None,
             **options) -> BatchedTrailEnv:
    field = suite.build_field(suite.FIELDS[task])
    sensors = make_sensors(field, "speed", offsets=KWARGS["offsets"], **(impairments or {}))
    return BatchedTrailEnv(field, sensors, n, time_limit=KWARGS["time_limit"], **options)


@pytest.mark.parametrize("impaired", [False, True], ids=["exact", "noisy-delayed"])
@pytest.mark.parametrize("task", ["traveling_wave", "wake"])
def test_same_episodes_as_the_gymnasium_adapter(task, impaired):
    """With noisy sensors delayed by two decision steps too: one delay line and one noise
    stream serve both."""
    n, seed = 3, 11
    step = 0.05 * suite.build_field(suite.FIELDS[task]).period
    impairments = {"noise": 0.001, "delay": 2 * step} if impaired else {}
    batched = _batched(task, n, impairments, normalize_actions=False)
    batched.seed(seed)
    gyms = [make_gym("unicycle", task, normalize_actions=False, observation="raw", **KWARGS,
                     **impairments) for _ in range(n)]
    obs_b = batched.reset()
    obs_g = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(gyms)])
    np.testing.assert_allclose(obs_b, obs_g, rtol=1e-5, atol=1e-7)
    if impaired:  # nothing has arrived yet
        np.testing.assert_array_equal(obs_b, 0.0)
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for step in range(1500):
        # the inhibitory rule on the tail sensor, with some random turns: both endings occur
        actions = -3.0 * np.sign(obs_b[:, 1]) if step % 7 else rng.uniform(-3, 3, n)
        obs_b, rew_b, done_b, info_b = batched.step(actions[:, None])
        for i, env in enumerate(gyms):
            obs, reward, terminated, truncated, _ = env.step(actions[i:i + 1])
            assert rew_b[i] == pytest.approx(reward, rel=1e-5, abs=1e-6), (step, i)
            assert done_b[i] == (terminated or truncated), (step, i)
            if terminated or truncated:
                ends["terminated" if terminated else "truncated"] += 1
                assert info_b[i]["TimeLimit.truncated"] == truncated
                np.testing.assert_allclose(info_b[i]["terminal_observation"], obs,
                                           rtol=1e-5, atol=1e-7)
                obs = env.reset()[0]
            np.testing.assert_allclose(obs_b[i], obs, rtol=1e-5, atol=1e-7)
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends


def test_actions_are_scaled_and_episodes_are_monitored():
    env = VecMonitor(_batched("traveling_wave", 4))
    env.seed(0)
    observation = env.reset()
    assert observation.shape == (4, 2) and observation.dtype == np.float32
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    ends = []
    for _ in range(700):
        observation, _, _, infos = env.step(-np.sign(observation[:, 1:2]))
        ends += [(info["episode"]["r"], info["success"]) for info in infos if "episode" in info]
    successes = [r for r, success in ends if success]
    assert successes and max(successes) > 40  # progress plus the bonus of 50 exp(-y^2)


def test_the_unicycle_training_path_never_imports_dm_control(run_python):
    """train/ sits above the dynamics layer, not the dm_control tasks: building and stepping
    the unicycle's training environment loads neither dm_control nor MuJoCo."""
    script = ("import sys\n"
              "from trailtrack.train.ppo import TrainConfig, make_env\n"
              "env = make_env(TrainConfig(flow='traveling-wave', n_envs=4))\n"
              "env.reset(); env.step(env.action_space.sample()[None].repeat(4, 0))\n"
              "print(sorted(m for m in ('dm_control', 'mujoco') if m in sys.modules))")
    assert run_python(script).strip() == "[]"


def test_under_the_study_protocol_episodes_start_in_its_region_and_blank_agents_hold_course():
    from trailtrack.dynamics.protocol import STUDY
    from trailtrack.flows.uniform import UniformFlow
    from trailtrack.swimmer.sensors import Sensor

    field = STUDY.field(UniformFlow(source=(-0.75, 0.0)))
    n = 64
    env = BatchedTrailEnv(field, (Sensor("odor", "transverse", 0.25),), n,
                          dt=STUDY.dt_periods(field), time_limit=STUDY.episode_periods(field),
                          starts=STUDY.training, hold_when_blank=True)
    env.seed(3)
    env.reset()
    behind = -0.75 - env.x  # downstream of the trailing edge
    assert behind.min() >= 1.25 and behind.max() <= 10.25 and np.abs(env.y).max() <= 1.5
    assert env.phase.min() >= 0.0 and env.phase.max() < 1.0  # L/U, the uniform flow's T = 1
    heading = env.theta.copy()
    env.step(np.ones(n))  # the largest turn, which reads of no odor must not allow
    np.testing.assert_allclose(np.exp(1j * env.theta), np.exp(1j * heading), atol=1e-12)
    assert env.step_limit == pytest.approx(1900)


def test_the_study_protocol_sets_the_training_step_and_episode_length(tmp_path, monkeypatch):
    from trailtrack.train import instances, ppo, settings

    seen = {}
    monkeypatch.setattr(instances, "train_instances",
                        lambda config, *args: seen.setdefault("config", config) and [])
    instances.train_run(tmp_path, instances=1, flow="laminar-plume", protocol="study",
                  ppo_preset="study")
    config = seen["config"]
    assert (config.protocol, config.n_envs, config.ppo) == ("study", 16, settings.STUDY_PPO)
    assert config.dt == pytest.approx(0.05) and config.time_limit == pytest.approx(95.0)
    with pytest.raises(ppo.ParameterError, match="fish trains under the text protocol"):
        instances.train_run(tmp_path, agent="fish", protocol="study")


def test_make_vec_env_is_the_training_environment_of_a_suite_task():
    from trailtrack.core.validation import ParameterError
    from trailtrack.tasks.observation import reading_scale
    from trailtrack.train import make_vec_env

    env = make_vec_env("traveling_wave", n_envs=4, seed=3, time_limit=5.0)
    again = make_vec_env("traveling-wave", n_envs=4, seed=3, time_limit=5.0)
    raw = make_vec_env("traveling_wave", n_envs=4, seed=3, time_limit=5.0, observation="raw")
    first = env.reset()
    np.testing.assert_array_equal(first, again.reset())  # seeded, either spelling
    field = suite.build_field("traveling-wave")
    assert env.scale == pytest.approx(reading_scale(field, "speed", "transverse"))
    np.testing.assert_allclose(first, np.arcsinh(raw.reset() / env.scale), rtol=1e-6)
    plume = make_vec_env("laminar_plume", n_envs=2)
    assert plume.venv.sensors[0].quantity == "odor"  # the field's own cue by default
    with pytest.raises(ParameterError, match="no option gamma"):
        make_vec_env("traveling_wave", gamma=0.9)
