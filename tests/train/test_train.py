"""PPO training instances: files, checkpoints, and resuming a killed run."""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.train import weights
from trailtrack.train.policy import policy_label
from trailtrack.train.ppo import TrainConfig, train_instance
from trailtrack.train.settings import PPOSettings

TINY = TrainConfig(episodes=60, checkpoint_episodes=20, n_envs=16, time_limit=20.0)


def _rows(folder):
    with (folder / "progress.csv").open() as handle:
        return list(csv.DictReader(handle))


FISH = TrainConfig(agent="fish", episodes=8, checkpoint_episodes=2, n_envs=2, time_limit=3.0,
                   ppo=PPOSettings(n_steps=32))
"""A fish run of a few rollouts: MuJoCo's state, the task's and the adapter's go in its
checkpoints."""


def _killed_mid_run(config: TrainConfig, folder: Path, kill_at: float) -> dict:
    """Train into ``folder`` in a spawned process and SIGKILL it ``kill_at`` seconds after its
    first checkpoint; returns the bookkeeping it had committed. Where the run ends before the
    kill (a fast machine), it starts over from scratch with a quarter of the delay."""
    from trailtrack.train.instances import train_one

    context = multiprocessing.get_context("spawn")
    resume = folder / "resume.npz"
    for _ in range(4):
        shutil.rmtree(folder, ignore_errors=True)
        worker = context.Process(target=train_one, args=(config, folder))
        worker.start()
        deadline = time.monotonic() + 240
        while not resume.exists():  # the first checkpoint, then a moment after it
            assert worker.is_alive() and time.monotonic() < deadline, "no checkpoint written"
            time.sleep(0.05)
        time.sleep(kill_at)
        worker.kill()
        worker.join()
        # the checkpoint's commit point is resume.npz: state.json follows it, so a kill right
        # after the commit can leave none; the bookkeeping the resume continues is the file's
        if resume.exists():
            with np.load(resume, allow_pickle=False) as archive:
                state = json.loads(str(archive["header"]))["state"]
            if state["episodes"] < config.episodes:
                return state
        kill_at /= 4  # the run ended (or was ending) before the kill: kill sooner
    pytest.fail("every run ended before its kill")


@pytest.mark.parametrize(("preset", "kill_at"), [("default", 0.0), ("default", 0.6),
                                                 ("fish", 0.2)])
def test_an_instance_killed_at_any_moment_resumes_to_the_uninterrupted_run_bit_for_bit(
        tmp_path, preset, kill_at):
    from trailtrack.train.instances import train_one

    config = {"default": TINY, "fish": FISH}[preset]  # the study's: test_population_run.py
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    uninterrupted = train_one(config, whole)
    state = _killed_mid_run(config, killed, kill_at)
    final = train_one(config, killed)
    assert final == uninterrupted and final["done"] and final["episodes"] == config.episodes
    for name in ("progress.csv", "state.json", "config.json", "observation.json", "model.npz",
                 "best.npz"):
        assert (killed / name).read_bytes() == (whole / name).read_bytes(), name
    assert config.checkpoint_episodes <= state["episodes"] < config.episodes  # mid-run
    for leftover in ("checkpoint.zip", "checkpoint.npz", "resume.npz"):
        assert not (killed / leftover).exists()
    episodes = [int(r["episode"]) for r in _rows(killed)]
    assert episodes == list(range(config.episodes))  # nothing lost, nothing twice
    # best: the checkpoint with the highest success over its last (up to) 1000 episodes
    success = np.array([int(r["success"]) for r in _rows(killed)])
    k = final["best_episode"]
    assert final["best_success"] == pytest.approx(success[max(0, k - 1000):k].mean())
    assert train_one(config, killed) == final  # a finished instance is not trained again


def test_the_learning_rate_anneals_over_the_episode_budget(tmp_path):
    from dataclasses import replace

    from stable_baselines3 import PPO

    from trailtrack.train.settings import PPOSettings

    def last_rate(config, name):
        train_instance(config, tmp_path / name)
        model = PPO.load(tmp_path / name / "model.zip", device="cpu")
        return model.policy.optimizer.param_groups[0]["lr"]  # that of the last update

    rate = PPOSettings().learning_rate
    assert last_rate(TINY, "constant") == pytest.approx(rate)
    annealed = replace(TINY, ppo=PPOSettings(final_learning_rate=0.0))
    # the last update comes after more than half of the 60 episodes and before the last one
    assert rate / 60 <= last_rate(annealed, "annealed") < rate / 2
    with pytest.raises(ParameterError, match="final_learning_rate must be >= 0"):
        PPOSettings(final_learning_rate=-1e-4)


def test_an_instance_keeps_torch_on_one_core_after_numba_runs_in_parallel():
    """Side by side instances must not each take every core (their OpenMP threads spin)."""
    import subprocess
    import sys

    script = ("import torch\n"
              "from train.ppo import TrainConfig, make_env, use_one_core\n"
              "use_one_core()\n"
              "torch.tanh(torch.ones(100_000))  # torch's threads in use, as PPO's would be\n"
              "make_env(TrainConfig(n_envs=4))  # samples 20,000 points: a parallel region\n"
              "print(torch.get_num_threads())\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=300, env={**os.environ, "NUMBA_NUM_THREADS": "2"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[-1] == "1"


class _Rule:
    """A hand-made policy with stable-baselines3's predict: a = sign * sgn(s_tail)."""

    def __init__(self, sign: float, noise: float = 0.0):
        self.sign, self.noise = sign, noise

    def predict(self, observation, deterministic=True):
        tail = observation[:, 1]
        return (self.sign * np.sign(tail) + self.noise * observation[:, 0])[:, None], None


def test_classification_of_hand_made_rules():
    from trailtrack.train.classify import classify, policy_map

    excitatory = policy_map(_Rule(+1.0), scale=6.3)
    inhibitory = policy_map(_Rule(-1.0), scale=6.3)
    assert excitatory.tail_response == pytest.approx(40 / 41, rel=1e-9)  # s_tail = 0 row: 0
    assert classify(excitatory.tail_response, converged=True) == "excitatory"
    assert classify(inhibitory.tail_response, converged=True) == "inhibitory"
    # a head-only policy does not respond to the tail; an unconverged one is not classed
    head_only = policy_map(_Rule(0.0, noise=0.1), scale=6.3)
    assert classify(head_only.tail_response, converged=True) == "neither"
    assert classify(excitatory.tail_response, converged=False) == "unconverged"


def _hand_made_instance(folder, sign: float, success: np.ndarray,
                        best: tuple[float, float] | None = None):
    """A training instance whose PPO actor is the saturated rule a = sign * sgn(s_tail) and
    whose learning curve has the given successes; ``best``: (sign, success) of its best.zip."""
    import torch

    from trailtrack.core.records import write_json
    from trailtrack.train.ppo import make_env, new_model, observation_record

    config = TrainConfig(episodes=success.size, n_envs=4, time_limit=10.0)
    env = make_env(config)
    model = new_model(config, env)
    first, second = (m for m in model.policy.mlp_extractor.policy_net
                     if isinstance(m, torch.nn.Linear))

    def rule(sign: float) -> None:
        with torch.no_grad():
            for layer in (first, second, model.policy.action_net):
                layer.weight.zero_()
                layer.bias.zero_()
            first.weight[0, 1] = 20.0  # the tail reading: the observation is (s_head, s_tail)
            second.weight[0, 0] = 20.0
            model.policy.action_net.weight[0, 0] = sign

    folder.mkdir(parents=True)
    rule(sign)
    model.save(folder / "model.zip")
    weights.from_model(model, env.scale).save(folder / "model.npz")
    if best is not None:
        rule(best[0])
        model.save(folder / "best.zip")
        weights.from_model(model, env.scale).save(folder / "best.npz")
        write_json(folder / "state.json", {"episodes": success.size, "done": True,
                                           "best_success": best[1], "best_episode": 1000})
    write_json(folder / "config.json", config.to_json())
    write_json(folder / "observation.json", observation_record(env))
    with (folder / "progress.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["episode", "return", "length", "success"])
        writer.writerows([i, 1.0, 100, int(s)] for i, s in enumerate(success))


def test_the_report_counts_converged_instances_and_their_rules(tmp_path):
    from click.testing import CliRunner

    from trailtrack.cli import main

    rng = np.random.default_rng(0)
    learned = rng.random(3000) < np.linspace(0.3, 0.95, 3000)  # ends at ~93 % success
    lost = np.concatenate([rng.random(1500) < 0.95, rng.random(1500) < 0.5])  # learned, lost
    _hand_made_instance(tmp_path / "run" / "instance-00", +1.0, learned)
    _hand_made_instance(tmp_path / "run" / "instance-01", -1.0, learned)
    _hand_made_instance(tmp_path / "run" / "instance-02", +1.0, lost)
    out = tmp_path / "report.json"
    result = CliRunner().invoke(main, ["train-report", str(tmp_path / "run"), "--json", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert report["convergence_fraction"] == pytest.approx(2 / 3)
    assert report["ever_converged_fraction"] == 1.0  # instance-02 converged, then lost it
    assert report["excitatory_fraction"] == report["inhibitory_fraction"] == 0.5
    ex, inh, collapsed = report["instances"]
    assert (ex["class"], inh["class"], collapsed["class"]) == (
        "excitatory", "inhibitory", "unconverged")
    assert ex["tail_response"] > 0.9 and inh["tail_response"] < -0.9  # the rules' maps
    assert collapsed["recent_success"] == pytest.approx(lost[-1000:].mean())
    assert collapsed["peak_success"] > 0.9 > collapsed["recent_success"]
    assert "| speed | traveling-wave | final | 3 | 67% | 50% | 50% |" in report["table"]
    assert (tmp_path / "run" / "report.png").stat().st_size > 10_000
    # with nothing converged the rules' fractions are undefined, not zero
    result = CliRunner().invoke(main, ["train-report", str(tmp_path / "run"), "--converged",
                                       "0.99", "--json", str(out)])
    report = json.loads(out.read_text())
    assert report["convergence_fraction"] == 0 and report["excitatory_fraction"] is None
    assert "| 0% | - | - |" in report["table"]
    # the best policies: instance-02 kept the inhibitory rule it had learned
    best = ["train-report", str(tmp_path / "run"), "--model", "best", "--json", str(out)]
    result = CliRunner().invoke(main, best)
    assert result.exit_code != 0 and "keeps no best policy" in result.output
    for k, sign in enumerate((+1.0, -1.0)):
        shutil.rmtree(tmp_path / "run" / f"instance-0{k}")
        _hand_made_instance(tmp_path / "run" / f"instance-0{k}", sign, learned, (sign, 0.93))
    shutil.rmtree(tmp_path / "run" / "instance-02")
    _hand_made_instance(tmp_path / "run" / "instance-02", +1.0, lost, (-1.0, 0.95))
    result = CliRunner().invoke(main, best)
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert report["model"] == "best" and report["convergence_fraction"] == 1.0
    assert [i["class"] for i in report["instances"]] == ["excitatory", "inhibitory",
                                                          "inhibitory"]
    assert report["instances"][2]["policy_success"] == 0.95
    assert report["instances"][2]["recent_success"] < 0.6  # where its learning curve ended
    assert (tmp_path / "run" / "report-best.png").exists()
    # and the evaluator takes a policy file
    result = CliRunner().invoke(main, ["evaluate", "--policy", str(tmp_path / "run" /
                                       "instance-02" / "best.zip"), "--trials", "100",
                                       "--time-limit", "20", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert policy_label(tmp_path / "run" / "instance-02") == "instance-02"
    assert policy_label(tmp_path / "run" / "instance-02" / "best.zip") == "instance-02/best.zip"


def test_a_saved_policy_reloads_to_the_same_actions_and_evaluates(tmp_path):
    from click.testing import CliRunner
    from stable_baselines3 import PPO

    from trailtrack.cli import main
    from trailtrack.train.policy import policy_swimmer
    from trailtrack.train.ppo import make_env

    config = TrainConfig(episodes=20, checkpoint_episodes=10, n_envs=8, time_limit=10.0)
    folder = tmp_path / "instance-00"
    train_instance(config, folder)
    model = PPO.load(folder / "model.zip", env=make_env(config), device="cpu")
    _, swimmer = policy_swimmer(folder)
    readings = np.random.default_rng(1).normal(0.0, 3.0, (500, 2)).astype(np.float32)
    scale = json.loads((folder / "observation.json").read_text())["scale"]
    assert scale == pytest.approx(0.444, rel=0.02)  # a tenth of the median gradient A k / sqrt 2
    expected, _ = model.predict(np.arcsinh(readings / scale), deterministic=True)
    np.testing.assert_allclose(swimmer.controller(readings),
                               3.0 * np.clip(expected[:, 0], -1, 1), atol=1e-5)
    out = tmp_path / "policy.json"
    result = CliRunner().invoke(main, ["evaluate", "--policy", str(folder), "--trials", "200",
                                       "--time-limit", "20", "--json", str(out),
                                       "--no-progress"])
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["n_trials"] == 200 and 0.0 <= record["success_rate"] <= 1.0
    assert record["parameters"]["field"]["name"] == "traveling-wave"  # its training field
    # and trailtrack render plays it
    picture = tmp_path / "policy.png"
    result = CliRunner().invoke(main, ["render", "--field", "traveling_wave", "--policy",
                                       str(folder), "--seconds", "1", "--out", str(picture),
                                       "--no-progress"])
    assert result.exit_code == 0, result.output
    assert picture.stat().st_size > 1000


def test_a_short_training_run_learns_to_follow_the_wave(tmp_path):
    """A few hundred thousand steps take the policy from chance to nearly every start (how
    soon varies with the seed: seeds 1 and 2 pass 80 % of training episodes within 400
    episodes, seed 0 after about 700)."""
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.flows.traveling_wave import TravelingWave
    from trailtrack.swimmer.agent import Swimmer
    from trailtrack.train.policy import PolicyController, policy_swimmer
    from trailtrack.train.ppo import make_env, new_model

    config = TrainConfig(episodes=600, checkpoint_episodes=300, seed=1)
    train_instance(config, tmp_path / "run")
    _, trained = policy_swimmer(tmp_path / "run")
    env = make_env(config)
    untrained = Swimmer(PolicyController(weights.from_model(new_model(config, env), env.scale),
                                         config.omega), trained.sensors, config.speed)
    wave = TravelingWave()
    trials = protocol_trials(wave).subset(300, seed=3)
    before, after = (evaluate(wave, swimmer, trials, time_limit=50.0, compiled=False,
                              progress=False).success_rate for swimmer in (untrained, trained))
    assert after >= 0.8 and after > before + 0.3, (before, after)
    # the actor in the compiled rollout decides as torch does, but for float rounding at a
    # decision's edge
    many = protocol_trials(wave).subset(2000, seed=4)
    compiled, reference = (evaluate(wave, swimmer, many, time_limit=50.0, progress=False)
                           for swimmer in (trained, _torch_swimmer(trained)))
    assert (compiled.parameters["kernel"], reference.parameters["kernel"]) == (
        "compiled", "stepwise")
    assert np.mean(compiled.outcome == reference.outcome) >= 0.999


def _torch_swimmer(swimmer):
    """``swimmer`` with its policy's actor run by torch (float32), as it was trained."""
    import torch

    from trailtrack.swimmer.agent import Swimmer

    policy = swimmer.controller
    layers = []
    for weight, bias in policy.weights.actor:
        linear = torch.nn.Linear(*weight.shape)
        linear.weight.data = torch.tensor(weight.T, dtype=torch.float32)
        linear.bias.data = torch.tensor(bias, dtype=torch.float32)
        layers += [linear, torch.nn.Tanh()]
    actor = torch.nn.Sequential(*layers[:-1])

    class TorchPolicy:
        n_inputs, omega = policy.n_inputs, policy.omega

        def __call__(self, readings):
            inputs = np.arcsinh(np.asarray(readings, np.float32) / np.float32(policy.scale))
            with torch.no_grad():
                mean = actor(torch.from_numpy(inputs.astype(np.float32)))[:, 0].numpy()
            return self.omega * np.clip(mean.astype(np.float64), -1.0, 1.0)

    return Swimmer(TorchPolicy(), swimmer.sensors, swimmer.speed)


def test_fish_training_runs_end_to_end_and_render_plays_its_policy(tmp_path):
    from click.testing import CliRunner
    from stable_baselines3 import PPO

    from trailtrack.cli import main
    from trailtrack.tasks import suite
    from trailtrack.tasks.gym import flatten_observation
    from trailtrack.tasks.observation import compress
    from trailtrack.train.policy import fish_actor

    run = tmp_path / "fish"
    result = CliRunner().invoke(main, ["train", "--agent", "fish", "--instances", "1",
                                       "--episodes", "4", "--agents", "2", "--time-limit", "3",
                                       "--workers", "1", "--out", str(run), "--no-progress"])
    assert result.exit_code == 0, result.output
    folder = run / "instance-00"
    assert len(_rows(folder)) == 4 and (folder / "model.zip").exists()
    config, act = fish_actor(folder)
    assert config.agent == "fish"
    model = PPO.load(folder / "model.zip", device="cpu")  # the test's own file
    assert model.observation_space.shape == (6,)  # two readings, two angles, two velocities
    env = suite.load("fish", "traveling_wave", task_kwargs={"offsets": config.offsets,
                                                            "random": 1})
    observation = flatten_observation(env.reset().observation)
    scale = json.loads((folder / "observation.json").read_text())["scale"]
    seen = observation.copy()
    seen[:2] = compress(seen[:2], scale)
    expected, _ = model.predict(seen, deterministic=True)
    np.testing.assert_allclose(act(observation), expected, atol=1e-6)
    picture = tmp_path / "fish.png"
    result = CliRunner().invoke(main, ["render", "--agent", "fish", "--field", "traveling_wave",
                                       "--policy", str(folder), "--seconds", "0.5", "--out",
                                       str(picture), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert picture.stat().st_size > 1000
    result = CliRunner().invoke(main, ["train-report", str(run)])
    assert result.exit_code != 0 and "trained the fish" in result.output
    result = CliRunner().invoke(main, ["render", "--policy", str(folder), "--out",
                                       str(tmp_path / "wrong.png"), "--no-progress"])
    assert result.exit_code != 0 and "--agent fish" in result.output


def test_training_logs_to_tensorboard_when_it_is_installed(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    config = TrainConfig(episodes=40, checkpoint_episodes=40, n_envs=16, time_limit=10.0)
    train_instance(config, tmp_path / "instance-00")
    logs = sorted((tmp_path / "instance-00" / "tensorboard").rglob("events.out.tfevents.*"))
    assert logs, "no TensorBoard events were written"
    events = EventAccumulator(str(logs[0].parent))
    events.Reload()
    success = events.Scalars("rollout/success_rate")
    assert success and all(0.0 <= s.value <= 1.0 for s in success)
    assert "rollout/ep_rew_mean" in events.Tags()["scalars"]


@pytest.mark.parametrize(("setting", "message"), [
    ("foo=1", "KEY one of trainer, learning_rate"), ("n_steps=abc", "n_steps takes an integer"),
    ("n_steps=0", "n_steps must be > 0"), ("gamma=1.5", "gamma must be in [0, 1]"),
    ("trainer=sb4", "unknown trainer 'sb4'"),
    ("trainer=study", "the study's trainer takes gae_lambda=1.0")])
def test_bad_ppo_settings_are_refused_before_training(setting, message, tmp_path):
    from click.testing import CliRunner

    from trailtrack.cli import main

    result = CliRunner().invoke(main, ["train", "--ppo", setting, "--out", str(tmp_path / "r")])
    assert result.exit_code != 0 and message in result.output
    assert not (tmp_path / "r").exists()


def test_a_run_from_before_signed_vorticity_keeps_sensing_the_magnitude():
    """Configs written before ``signals`` 2 meant ``|omega|`` by ``vorticity``: loading one
    renames its quantity, so an old policy is evaluated on what it was trained on."""
    from trailtrack.train.ppo import SIGNALS, TrainConfig

    old = {k: v for k, v in TrainConfig(quantity="vorticity").to_json().items() if k != "signals"}
    assert TrainConfig.from_json(old).quantity == "vorticity-magnitude"
    assert TrainConfig.from_json({**old, "quantity": "pressure"}).quantity == "pressure"
    new = TrainConfig(quantity="vorticity")
    assert TrainConfig.from_json(new.to_json()) == new and new.signals == SIGNALS


def test_the_study_rule_lowers_the_deviation_after_good_windows_and_resets_it_after_losing_ones():
    from trailtrack.train.settings import AnnealedStd

    rule = AnnealedStd()
    assert rule.next(0.4, 20.0, [25.0] * 100) == pytest.approx((0.39, 20.5))
    assert rule.next(0.4, 20.0, [19.0] * 100) == (0.4, 20.0)  # below the threshold: kept
    assert rule.next(0.1, 20.0, [25.0] * 100) == (0.1, 20.0)  # at the floor: kept
    assert rule.next(0.2, 20.0, [-1.0] * 100) == (0.4, 20.0)  # losing: back to the start


def test_stable_baselines3_holds_the_studys_deviation_out_of_the_optimisation_and_anneals_it(
        tmp_path):
    from dataclasses import replace

    from stable_baselines3 import PPO

    from trailtrack.train.settings import STUDY_PPO, AnnealedStd

    # a threshold every window passes unless its returns sum below zero
    rule = AnnealedStd(window=20, threshold=-100.0)
    study = replace(TINY, ppo=replace(STUDY_PPO, trainer="stable-baselines3", n_steps=32,
                                      batch_size=512, n_epochs=2, fixed_std=rule))
    state = train_instance(study, tmp_path / "study")
    returns = [float(r["return"]) for r in _rows(tmp_path / "study")]
    std, threshold = rule.start, rule.threshold
    sequence = [std]
    for lo in range(0, 60, 20):
        std, threshold = rule.next(std, threshold, returns[lo:lo + 20])
        sequence.append(std)
    assert state["action_std"] == pytest.approx(std)
    assert state["std_threshold"] == pytest.approx(threshold)
    held = float(np.exp(PPO.load(tmp_path / "study" / "model.zip", device="cpu")
                        .policy.log_std.item()))
    assert min(abs(held - s) for s in sequence) < 1e-6  # never moved by the optimiser
    assert TrainConfig.from_json(json.loads((tmp_path / "study" / "config.json")
                                            .read_text())) == study
    train_instance(TINY, tmp_path / "learned")
    learned = PPO.load(tmp_path / "learned" / "model.zip", device="cpu").policy.log_std.item()
    assert learned != pytest.approx(TINY.ppo.log_std_init, abs=1e-6)  # the default learns it


@pytest.mark.parametrize(("name", "content", "where"), [
    ("state.json", '{"episodes": 20, "timest', "state.json is damaged"),
    ("config.json", "\x00\x01", "config.json is damaged"),
    ("progress.csv", "episode,return,length,success\n0,1.5,100,1\n1,abc,100,0\n",
     "progress.csv is damaged"),
    ("checkpoint.zip", "PK\x03\x04 truncated", "checkpoint.zip is damaged"),
    ("resume.npz", "PK\x03\x04 truncated", "resume.npz is damaged"),
])
def test_a_damaged_record_of_an_instance_is_a_one_line_error_naming_it(tmp_path, name,
                                                                      content, where):
    from trailtrack.core.records import write_json

    folder = tmp_path / "instance-00"
    folder.mkdir()
    write_json(folder / "config.json", TINY.to_json())
    write_json(folder / "state.json", {"episodes": 2, "timesteps": 64, "done": False,
                                       "best_success": None})
    (folder / "progress.csv").write_text("episode,return,length,success\n0,1.0,32,0\n"
                                         "1,2.0,32,1\n")
    (folder / name).write_text(content)
    with pytest.raises(ParameterError, match=where) as error:
        train_instance(TINY, folder)
    message = str(error.value)
    assert "\n" not in message and "delete the instance folder" in message


def test_a_run_with_other_parameters_is_refused_before_its_record_is_touched(tmp_path):
    from dataclasses import replace

    from trailtrack.core.records import write_json
    from trailtrack.train.instances import train_instances

    write_json(tmp_path / "run.json", {"config": TINY.to_json(), "instances": 1, "seeds": [0]})
    before = (tmp_path / "run.json").read_text()
    with pytest.raises(ParameterError, match="holds a run with other parameters"):
        train_instances(replace(TINY, omega=2.0), 1, tmp_path, progress=False)
    assert (tmp_path / "run.json").read_text() == before


def test_the_progress_bar_counts_the_episodes_of_every_instance_and_their_success(tmp_path,
                                                                                   capsys):
    """The bar counts episodes over all instances as they train (each instance's ``.live.json``,
    removed when it ends), not finished instances: with 20 instances, 0/20 for hours."""
    from dataclasses import replace

    from trailtrack.train.instances import train_instances
    from trailtrack.train.ppo import LIVE

    config = replace(TINY, episodes=32, checkpoint_episodes=16)
    states = train_instances(config, 2, tmp_path, workers=1, progress=True)
    shown = capsys.readouterr().err.replace("\r", "\n").splitlines()
    final = [line for line in shown if line.startswith("train")][-1]
    assert f"{2 * config.episodes}/{2 * config.episodes}" in final and "episode" in final
    assert f"success {np.mean([s['recent_success'] for s in states]):.0%}" in final
    assert not any((tmp_path / f"instance-0{i}" / LIVE).exists() for i in range(2))


@pytest.mark.parametrize(("config", "says"), [
    ("no ppo", "no 'ppo'"),
    ("extra key", "unknown keys colour"),
    ("ppo list", "'ppo' must be an object"),
    ("offsets 5", "'offsets' must be a list of numbers"),
    ("bare number", "a JSON object is needed, not int"),
    ("folder", "is a folder"),
])
def test_a_config_json_that_is_no_training_configuration_is_one_line(tmp_path, config, says):
    """Every command that reads an instance's ``config.json`` (evaluate, robustness,
    train-report, train-convert) reads it through ``instance_config``."""
    from click.testing import CliRunner

    from trailtrack.cli import main

    folder = tmp_path / "run" / "instance-00"
    folder.mkdir(parents=True)
    (folder / "model.npz").write_bytes(b"")
    data = TINY.to_json()
    if config == "no ppo":
        del data["ppo"]
    elif config == "extra key":
        data["colour"] = "red"
    elif config == "ppo list":
        data["ppo"] = [1, 2]
    elif config == "offsets 5":
        data["offsets"] = 5
    elif config == "bare number":
        data = 5
    if config == "folder":
        (folder / "config.json").mkdir()
    else:
        (folder / "config.json").write_text(json.dumps(data))
    for command in (["evaluate", "--policy", str(folder), "--trials", "10"],
                    ["robustness", "--policy", str(folder), "--trials", "10",
                     "--out", str(tmp_path / "robust")],
                    ["train-report", str(tmp_path / "run")],
                    ["train-convert", str(tmp_path / "run")]):
        result = CliRunner().invoke(main, command)
        assert result.exit_code == 2, (command, result.output)
        assert says in result.output and "Traceback" not in result.output, (command,
                                                                           result.output)
