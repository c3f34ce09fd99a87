"""Ray as the engine: a study's cells and training instances run as Ray tasks on a local cluster
of 2 CPUs write, byte for byte, what local worker processes (or this one) write; a Ray worker
killed in the middle of a sweep loses nothing; addresses that cannot be used are refused in one
line."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from trailtrack.core import pool
from trailtrack.core.validation import ParameterError

SWEEP = {"strategies": ("excitatory",), "offsets": np.array([-0.5, 0.0, 0.5]),
         "radii": np.array([0.05, 0.1, 0.2, 0.4]), "trials": 300, "progress": False}


def test_a_sweep_as_ray_tasks_writes_the_bytes_local_processes_write(tmp_path):
    from trailtrack.analysis.sweep import sweep

    sweep("traveling-wave", **SWEEP, workers=2, path=tmp_path / "local.json")
    sweep("traveling-wave", **SWEEP, workers=2, ray="local", path=tmp_path / "ray.json")
    assert (tmp_path / "ray.json").read_bytes() == (tmp_path / "local.json").read_bytes()


def test_two_training_instances_as_ray_tasks_equal_local_ones(tmp_path):
    from trailtrack.train.instances import train_instances
    from trailtrack.train.ppo import TrainConfig

    config = TrainConfig(episodes=40, checkpoint_episodes=20, n_envs=16, time_limit=20.0)
    for name, ray in (("local", None), ("ray", "local")):
        train_instances(config, 2, tmp_path / name, workers=2, progress=False, ray=ray)
    local = sorted(p.relative_to(tmp_path / "local") for p in (tmp_path / "local").rglob("*")
                   if p.is_file() and "tensorboard" not in p.parts)
    assert local == sorted(p.relative_to(tmp_path / "ray") for p in (tmp_path / "ray").rglob("*")
                           if p.is_file() and "tensorboard" not in p.parts)
    assert {p.suffix for p in local} == {".json", ".npz", ".csv", ".zip"}
    for name in local:
        a, b = tmp_path / "local" / name, tmp_path / "ray" / name
        if name.suffix != ".zip":
            assert a.read_bytes() == b.read_bytes(), name
        else:  # SB3's archive: the same tensors; its "data" holds memory addresses and times
            with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
                for entry in ("policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"):
                    assert za.read(entry) == zb.read(entry), (name, entry)


def test_three_instances_of_the_studys_trainer_as_two_ray_populations_equal_one_local(tmp_path):
    from dataclasses import replace

    from trailtrack.train.instances import train_instances
    from trailtrack.train.ppo import TrainConfig
    from trailtrack.train.settings import STUDY_PPO, AnnealedStd

    config = TrainConfig(episodes=12, checkpoint_episodes=6, n_envs=3, time_limit=5.0,
                         omega=5.0, observation="raw", ppo=replace(
                             STUDY_PPO, batch_size=200, n_epochs=2,
                             fixed_std=AnnealedStd(window=6)))
    train_instances(config, 3, tmp_path / "local", workers=1, progress=False)
    train_instances(config, 3, tmp_path / "ray", workers=2, progress=False, ray="local")
    files = sorted(p.relative_to(tmp_path / "local") for p in (tmp_path / "local").rglob("*")
                   if p.is_file())
    assert len(files) == 1 + 3 * 6  # run.json, and each instance's six files
    for name in files:
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "ray" / name) \
            .read_bytes(), name


def test_a_survey_robustness_and_stability_map_as_ray_tasks_write_the_bytes_one_process_writes(
        tmp_path):
    import ray

    from trailtrack.analysis.robustness import robustness
    from trailtrack.analysis.stability import basin_map
    from trailtrack.analysis.survey import survey_named
    from trailtrack.train.ppo import TrainConfig, train_instance

    policy = tmp_path / "instance-00"  # travels to the workers as its weights
    train_instance(TrainConfig(episodes=16, checkpoint_episodes=16, n_envs=8, time_limit=10.0),
                   policy)
    studies = {
        "survey": lambda **run: survey_named("traveling-wave", trials=200, progress=False,
                                             **run),
        "robustness": lambda **run: robustness("traveling-wave", policies=(policy,),
                                               dts=(0.05, 0.3), thresholds=(0.0, 0.1),
                                               trials=200, progress=False, **run),
        "stability": lambda **run: basin_map(np.array([-0.25, 0.25]), np.array([1.0, 3.0]),
                                             starts=40, duration=40.0, trials=100,
                                             progress=False, **run)}
    for name, study in studies.items():
        study(workers=1, path=tmp_path / f"{name}-here.json")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:  # one cluster for the three (the pool uses a running one)
        for name, study in studies.items():
            study(ray="local", path=tmp_path / f"{name}-ray.json")
    finally:
        ray.shutdown()
    for name in studies:
        here = (tmp_path / f"{name}-here.json").read_bytes()
        assert (tmp_path / f"{name}-ray.json").read_bytes() == here, name
        assert len(json.loads(here)["cells"]) > 1


RADII = "0.05,0.1,0.15,0.25,0.4,0.5"


def _ray_workers_running(function: str) -> list[int]:
    """The processes whose title Ray set to ``ray::FUNCTION`` (a worker running that task)."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            title = (entry / "cmdline").read_bytes().split(b"\0")[0].decode()
        except (OSError, ValueError):
            continue
        if title.startswith(f"ray::{function}"):
            found.append(int(entry.name))
    return found


def test_a_ray_worker_killed_mid_sweep_loses_nothing(tmp_path):
    from trailtrack.analysis.sweep import sweep

    whole = sweep("traveling-wave", strategies=("excitatory",),
                  offsets=np.array([-0.5, 0.0, 0.5]),
                  radii=np.array([float(r) for r in RADII.split(",")]), trials=3000, workers=1,
                  path=tmp_path / "whole.json", progress=False)
    out = tmp_path / "ray"
    command = [sys.executable, "-m", "trailtrack.cli", "sweep", "--field", "traveling-wave",
               "--strategy", "excitatory", "--offsets", "-0.5,0,0.5", "--radii", RADII,
               "--trials", "3000", "--ray", "local", "--workers", "2", "--no-progress",
               "--out", str(out)]
    run = subprocess.Popen(command, env={**os.environ, "MUJOCO_GL": "egl"},
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline, killed = time.monotonic() + 240, None
    while killed is None:
        assert run.poll() is None and time.monotonic() < deadline, "no task was seen running"
        running = _ray_workers_running("_run_cells")
        if running:
            os.kill(running[0], signal.SIGKILL)
            killed = running[0]
        time.sleep(0.05)
    assert run.wait(timeout=300) == 0, run.stderr.read()
    record = json.loads((out / "sweep.json").read_text())
    assert len(record["cells"]) == len(whole["cells"]) == 18
    assert (out / "sweep.json").read_bytes() == (tmp_path / "whole.json").read_bytes()


def test_addresses_that_cannot_be_used_are_refused_in_one_line(monkeypatch):
    pool.check_ray(None)
    pool.check_ray("local", workers=2)
    for address, workers, message in (
            ("", None, "--ray needs an address"),
            ("10.0.0.1:6379", 2, "--workers sizes a local cluster"),
            ("auto", 4, "--workers sizes a local cluster")):
        with pytest.raises(ParameterError, match=message) as error:
            pool.check_ray(address, workers)
        assert "\n" not in str(error.value)
    with socket.socket() as closed:  # a port nothing listens on once it is closed
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
    for address, message in ((f"127.0.0.1:{port}", "no Ray head answers there"),
                             (f"ray://127.0.0.1:{port}", "no Ray head answers there"),
                             ("head-node", "expected local, auto, or a cluster head's host:port")):
        started = time.monotonic()
        with pytest.raises(ParameterError, match=message) as error:
            pool.check_ray(address)
        assert "\n" not in str(error.value)
        assert time.monotonic() - started < pool.CONNECT_TIMEOUT  # not Ray's minute of waiting
    monkeypatch.setattr(pool.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ParameterError, match=r"needs Ray, which is not installed: pip install"):
        pool.check_ray("local")


def test_the_cli_refuses_a_bad_ray_option_before_any_cell(tmp_path):
    from click.testing import CliRunner

    from trailtrack.cli import main

    result = CliRunner().invoke(main, ["sweep", "--field", "traveling-wave", "--ray",
                                       "10.0.0.1:6379", "--workers", "2", "--out",
                                       str(tmp_path)])
    assert result.exit_code != 0
    assert "--workers sizes a local cluster" in result.output
    assert not (tmp_path / "sweep.json").exists()
