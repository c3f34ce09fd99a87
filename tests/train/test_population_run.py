"""The study's trainer run as populations (train/population_run.py): an instance's files are
those it writes trained alone, a killed population resumes to the uninterrupted run whatever
populations it resumes in, and its policies are the actors it trained."""

from __future__ import annotations

import multiprocessing
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from trailtrack.core.validation import ParameterError
from trailtrack.train import weights
from trailtrack.train.population_run import train_population
from trailtrack.train.ppo import TrainConfig
from trailtrack.train.settings import STUDY_OMEGA, STUDY_PPO, AnnealedStd

SMALL = TrainConfig(episodes=24, checkpoint_episodes=8, n_envs=3, time_limit=5.0,
                    omega=STUDY_OMEGA, observation="raw",
                    ppo=replace(STUDY_PPO, batch_size=200, n_epochs=2,
                                fixed_std=AnnealedStd(window=6, threshold=-100.0)))
"""A few updates of three-episode batches, annealed every six episodes (a threshold every
window passes unless its returns sum below zero)."""

FILES = ("progress.csv", "state.json", "config.json", "observation.json", "model.npz",
         "best.npz")


def _configs(seeds: list[int]) -> list[TrainConfig]:
    return [replace(SMALL, seed=s) for s in seeds]


def test_an_instance_trained_in_a_population_writes_the_files_it_writes_trained_alone(
        tmp_path):
    train_population(_configs([4, 5, 6]), [tmp_path / f"crowd-{s}" for s in (4, 5, 6)])
    states = train_population(_configs([5]), [tmp_path / "alone"])
    for name in FILES:
        assert (tmp_path / "crowd-5" / name).read_bytes() == (tmp_path / "alone" / name) \
            .read_bytes(), name
    assert states[0]["done"] and states[0]["episodes"] == SMALL.episodes
    assert states[0]["updates"] >= 3
    assert (tmp_path / "crowd-4" / "model.npz").read_bytes() != \
        (tmp_path / "alone" / "model.npz").read_bytes()
    for leftover in ("checkpoint.npz", "resume.npz", ".live.json"):
        assert not (tmp_path / "alone" / leftover).exists()
    from trailtrack.train.instances import train_one
    from trailtrack.train.ppo import train_instance

    assert train_one(_configs([5])[0], tmp_path / "alone") == states[0]  # finished: kept
    with pytest.raises(ParameterError, match=r"train\.instances\.train_one"):
        train_instance(_configs([5])[0], tmp_path / "alone")


def _killed(configs: list[TrainConfig], folders: list[Path]) -> None:
    """Train in a spawned process and SIGKILL it just after its second checkpoint."""
    context = multiprocessing.get_context("spawn")
    worker = context.Process(target=train_population, args=(configs, folders))
    worker.start()
    deadline = time.monotonic() + 240
    first = folders[0] / "resume.npz"
    while not first.exists():
        assert worker.is_alive() and time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.02)
    stamp = first.stat().st_mtime_ns
    while first.exists() and first.stat().st_mtime_ns == stamp and worker.is_alive():
        time.sleep(0.005)  # the next checkpoint, mid-run
    worker.kill()
    worker.join()


def test_a_killed_population_resumes_to_the_uninterrupted_run_in_other_populations(tmp_path):
    seeds = [1, 2, 3]
    train_population(_configs(seeds), [tmp_path / f"whole-{s}" for s in seeds])
    killed = [tmp_path / f"killed-{s}" for s in seeds]
    _killed(_configs(seeds), killed)
    assert any((f / "resume.npz").exists() for f in killed)  # stopped mid-run
    train_population(_configs(seeds[:1]), killed[:1])  # resumed: one alone, two together
    train_population(_configs(seeds[1:]), killed[1:])
    for s, folder in zip(seeds, killed, strict=True):
        for name in FILES:
            assert (folder / name).read_bytes() == (tmp_path / f"whole-{s}" / name) \
                .read_bytes(), (s, name)
        assert not (folder / "resume.npz").exists()


def test_a_damaged_resume_file_is_a_one_line_error_naming_the_way_out(tmp_path):
    folder = tmp_path / "instance"
    _killed(_configs([1]), [folder])
    (folder / "resume.npz").write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(ParameterError) as error:
        train_population(_configs([1]), [folder])
    message = str(error.value)
    assert "\n" not in message and "resume.npz is damaged" in message
    assert "delete the instance folder" in message


def test_the_policy_file_is_the_trained_actor_squashed_into_the_action_bounds(tmp_path):
    from trailtrack.train.population import Population
    from trailtrack.train.population_run import policy_weights

    population = Population([8, 9])
    policy = policy_weights(population, 1, None, 0.3)
    policy.save(tmp_path / "p.npz")
    loaded = weights.load(tmp_path / "p.npz")
    readings = np.random.default_rng(0).normal(scale=3.0, size=(500, 2)).astype(np.float32)
    with torch.no_grad():
        expected = population.actor(torch.from_numpy(np.stack([readings] * 2)))[1].numpy()
    np.testing.assert_allclose(loaded.mean_action(readings), expected, atol=1e-6)
    assert loaded.action_activation == "tanh" and np.abs(loaded.mean_action(readings)).max() < 1
    assert loaded.tensors["log_std"] == pytest.approx(np.log(0.3))


@pytest.mark.parametrize(("change", "message"), [
    ({"agent": "fish"}, "trains the unicycle only"),
    ({"ppo": replace(STUDY_PPO, trainer="stable-baselines3")}, "study's trainer only"),
])
def test_a_population_the_trainer_cannot_train_is_refused_before_any_work(tmp_path, change,
                                                                          message):
    with pytest.raises(ParameterError, match=message):
        train_population([replace(SMALL, **change)], [tmp_path / "a"])
    assert not (tmp_path / "a").exists()


def test_instances_of_a_population_differ_only_in_their_seeds(tmp_path):
    with pytest.raises(ParameterError, match="differ in more than their seeds"):
        train_population([SMALL, replace(SMALL, seed=1, omega=3.0)],
                         [tmp_path / "a", tmp_path / "b"])
    plume = replace(SMALL, flow="turbulent-plume", quantity="odor", reading="raw")
    with pytest.raises(ParameterError, match="one per population"):
        train_population([plume, replace(plume, seed=1)], [tmp_path / "a", tmp_path / "b"])


def test_the_run_splits_its_instances_into_one_population_per_worker():
    from trailtrack.train.instances import populations

    assert populations(SMALL, 5, 2) == [[0, 1, 2], [3, 4]]
    assert populations(SMALL, 2, 8) == [[0], [1]]
    assert populations(replace(SMALL, flow="turbulent-plume"), 3, 2) == [[0], [1], [2]]


def test_the_study_preset_trains_at_its_turn_rate_on_raw_readings_and_tests_at_3(tmp_path):
    from click.testing import CliRunner

    from trailtrack.cli import main

    out = tmp_path / "run"
    result = CliRunner().invoke(main, [
        "train", "--ppo-preset", "study", "--instances", "2", "--episodes", "6",
        "--agents", "3", "--time-limit", "5", "--ppo", "batch_size=200", "--ppo",
        "n_epochs=1", "--workers", "1", "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    config = TrainConfig.from_json(__import__("json").loads(
        (out / "instance-01" / "config.json").read_text()))
    assert (config.omega, config.observation, config.ppo.trainer, config.seed) == (
        5.0, "raw", "study", 1)
    assert weights.load(out / "instance-01" / "model.npz").action_activation == "tanh"
    from trailtrack.train.policy import policy_swimmer

    # and tests at 3, as the study's test scripts do
    assert config.policy_omega == policy_swimmer(out / "instance-01")[1].controller.omega == 3.0
    result = CliRunner().invoke(main, ["train", "--device", "cuda:0", "--out",
                                       str(tmp_path / "gpu")])
    assert result.exit_code != 0 and "stable-baselines3's trainer runs on the cpu" in \
        result.output
    shutil.rmtree(out)
