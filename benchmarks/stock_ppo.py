"""Benchmark: what the stock-PPO example learns on its full budget, and how long it takes.

The example is docs/examples/stock_ppo_batched.py; beside it, over the same test episodes in
the same run, two plain baselines: the untrained policy (counted by the example itself) and
uniformly random turn rates.

    python benchmarks/stock_ppo.py [--timesteps N] [--episodes 20] [--threads N] [--before]

``--timesteps`` defaults to the example's own budget. ``--threads N`` runs numba and torch on
``N`` threads each (default: their own choice, as the example runs); on a busy 2-core machine
torch's two threads wait on each other's barriers (docs/notes/training.md).

``--before`` also trains the example's settings before issue 30 (256 agents, ``n_steps=64``,
300,000 steps; several times the example's wall time) and counts its test episodes alike. One
JSON line per case, with the machine and its load (figures: docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import inspect
import json
import runpy
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from machine import machine

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "stock_ppo_batched.py"


def random_successes(episodes: int, seed: int = 0) -> tuple[int, float]:
    """How many of the example's test episodes uniformly random turn rates in ``[-1, 1]`` end
    at the source, and the episodes' mean length in steps."""
    import gymnasium

    import trailtrack  # noqa: F401  (registers the Gymnasium ids)

    test = gymnasium.make("trailtrack/Unicycle-TravelingWave-v0", time_limit=100.0)
    rng = np.random.default_rng(seed)
    reached, steps = 0, 0
    for episode in range(episodes):
        test.reset(seed=episode)
        done = False
        while not done:
            _, _, terminated, truncated, info = test.step(rng.uniform(-1.0, 1.0, 1))
            done, steps = terminated or truncated, steps + 1
        reached += info["success"]
    return int(reached), steps / episodes


def before(episodes: int) -> dict:
    """The example as issue 30 found it: 256 agents, ``n_steps=64``, 300,000 steps."""
    import gymnasium
    from stable_baselines3 import PPO

    from trailtrack.train import make_vec_env

    successes = runpy.run_path(str(EXAMPLE))["successes"]
    model = PPO("MlpPolicy", make_vec_env("traveling_wave", n_envs=256, seed=0), n_steps=64,
                seed=0, verbose=0)
    test = gymnasium.make("trailtrack/Unicycle-TravelingWave-v0", time_limit=100.0)
    start = time.perf_counter()
    model.learn(total_timesteps=300_000)
    training_s = time.perf_counter() - start
    return {"timesteps": 300_000, "episodes": episodes, "n_envs": 256, "n_steps": 64,
            "trained": successes(model, test, episodes), "training_s": training_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=None,
                        help="the training budget (default: the example's)")
    parser.add_argument("--episodes", type=int, default=20, help="test episodes, seeds 0, 1...")
    parser.add_argument("--before", action="store_true",
                        help="also train the settings of issue 30 (256 agents, 300,000 steps)")
    parser.add_argument("--threads", type=int, default=None,
                        help="numba and torch threads (default: their own choice)")
    args = parser.parse_args()
    if args.threads is not None:
        import numba
        import torch

        numba.set_num_threads(args.threads)  # numba first: its first parallel region
        torch.set_num_threads(args.threads)  # would give torch every core again
    run = runpy.run_path(str(EXAMPLE))["main"]
    timesteps = args.timesteps or inspect.signature(run).parameters["timesteps"].default
    load_before = machine()["load_1min"]
    start = time.perf_counter()
    example = run(timesteps, args.episodes)
    wall = time.perf_counter() - start
    chance, chance_length = random_successes(args.episodes)
    print(json.dumps({"benchmark": "stock PPO example", "command": f"python {EXAMPLE.name} "
                      f"{timesteps} {args.episodes}", **example, "example_wall_s": wall,
                      "random_policy": chance, "random_policy_mean_steps": chance_length,
                      "threads": args.threads, "load_1min_before": load_before,
                      "machine": machine()}), flush=True)
    if args.before:
        print(json.dumps({"benchmark": "stock PPO example, issue 30's settings",
                          **before(args.episodes), "machine": machine()}), flush=True)


if __name__ == "__main__":
    main()
