"""PPO training instances: files, checkpoints, and resuming a killed run."""

from __future__ import annotations

import csv
import json
import multiprocessing
import time

import numpy as np
import pytest

from train.ppo import TrainConfig, train_instance

TINY = TrainConfig(episodes=60, checkpoint_episodes=20, n_envs=16, time_limit=20.0)


def _rows(folder):
    with (folder / "progress.csv").open() as handle:
        return list(csv.DictReader(handle))


def test_a_killed_instance_resumes_without_losing_or_repeating_episodes(tmp_path):
    folder = tmp_path / "instance-00"
    context = multiprocessing.get_context("spawn")
    worker = context.Process(target=train_instance, args=(TINY, folder))
    worker.start()
    state = folder / "state.json"
    deadline = time.monotonic() + 240
    while not (state.exists() and json.loads(state.read_text())["episodes"] >= 20):
        assert worker.is_alive() and time.monotonic() < deadline, "no checkpoint was written"
        time.sleep(0.2)
    worker.kill()  # mid-run, after the first checkpoint
    worker.join()
    saved = json.loads(state.read_text())
    assert not saved["done"] and (folder / "checkpoint.zip").exists()
    final = train_instance(TINY, folder)
    assert final["done"] and final["episodes"] == 60
    episodes = [int(r["episode"]) for r in _rows(folder)]
    assert episodes == list(range(60))  # nothing lost, nothing twice
    assert (folder / "model.zip").exists() and not (folder / "checkpoint.zip").exists()
    assert TrainConfig.from_json(json.loads((folder / "config.json").read_text())) == TINY
    # a finished instance is not trained again
    again = train_instance(TINY, folder)
    assert again == final


class _Rule:
    """A hand-made policy with stable-baselines3's predict: a = sign * sgn(s_tail)."""

    def __init__(self, sign: float, noise: float = 0.0):
        self.sign, self.noise = sign, noise

    def predict(self, observation, deterministic=True):
        tail = observation[:, 1]
        return (self.sign * np.sign(tail) + self.noise * observation[:, 0])[:, None], None


def test_classification_of_hand_made_rules():
    from train.classify import classify, policy_map

    excitatory = policy_map(_Rule(+1.0), scale=6.3)
    inhibitory = policy_map(_Rule(-1.0), scale=6.3)
    assert excitatory.tail_response == pytest.approx(40 / 41, rel=1e-9)  # s_tail = 0 row: 0
    assert classify(excitatory.tail_response, converged=True) == "excitatory"
    assert classify(inhibitory.tail_response, converged=True) == "inhibitory"
    # a head-only policy does not respond to the tail; an unconverged one is not classed
    head_only = policy_map(_Rule(0.0, noise=0.1), scale=6.3)
    assert classify(head_only.tail_response, converged=True) == "neither"
    assert classify(excitatory.tail_response, converged=False) == "unconverged"
