"""PPO training instances: files, checkpoints, and resuming a killed run."""

from __future__ import annotations

import csv
import json
import multiprocessing
import time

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
