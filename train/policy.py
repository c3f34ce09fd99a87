"""A trained instance as a controller of the evaluator: its deterministic (mean) action."""

from __future__ import annotations

import pickle
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from trailtrack.core.constants import RENDER_FORMATS
from trailtrack.core.records import read_record
from trailtrack.core.validation import ParameterError, output_file, positive
from trailtrack.swimmer import Sensor, Swimmer
from trailtrack.swimmer.controllers import POLICY
from trailtrack.swimmer.network import actor_means, compilable, pack, policy_params
from trailtrack.tasks.observation import compress, compress_observation
from trailtrack.train import weights
from trailtrack.train.ppo import DAMAGED, TrainConfig, saved_scale
from trailtrack.train.weights import PolicyWeights


class PolicyController:
    """Readings ``(N, n_inputs)`` to turn rates ``(N,)``: the policy's mean action times
    Omega (the network acts in ``[-1, 1]``) on the readings compressed as in training (the
    weights' observation scale, see :mod:`tasks.observation`; None: raw). A one-action actor
    runs compiled, in single precision as torch runs it (:func:`swimmer.network.
    actor_means`), and has a compiled form (``code``, ``params``) that the evaluator runs in
    its kernel, deciding as this does; others run with numpy."""

    def __init__(self, weights: PolicyWeights, omega: float):
        self.weights, self.omega = weights, float(omega)
        self.n_inputs, self.scale = weights.observation_size, weights.observation_scale
        packed = pack(weights.actor)
        self._compiled = packed if compilable(packed[1]) else None
        self.code: int | None = None
        self.params: np.ndarray | None = None
        if self._compiled is not None:
            self.code = POLICY
            self.params = policy_params(self.omega, *self._compiled, self.scale or 0.0,
                                        weights.action_activation == "tanh")

    def mean_action(self, readings: np.ndarray) -> np.ndarray:
        """The actor's mean action, ``(N, 1)``, in the network's units."""
        readings = np.asarray(readings, dtype=np.float32)
        if self._compiled is None:
            return self.weights.mean_action(compress(readings, self.scale))
        flat, sizes = self._compiled
        return actor_means(np.ascontiguousarray(readings.reshape(len(readings), -1)), flat,
                           sizes, self.scale or 0.0,
                           self.weights.action_activation == "tanh")[:, None].astype(np.float64)

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        return self.omega * np.clip(self.mean_action(readings).reshape(-1), -1.0, 1.0)

    def predict(self, readings: np.ndarray, deterministic: bool = True):
        """stable-baselines3's ``predict`` on raw readings: the deterministic action in
        ``[-1, 1]`` (what :func:`train.classify.policy_map` reads)."""
        return np.clip(self.mean_action(readings), -1.0, 1.0), None

    def describe(self) -> dict:
        return {"name": "PPO policy", "omega": self.omega, "observation_scale": self.scale}


POLICIES = ("model", "checkpoint")
"""An instance folder's policy, in order of preference: its final one, else (while it
trains) its last checkpoint; ``best`` is named by its file (``INSTANCE/best.npz``)."""

def instance_files(policy: str | Path) -> tuple[Path, Path]:
    """``(folder, stem)`` of ``policy``: a training instance folder (its final policy, or its
    last checkpoint while it trains) or one of the policies in it, named with or without its
    suffix (``INSTANCE/best``, ``best.npz``, ``best.zip``); the policy is ``stem.npz``, its SB3
    learner ``stem.zip``."""
    policy = Path(policy)
    if policy.suffix in (".npz", ".zip") or not policy.is_dir():
        stem = policy.with_suffix("") if policy.suffix in (".npz", ".zip") else policy
        if stem.with_suffix(".npz").exists() or stem.with_suffix(".zip").exists():
            return stem.parent, stem
        raise ParameterError(f"{policy} is not a policy of 'trailtrack train' (no "
                             f"{stem.name}.npz or {stem.name}.zip)")
    for name in POLICIES:
        if (policy / f"{name}.npz").exists() or (policy / f"{name}.zip").exists():
            return policy, policy / name
    raise ParameterError(f"{policy} holds no trained policy (model.npz or checkpoint.npz); "
                         "point --policy at an instance folder of 'trailtrack train' or at a "
                         "policy in one (best.npz)")


def policy_label(policy: str | Path) -> str:
    """How records name a policy: its instance folder (``instance-03``), with the file when
    it is one of the instance's other policies (``instance-03/best.zip``)."""
    policy = Path(policy)
    return policy.name if policy.is_dir() else f"{policy.parent.name}/{policy.name}"


def instance_config(folder: Path) -> TrainConfig:
    """The :class:`TrainConfig` of an instance folder (its ``config.json``)."""
    config_path = folder / "config.json"
    if not config_path.exists():
        raise ParameterError(f"{folder} is not a training instance (no config.json)")
    return TrainConfig.from_json(read_record(config_path, DAMAGED))


def load_weights(policy: str | Path, trust_pickle: bool = False
                 ) -> tuple[TrainConfig, PolicyWeights]:
    """``(config, weights)`` of a training instance folder or of a policy in one: its
    ``.npz`` (:mod:`train.weights`), or, with ``trust_pickle``, the SB3 ``.zip`` of one
    that has none, through SB3's loader (which runs the code a zip carries)."""
    folder, stem = instance_files(policy)
    config = instance_config(folder)
    if stem.with_suffix(".npz").exists():
        return config, weights.load(stem.with_suffix(".npz"))
    zip_path = stem.with_suffix(".zip")
    if not trust_pickle:
        raise ParameterError(
            f"{zip_path} is a stable-baselines3 zip, whose pickled entries can run code, and "
            f"has no {stem.name}.npz beside it: convert the run with 'trailtrack train-convert "
            f"{folder.parent if folder.parent.name else folder}' (reads only its weights), or "
            "pass --trust-pickle if you made the file")
    from stable_baselines3 import PPO

    try:
        learner = PPO.load(zip_path, device="cpu")
    except pickle.UnpicklingError as error:  # its tensors, read weights-only even so
        raise weights.refused_pickle(zip_path, error, weights.NOT_WEIGHTS) from None
    except (ValueError, KeyError, OSError, zipfile.BadZipFile) as error:
        raise ParameterError(f"{zip_path} is not a policy saved by 'trailtrack train' "
                             f"({error})") from error
    return config, weights.from_model(learner, saved_scale(folder))


def load_controller(policy: str | Path, trust_pickle: bool = False
                    ) -> tuple[TrainConfig, PolicyController]:
    """``(config, controller)`` of a training instance folder (or of a policy in one): the
    policy on raw readings."""
    config, learned = load_weights(policy, trust_pickle)
    if config.agent == "unicycle" and (learned.observation_size != len(config.offsets)
                                       or learned.action_low.size != 1):
        raise ParameterError(f"{policy}: its network takes {learned.observation_size} inputs "
                             f"and gives {learned.action_low.size} actions, not the "
                             f"{len(config.offsets)} readings and one turn rate of its config")
    return config, PolicyController(learned, config.policy_omega)


def fish_actor(policy: str | Path, trust_pickle: bool = False):
    """``(config, act)`` of a fish training instance (or of a policy in one):
    ``act(observation)`` maps the fish task's flat observation (readings, joint angles and
    velocities) to the policy's deterministic joint targets (its mean action within the
    task's bounds, as SB3's ``predict(deterministic=True)``), the readings compressed as in
    training."""
    config, learned = load_weights(policy, trust_pickle)
    if config.agent != "fish":
        raise ParameterError(f"{policy} trained the {config.agent}, not the fish; render it "
                             f"with --agent {config.agent}")

    def act(observation: np.ndarray) -> np.ndarray:
        seen = compress_observation(np.asarray(observation, np.float32),
                                    learned.observation_scale, len(config.offsets))
        action = learned.mean_action(seen.reshape(1, -1)).reshape(-1)
        return np.clip(action, learned.action_low, learned.action_high)

    return config, act


def convert_instance(folder: str | Path) -> list[Path]:
    """Write the ``.npz`` of every SB3 ``.zip`` policy of an instance folder that lacks one
    (runs from before policies were stored as data), reading only the zips' weights
    (:func:`train.weights.from_state_dict`); returns the files written."""
    from trailtrack.train.ppo import action_bounds

    folder = Path(folder)
    config = instance_config(folder)
    low, high = action_bounds(config)
    written = []
    for name in (*POLICIES, "best"):
        zip_path, npz_path = folder / f"{name}.zip", folder / f"{name}.npz"
        if zip_path.exists() and not npz_path.exists():
            weights.from_state_dict(zip_path, saved_scale(folder), low, high).save(npz_path)
            written.append(npz_path)
    return written


def policy_swimmer(policy: str | Path, trust_pickle: bool = False
                   ) -> tuple[TrainConfig, Swimmer]:
    """The swimmer a training instance (or a policy in one) learned: its sensors, speed and
    policy."""
    config, controller = load_controller(policy, trust_pickle)
    if config.agent != "unicycle":
        raise ParameterError(f"{policy} trained the {config.agent}, not the unicycle that "
                             "the evaluator drives; render it with 'trailtrack render --agent "
                             f"{config.agent}'")
    sensors = tuple(Sensor(config.quantity, config.reading, o) for o in config.offsets)
    return config, Swimmer(controller, sensors, config.speed)


def policy_actor(policy: str | Path, agent: str, trust_pickle: bool = False
                 ) -> tuple[TrainConfig, Callable, dict]:
    """``(config, learned, task_kwargs)`` of a training instance (or a policy in one) for a
    suite task of ``agent``: the fish's actor on flat observations (:func:`fish_actor`) or
    the unicycle's swimmer (:func:`policy_swimmer`), and the task kwargs that give the task
    the sensors (and the unicycle's turn rate, speed and step) it was trained with."""
    if agent == "fish":
        config, learned = fish_actor(policy, trust_pickle)
        kwargs = {}
    else:
        config, learned = policy_swimmer(policy, trust_pickle)
        kwargs = {"omega": config.policy_omega, "speed": config.speed, "dt": config.dt}
    kwargs.update(quantity=config.quantity, reading=config.reading, offsets=config.offsets,
                  offset_units="L")
    return config, learned, kwargs


def suite_actor(env, agent: str, strategy: str = "excitatory",
                learned: Callable | None = None) -> Callable[[object], np.ndarray]:
    """The actor of a suite environment ``env`` of ``agent``: ``act(timestep)``, the action of
    a policy (``learned``, from :func:`policy_actor`) or else of the Braitenberg rule
    ``strategy`` (:func:`swimmer.controllers.rule_actor`) on the timestep's readings."""
    from trailtrack.swimmer.controllers import rule_actor

    if learned is not None and agent == "fish":
        from trailtrack.tasks.gym import flatten_observation

        return lambda timestep: learned(flatten_observation(timestep.observation))
    if learned is not None:
        return lambda timestep: learned.controller(timestep.observation["sensors"][None, :])
    rule = rule_actor(agent, strategy, env.task.omega if agent == "unicycle" else 1.0)
    return lambda timestep: rule(timestep.observation["sensors"], env.physics.data.time,
                                 env.control_timestep())


def render_episode(agent: str, flow: str, out: str | Path, *, strategy: str = "excitatory",
                   policy: str | Path | None = None, quantity: str | None = None,
                   reading: str | None = None, offset: float = -0.25,
                   offset_units: str = "L", show: str = "vorticity", camera: str = "tracking",
                   seconds: float = 20.0, seed: int = 0, progress: bool = True,
                   trust_pickle: bool = False) -> dict:
    """Render an episode of the suite task of the field ``flow`` (``flows.named`` spelling)
    with ``agent`` driven by the rule ``strategy`` on one sensor at ``offset`` (or by a trained
    ``policy`` with its own sensors) to ``out`` (:func:`tasks.render.render_rollout`; its
    figures). ``seconds`` of simulated time, in time units; the task suite's defaults for the
    sensed quantity and reading where None; ``trust_pickle`` as :func:`load_weights`."""
    from trailtrack.flows.named import suite_spelling
    from trailtrack.tasks import suite
    from trailtrack.tasks.render import render_rollout

    output_file("out", out, RENDER_FORMATS)  # before the wake loads or the rollout runs
    positive("seconds", seconds)
    task = suite_spelling(flow)
    if suite.FIELDS.get(task) != flow:
        raise ParameterError(f"render plays the suite's fields: {', '.join(suite.FIELDS.values())}"
                             f" (got {flow!r})")
    # the episode lasts the rendering (``seconds``, in time units as dm_control counts them);
    # the wake generated on first use, as every command generates it
    kwargs = {"random": seed, "offsets": (offset,), "offset_units": offset_units,
              "generate": True}
    if quantity:
        kwargs["quantity"] = quantity
    if reading:
        kwargs["reading"] = reading
    learned = None
    if policy is not None:
        _, learned, trained = policy_actor(policy, agent, trust_pickle)
        kwargs.update(trained)
    env = suite.load(agent, task, task_kwargs=kwargs,
                     environment_kwargs={"time_limit": seconds})
    act = suite_actor(env, agent, strategy, learned)
    return render_rollout(env, act, seconds, out, quantity=show, camera=camera,
                          progress=progress)
