"""Benchmark: training speed. Environment steps per second of the batched environment against
the suite's Gymnasium environment (same task, random actions, same run), and the wall time and
environment steps one PPO instance takes to reach 80 % success on a reduced protocol grid
(evaluated every ``--every`` steps, deterministic actions).

    python benchmarks/train.py [--field traveling-wave] [--agents 256] [--trials 1000] [--seed 0]
        [--stock]

``--stock`` also trains stock stable-baselines3 PPO (``PPO("MlpPolicy", gymnasium.make(id))``,
its defaults, one environment) on the registered Gymnasium id, beside trailtrack's preset on
the batched environment in the same run (the issue's target: 80 % within 300,000 steps and 5
minutes on 2 cores).

The issue's figures: ``--flow traveling-wave`` (target: 80 % within 5 minutes) and ``--flow
foil-re5000-st0.25`` (the training wake).

    python benchmarks/train.py --population [--field foil-re5000-st0.25] [--instances 20]
        [--episodes 10]

``--population`` times the study preset instead, on the same work both ways: ``--instances``
instances of ``--episodes`` episodes each under the study protocol, trained as populations
(``trailtrack train --ppo-preset study``, one population per core) against the same settings
on stable-baselines3 (``--ppo trainer=stable-baselines3``, one instance per core, 16 agents
each, on two instances: its rate does not depend on how many wait), in training samples
per second of the whole machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from machine import machine

# this script's own name would shadow the ``train`` package: its folder goes last on the path
# (kept there for ``machine``, which the spawned training workers import again)
_HERE = Path(__file__).parent.resolve()
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE] + [str(_HERE)]


def gym_rate(flow_task: str, steps: int) -> float:
    from trailtrack import tasks

    env = tasks.make_gym("unicycle", flow_task, time_limit=100.0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 1))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def batched_rate(config, steps: int) -> float:
    from trailtrack.train.ppo import make_env

    env = make_env(config)
    env.seed(0)
    env.reset()
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, (config.n_envs, 1)))
    return steps * config.n_envs / (time.perf_counter() - start)


def learn_to_target(model, field, sensors, speed: float, omega: float, scale: float | None,
                    grid, time_limit: float, every: int, target: float, budget: int,
                    label: str) -> dict:
    """Train ``model`` until its deterministic policy succeeds in ``target`` of the protocol
    trials ``grid`` (checked every ``every`` steps, the checks' time kept apart) or for
    ``budget`` steps: the steps and training wall time it took."""
    from stable_baselines3.common.callbacks import BaseCallback

    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.swimmer import Swimmer
    from trailtrack.train import weights
    from trailtrack.train.policy import PolicyController

    history: list[dict] = []
    start = time.perf_counter()
    evaluation_s = 0.0

    class Check(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps < (len(history) + 1) * every:
                return True
            nonlocal evaluation_s
            tick = time.perf_counter()
            controller = PolicyController(weights.from_model(model, scale), omega)
            rate = evaluate(field, Swimmer(controller, sensors, speed), grid,
                            time_limit=time_limit, progress=False).success_rate
            evaluation_s += time.perf_counter() - tick
            history.append({"steps": int(self.num_timesteps), "success": rate,
                            "training_s": time.perf_counter() - start - evaluation_s})
            print(json.dumps({"run": label, **history[-1]}), flush=True)
            return rate < target

    model.learn(budget, callback=Check())
    reached = [h for h in history if h["success"] >= target]
    return {"run": label, "target": target, "reached": bool(reached),
            "steps": reached[0]["steps"] if reached else None,
            "training_wall_s": reached[0]["training_s"] if reached else None,
            "evaluation_wall_s": evaluation_s, "history": history}


def time_to_success(config, trials: int, every: int, target: float, budget: int) -> dict:
    """trailtrack's PPO preset on the batched environment (one core, as an instance runs)."""
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.flows.named import build_field
    from trailtrack.swimmer.sensors import make_sensors
    from trailtrack.train.ppo import make_env, new_model, use_one_core

    use_one_core()  # as a training instance runs
    field = build_field(config.flow)
    sensors = make_sensors(field, config.quantity, config.reading, config.offsets)
    env = make_env(config)
    return learn_to_target(new_model(config, env), field, sensors, config.speed, config.omega,
                           getattr(env, "scale", None),
                           protocol_trials(field).subset(trials, seed=0), config.time_limit,
                           every, target, budget, "trailtrack preset, batched environment")


def stock_time_to_success(flow_task: str, trials: int, every: int, target: float,
                          budget: int, seed: int) -> dict:
    """Stock stable-baselines3 PPO (its defaults, one environment) on the registered Gymnasium
    id of ``flow_task``'s unicycle task, checked as :func:`time_to_success` is."""
    import gymnasium
    from stable_baselines3 import PPO

    import trailtrack
    from trailtrack.dynamics.protocol import protocol_trials

    (env_id,) = [i for i, pair in trailtrack.GYMNASIUM_IDS.items()
                 if pair == ("unicycle", flow_task)]
    env = gymnasium.make(env_id, time_limit=100.0)
    task = env.unwrapped.env.task
    return learn_to_target(PPO("MlpPolicy", env, seed=seed, verbose=0), task.field,
                           task.sensors, task.speed, task.omega, env.unwrapped.reading_scale,
                           protocol_trials(task.field).subset(trials, seed=0), 100.0, every,
                           target, budget, f"stock SB3 PPO, {env_id}")


def population_rate(flow: str, instances: int, episodes: int, trainer: str) -> dict:
    """Train ``instances`` instances of the study preset (on ``trainer``) for ``episodes``
    each into a temporary folder: samples, wall time and samples per second."""
    import tempfile

    from trailtrack.train.instances import train_run

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        states = train_run(out, instances=instances, flow=flow, protocol="study",
                           ppo_preset="study", ppo={"trainer": trainer}, episodes=episodes,
                           progress=False)
        wall = time.perf_counter() - start
    samples = sum(s["timesteps"] for s in states)
    return {"trainer": trainer, "instances": instances, "episodes": episodes,
            "samples": samples, "wall_s": wall, "samples_per_s": samples / wall}


def population_benchmark(flow: str, instances: int, episodes: int) -> None:
    baseline = population_rate(flow, 2, episodes, "stable-baselines3")
    population = population_rate(flow, instances, episodes, "study")
    print(json.dumps({"case": "study preset, samples per second", "flow": flow,
                      "stable_baselines3": baseline, "population": population,
                      "ratio": population["samples_per_s"] / baseline["samples_per_s"],
                      "machine": machine()}), flush=True)


def main() -> None:
    from trailtrack.train.ppo import TrainConfig

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", "--flow", dest="flow", default="traveling-wave")
    parser.add_argument("--agents", type=int, default=256)
    parser.add_argument("--trials", type=int, default=1000, help="reduced protocol grid")
    parser.add_argument("--every", type=int, default=50_000, help="steps between checks")
    parser.add_argument("--budget", type=int, default=5_000_000, help="most steps to train")
    parser.add_argument("--seed", type=int, default=0, help="seed of the PPO instance")
    parser.add_argument("--stock", action="store_true",
                        help="also train stock SB3 PPO on the registered Gymnasium id (one "
                             "environment, SB3's defaults), checked every 10,000 steps")
    parser.add_argument("--population", action="store_true",
                        help="time the study preset's populations against stable-baselines3")
    parser.add_argument("--instances", type=int, default=20, help="--population: instances")
    parser.add_argument("--episodes", type=int, default=10,
                        help="--population: episodes per instance")
    args = parser.parse_args()
    if args.population:
        population_benchmark(args.flow, args.instances, args.episodes)
        return
    config = TrainConfig(flow=args.flow, n_envs=args.agents, seed=args.seed)
    from trailtrack.flows.named import suite_spelling

    gym = gym_rate(suite_spelling(args.flow), 3000)
    batched = batched_rate(config, 2000)
    print(json.dumps({"case": "env steps", "gym_steps_per_s": gym,
                      "batched_steps_per_s": batched, "speedup": batched / gym,
                      "machine": machine()}), flush=True)
    result = time_to_success(config, args.trials, args.every, 0.8, args.budget)
    stock = stock_time_to_success(suite_spelling(args.flow), args.trials, 10_000, 0.8,
                                  min(args.budget, 1_000_000), args.seed) if args.stock else None
    print(json.dumps({"case": "time to 80 %", "flow": args.flow, "agents": args.agents,
                      "seed": args.seed, "gym_steps_per_s": gym,
                      "batched_steps_per_s": batched, "speedup": batched / gym,
                      "time_to_80_percent": {k: v for k, v in result.items()
                                             if k != "history"},
                      "stock_sb3_time_to_80_percent": stock and {
                          k: v for k, v in stock.items() if k != "history"},
                      "machine": machine()}))


if __name__ == "__main__":
    main()
