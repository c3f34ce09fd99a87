"""Stock stable-baselines3 PPO on trailtrack's batched environment.

``trailtrack.train.make_vec_env`` gives a suite task as an SB3 ``VecEnv`` of many unicycles
stepped together by the evaluator's compiled kernels; any SB3 algorithm trains on it as on any
``VecEnv``. Afterwards the policy steers one suite environment through Gymnasium, its readings
compressed with the training environment's scale, over the same test episodes before training
and after (``main`` returns both counts). PPO's defaults are kept except for the size of its
rollouts and minibatches, which SB3 sets for one environment:

- ``n_steps=64``: 256 agents x 64 steps make 16,384 samples an update (SB3's default of 2,048
  steps would make half a million).
- ``batch_size=4096``: SB3's default of 64 would cut each update into 256 minibatches, 2,560
  gradient steps over 10 epochs, each on 64 samples; 4,096 makes four minibatches of samples
  from all 256 agents, 40 gradient steps an update: the policy learns to steer sooner, at a
  small fraction of the cost.
- ``timesteps=500_000``: about 2,000 steps per agent, so that each has finished an episode or
  two (an episode runs up to 2,000 steps, 100 T): the bonus at the source, PPO's main signal,
  comes at an episode's end.

What these were chosen from, and what they learn: docs/notes/training.md ("Stock PPO on the
batched environment").

    python docs/examples/stock_ppo_batched.py [TIMESTEPS [EPISODES]]
"""

from __future__ import annotations

import sys
import time

import gymnasium
import numpy as np
from stable_baselines3 import PPO

import trailtrack  # noqa: F401  (registers the Gymnasium ids)
from trailtrack.train import make_vec_env


def successes(model: PPO, test: gymnasium.Env, episodes: int) -> int:
    """How many of the episodes ``reset(seed=0)`` ... ``reset(seed=episodes - 1)`` of ``test``
    the deterministic policy of ``model`` ends at the source."""
    reached = 0
    for episode in range(episodes):
        observation, info = test.reset(seed=episode)
        done = False
        while not done:
            action, _ = model.predict(observation, deterministic=True)
            observation, _, terminated, truncated, info = test.step(action)
            done = terminated or truncated
        reached += info["success"]
    return int(reached)


def main(timesteps: int = 500_000, episodes: int = 20) -> dict:
    """Train for ``timesteps`` agent-steps; count the test episodes, of ``episodes``, that reach
    the source before training (``untrained``) and after (``trained``); ``training_s`` is the
    wall time of ``learn``."""
    env = make_vec_env("traveling_wave", n_envs=256, seed=0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=4096, seed=0, verbose=0)

    # the same task, one agent, through Gymnasium: the batched environment compresses the
    # readings with the field's scale, as the Gymnasium environment does by default
    test = gymnasium.make("trailtrack/Unicycle-TravelingWave-v0", time_limit=100.0)
    np.testing.assert_allclose(env.scale, test.unwrapped.reading_scale)
    untrained = successes(model, test, episodes)  # deterministic: draws no random numbers
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    training_s = time.perf_counter() - start
    trained = successes(model, test, episodes)
    print(f"{timesteps} steps of training ({training_s:.0f} s): {trained} of {episodes} test "
          f"episodes reach the source, {untrained} before training (readings' scale "
          f"{env.scale:.3g} in training, {test.unwrapped.reading_scale:.3g} here)")
    return {"timesteps": timesteps, "episodes": episodes, "untrained": untrained,
            "trained": trained, "training_s": training_s}


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
