"""Policies as data: the .npz a trained policy is read from carries no code, and gives SB3's
own actions."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import zipfile

import numpy as np
import pytest
from click.testing import CliRunner

from trailtrack.cli import main
from trailtrack.core.records import write_json
from trailtrack.core.validation import ParameterError
from trailtrack.train import weights
from trailtrack.train.ppo import TrainConfig, make_env, new_model, observation_record

CONFIG = TrainConfig(episodes=10, n_envs=4, time_limit=10.0)


@pytest.fixture(scope="module")
def learner():
    env = make_env(CONFIG)
    return new_model(CONFIG, env), env.scale


def _instance(folder, learner, npz: bool = True):
    """An instance folder of ``learner``: config, observation record, model.zip (and its
    .npz)."""
    model, scale = learner
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / "config.json", CONFIG.to_json())
    write_json(folder / "observation.json", {"observation": "asinh", "scale": scale})
    model.save(folder / "model.zip")
    if npz:
        weights.from_model(model, scale).save(folder / "model.npz")
    return folder


class _MakesADirectory:
    """A pickle that, when loaded, creates a directory: the code a crafted zip can carry."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return os.mkdir, (self.path,)


def _booby_trapped(zip_path, marker) -> None:
    """Add to an SB3 zip's ``data`` an entry whose unpickling creates ``marker``."""
    with zipfile.ZipFile(zip_path) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(entries["data"])
    data["payload"] = {":type:": "<class 'object'>",
                       ":serialized:": base64.b64encode(
                           pickle.dumps(_MakesADirectory(marker))).decode()}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)


def test_a_stored_policy_gives_sb3s_deterministic_actions(tmp_path, learner):
    model, scale = learner
    path = tmp_path / "model.npz"
    weights.from_model(model, scale).save(path)
    loaded = weights.load(path)
    observations = np.random.default_rng(0).normal(0.0, 2.0, (300, 2)).astype(np.float32)
    expected, _ = model.predict(observations, deterministic=True)  # clipped to [-1, 1]
    np.testing.assert_allclose(np.clip(loaded.mean_action(observations), -1, 1), expected,
                               atol=1e-6)
    assert loaded.observation_scale == scale and loaded.observation_size == 2
    # the file is plain arrays: numpy reads it without pickles
    with np.load(path, allow_pickle=False) as archive:
        assert "action_net.weight" in archive.files and "metadata" in archive.files


def test_an_sb3_zip_is_refused_unless_trusted_and_only_trust_runs_its_code(tmp_path, learner):
    folder = _instance(tmp_path / "instance-00", learner, npz=False)
    marker = tmp_path / "the-zip-ran-code"
    _booby_trapped(folder / "model.zip", marker)
    options = ["evaluate", "--policy", str(folder), "--trials", "20", "--time-limit", "5",
               "--no-progress"]
    refused = CliRunner().invoke(main, options)
    assert refused.exit_code == 2 and "train-convert" in refused.output
    assert "Traceback" not in refused.output and not marker.exists()
    # conversion reads the weights alone: still no code runs, and the policy evaluates
    converted = CliRunner().invoke(main, ["train-convert", str(tmp_path)])
    assert converted.exit_code == 0, converted.output
    assert (folder / "model.npz").exists() and not marker.exists()
    model, _ = learner
    stored = weights.load(folder / "model.npz")
    observations = np.random.default_rng(1).normal(0.0, 2.0, (50, 2)).astype(np.float32)
    expected, _ = model.predict(observations, deterministic=True)
    np.testing.assert_allclose(np.clip(stored.mean_action(observations), -1, 1), expected,
                               atol=1e-6)
    evaluated = CliRunner().invoke(main, options)
    assert evaluated.exit_code == 0 and not marker.exists(), evaluated.output
    # the policy senses and turns as it was trained: a rule's options are refused, not dropped
    ignored = CliRunner().invoke(main, [*options, "--omega", "2", "--sensor", "pressure"])
    assert ignored.exit_code == 2 and "no effect with --policy" in ignored.output
    # --trust-pickle means what its help says: SB3's loader runs the zip's code
    (folder / "model.npz").unlink()
    trusted = CliRunner().invoke(main, [*options, "--trust-pickle"])
    assert trusted.exit_code == 0, trusted.output
    assert marker.is_dir()


def _rewritten(source, target, change) -> None:
    with np.load(source, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    change(arrays)
    np.savez(target, **arrays)


def _metadata(update):
    def change(arrays):
        metadata = json.loads(str(arrays["metadata"]))
        update(metadata)
        arrays["metadata"] = np.array(json.dumps(metadata))
    return change


DAMAGES = {
    "not a zip": None,
    "no metadata": lambda a: a.pop("metadata"),
    "metadata not JSON": lambda a: a.update(metadata=np.array("{")),
    "metadata a number": lambda a: a.update(metadata=np.array(3.0)),
    "another format": _metadata(lambda m: m.update(format="other")),
    "a later version": _metadata(lambda m: m.update(version=3)),
    "an unknown activation": _metadata(lambda m: m.update(activation="relu")),
    "an unknown action activation": _metadata(lambda m: m.update(action_activation="relu")),
    "a bad scale": _metadata(lambda m: m["observation"].update(scale=-1.0)),
    "bounds of two actions": _metadata(lambda m: m.update(action={"low": [-1, -1],
                                                                  "high": [1, 1]})),
    "no action layer": lambda a: a.pop("action_net.weight"),
    "layers that do not chain": lambda a: a.update(
        {"action_net.weight": np.zeros((1, 7), np.float32)}),
    "a NaN weight": lambda a: a.update({"action_net.bias": np.array([np.nan], np.float32)}),
    "integer weights": lambda a: a.update({"action_net.bias": np.array([1])}),
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_policy_file_is_a_one_line_error(tmp_path, learner, damage):
    good = tmp_path / "good.npz"
    weights.from_model(*learner).save(good)
    bad = tmp_path / "bad.npz"
    if DAMAGES[damage] is None:
        bad.write_bytes(b"\x93NUMPY not a zip")
    else:
        _rewritten(good, bad, DAMAGES[damage])
    with pytest.raises(ParameterError) as error:
        weights.load(bad)
    assert "\n" not in str(error.value) and str(bad) in str(error.value)


def test_a_policy_file_declaring_more_than_a_policy_holds_is_refused_unread(tmp_path):
    bomb = tmp_path / "bomb.npz"
    zeros = io.BytesIO()
    np.save(zeros, np.zeros(weights.MAX_BYTES // 8 + 1))  # deflates to kilobytes
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("metadata.npy", zeros.getvalue())
    assert bomb.stat().st_size < 1_000_000
    with pytest.raises(ParameterError, match="more than a policy holds"):
        weights.load(bomb)


def test_an_instance_without_a_policy_names_what_it_lacks(tmp_path, learner):
    folder = tmp_path / "instance-00"
    folder.mkdir()
    write_json(folder / "config.json", CONFIG.to_json())
    write_json(folder / "observation.json", observation_record(make_env(CONFIG)))
    result = CliRunner().invoke(main, ["evaluate", "--policy", str(folder), "--no-progress"])
    assert result.exit_code == 2 and "holds no trained policy" in result.output


def test_a_policy_trained_in_an_ungenerated_wake_generates_nothing_and_names_the_command(
        tmp_path, learner, monkeypatch):
    """A policy folder from elsewhere whose config names a catalogued wake this machine has not
    generated (minutes to an hour of CFD) is refused in one line naming the command that
    generates it, by ``evaluate --policy`` and ``train-report`` alike; nothing is simulated."""
    from dataclasses import replace

    from trailtrack.flows import catalogue

    monkeypatch.setenv("TRAILTRACK_CACHE", str(tmp_path / "empty-cache"))

    def no_cfd(*args, **kwargs):
        raise AssertionError("loading a policy started the CFD generator")

    monkeypatch.setattr(catalogue, "generate_wake", no_cfd)
    monkeypatch.setattr(catalogue.WakeRecipe, "generate", no_cfd)
    monkeypatch.setattr(catalogue, "generate_in_parallel", no_cfd)
    assert not catalogue.is_available("cylinder-re300")
    folder = tmp_path / "run" / "instance-00"
    _instance(folder, learner)
    write_json(folder / "config.json", replace(CONFIG, flow="cylinder-re300").to_json())
    (folder / "progress.csv").write_text("return,success\n1.0,1\n")
    for command in (["evaluate", "--policy", str(folder), "--trials", "20", "--no-progress"],
                    ["train-report", str(tmp_path / "run")]):
        result = CliRunner().invoke(main, command)
        assert result.exit_code == 2, result.output
        message = " ".join(result.output.split())
        assert "trailtrack wake generate cylinder-re300" in message and str(folder) in message
        assert "Traceback" not in result.output and result.exception.__class__ is SystemExit
    assert not (tmp_path / "empty-cache").exists() or not any(
        (tmp_path / "empty-cache").rglob("*.npz"))
    # the field named on the command line is the user's own choice: generated as every
    # command generates it (here the generator, stubbed, is what it would run)
    named = CliRunner().invoke(main, ["evaluate", "--policy", str(folder), "--field",
                                      "cylinder-re300", "--trials", "20", "--no-progress"])
    assert isinstance(named.exception, AssertionError)


def _with_pickled_code(zip_path, marker) -> None:
    """Replace the ``policy.pth`` of an SB3 zip by a torch file whose pickle, loaded without
    ``weights_only``, creates ``marker``: a tensors file that carries code."""
    import torch

    payload = io.BytesIO()
    torch.save({"action_net.weight": _MakesADirectory(marker)}, payload)
    with zipfile.ZipFile(zip_path) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    entries["policy.pth"] = payload.getvalue()
    with zipfile.ZipFile(zip_path, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)


def _one_line_error(result, path) -> str:
    """The CLI's error line of ``result``, checked to be one line naming ``path``, with no
    traceback."""
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "Traceback" not in result.output, result.output
    assert result.output.strip().endswith(errors[0]) and str(path) in errors[0]
    return errors[0]


def test_a_policy_pth_that_pickles_code_is_refused_in_one_line_and_none_of_it_runs(
        tmp_path, learner, monkeypatch):
    """torch's weights-only loader refuses a ``policy.pth`` that pickles more than tensors;
    converting the run, evaluating its zip with --trust-pickle (SB3 reads tensors weights-only
    too) and resuming its training from the zip each say so in one line naming the file and
    what to do, and the pickle's code never runs."""
    from trailtrack.train import instances

    marker = tmp_path / "the-pth-ran-code"
    folder = _instance(tmp_path / "run" / "instance-00", learner, npz=False)
    _with_pickled_code(folder / "model.zip", marker)
    converted = CliRunner().invoke(main, ["train-convert", str(tmp_path / "run")])
    line = _one_line_error(converted, folder / "model.zip")
    assert "policy.pth" in line and "could run code" in line and ".npz policies" in line
    assert not (folder / "model.npz").exists()
    trusted = CliRunner().invoke(main, ["evaluate", "--policy", str(folder), "--trust-pickle",
                                        "--trials", "20", "--no-progress"])
    assert "could run code" in _one_line_error(trusted, folder / "model.zip")
    # an old run (a checkpoint.zip, no resume.npz) resumed by 'trailtrack train'
    options = ["--instances", "1", "--episodes", "4", "--agents", "4", "--time-limit", "10",
               "--workers", "1", "--no-progress"]
    configs = []
    with monkeypatch.context() as patch:  # the configuration these options make
        patch.setattr(instances, "train_instances",
                      lambda config, *a, **k: configs.append(config) or [{"recent_success": 0}])
        CliRunner().invoke(main, ["train", *options, "--out", str(tmp_path / "unused")])
    old = tmp_path / "old-run" / "instance-00"
    old.mkdir(parents=True)
    write_json(old / "config.json", configs[0].to_json())
    write_json(old / "state.json", {"episodes": 2, "timesteps": 64, "done": False,
                                    "best_success": None})
    (old / "progress.csv").write_text("episode,return,length,success\n0,1.0,32,0\n"
                                      "1,2.0,32,1\n")
    learner[0].save(old / "checkpoint.zip")
    _with_pickled_code(old / "checkpoint.zip", marker)
    resumed = CliRunner().invoke(main, ["train", *options, "--out", str(old.parent)])
    line = _one_line_error(resumed, old / "checkpoint.zip")
    assert "could run code" in line and "delete the instance folder" in line
    assert not marker.exists()
