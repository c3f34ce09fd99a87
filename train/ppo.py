"""PPO training of trail-following policies (docs/science.md section 4) with stable-baselines3.

Actor and critic are separate MLPs with hidden layers 64 and 32 (tanh); the observation is the
two sensor readings ``(s_head, s_tail)`` at ``+-0.25 L``, compressed as ``asinh(s / s0)``
(:mod:`train.observation`), the action the turn rate scaled to ``[-1, 1]``; episodes start at
a random position, heading and wake phase and earn the progress toward the source plus the
terminal bonus (:mod:`tasks.trail`). For speed the unicycles live in the batched environment
(:class:`train.batched_env.BatchedTrailEnv`), which gives the suite task's episodes; the fish
(``agent="fish"``) trains on the suite's fish task through its Gymnasium adapter, observing its
joint angles and velocities too and acting on the joint targets. Settings naming the study's own
trainer (:data:`train.settings.STUDY_PPO`) train as a population instead
(:mod:`train.population_run`), into the same files; :func:`train.instances.train_one` trains one
instance on either.

One instance writes into its own folder: ``config.json`` (every parameter),
``observation.json`` (the readings' scale ``s0``), ``progress.csv`` (one row per finished
episode: episode, return, length, success), a checkpoint with ``state.json`` at the first
rollout boundary after every ``checkpoint_episodes`` episodes, at the end the final policy, and
TensorBoard logs in ``tensorboard/`` when tensorboard is installed; every file is written
atomically, and a killed instance resumes from its last checkpoint (``resume.npz``,
:mod:`train.resume`) to the episodes and policy of an uninterrupted run. Each policy is two
files: ``NAME.npz``, its weights as data (:mod:`train.weights`), which is what trailtrack
reads, and ``NAME.zip``, the SB3 learner with its optimiser's state, for SB3 users
(``PPO.load``) and for resuming runs from before resume files (its weights only, never its
pickles): ``checkpoint``, ``model`` (final) and ``best``, the checkpoint with the highest
success over its last 1000 episodes (``state.json``: ``best_success``, ``best_episode``):
PPO's progress is not monotone, and in the foil wake a policy can learn a rule within a few
thousand episodes and lose it over the next twenty thousand.
"""

from __future__ import annotations

import csv
import json
import pickle
import zipfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from trailtrack.core.constants import DT, OMEGA, SPEED
from trailtrack.core.records import atomic_path, read_record, write_json
from trailtrack.train import resume, weights

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv
from trailtrack.core.validation import ParameterError, choice, swimming_speed, turn_rate
from trailtrack.core.validation import seed as check_seed
from trailtrack.swimmer.agent import AGENTS
from trailtrack.train.settings import AnnealedStd, PPOSettings

SIGNALS = 2
"""The version of the sensed quantities' definitions: in runs before version 2 (whose config
holds no ``signals``), ``vorticity`` was the magnitude ``|omega|``, now ``vorticity-magnitude``;
since, ``vorticity`` is signed. Loading an older config renames its quantity accordingly."""


@dataclass(frozen=True)
class TrainConfig:
    """One training instance: the task, the budget and the learner. ``agent`` is the body:
    the unicycle (batched environment) or the three-link fish (the suite's fish task through
    its Gymnasium adapter, ``n_envs`` of them side by side)."""

    agent: str = "unicycle"
    flow: str = "traveling-wave"
    quantity: str = "speed"
    reading: str = "transverse"
    offsets: tuple[float, ...] = (0.25, -0.25)
    omega: float = OMEGA
    speed: float = SPEED
    dt: float = DT
    time_limit: float = 100.0
    episodes: int = 30_000
    n_envs: int = 256
    seed: int = 0
    checkpoint_episodes: int = 1000
    observation: str = "asinh"
    ppo: PPOSettings = field(default_factory=PPOSettings)
    protocol: str = "text"
    """The protocol whose domain, episode starts and blank-reading rule the episodes follow
    (:data:`dynamics.protocol.PROTOCOLS`; :func:`train_run` also takes its decision step and
    episode length)."""
    signals: int = SIGNALS
    """The definitions of the sensed quantities the run was made with (:data:`SIGNALS`)."""
    test_omega: float | None = None
    """The turn rate the run's policies act at when evaluated, rendered or classified (None:
    ``omega``, the one they trained at): the study trains at 5 and tests at 3."""

    @property
    def policy_omega(self) -> float:
        """The turn rate the run's policies act at (:attr:`test_omega`, else :attr:`omega`)."""
        return self.omega if self.test_omega is None else self.test_omega

    def __post_init__(self) -> None:
        from trailtrack.dynamics.rules import check_timing

        check_timing(self.dt, self.time_limit)
        turn_rate(self.omega)
        if self.test_omega is not None:
            turn_rate(self.test_omega)
        swimming_speed(self.speed)
        check_seed(self.seed)
        for name in ("episodes", "n_envs", "checkpoint_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"{name} must be a whole number >= 1 (got {value!r})")

    def to_json(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, data: Any, source: str = "config.json") -> TrainConfig:
        """The configuration ``data`` (read from ``source``) describes; anything that is no
        such configuration is a one-line :class:`ParameterError` naming the key at fault."""
        try:
            return cls._from_json(data, source)
        except (TypeError, ValueError, KeyError) as error:
            raise ParameterError(f"{source} is not a training configuration of 'trailtrack "
                                 f"train' ({error})") from None

    @classmethod
    def _from_json(cls, data: Any, source: str) -> TrainConfig:
        if not isinstance(data, dict):
            raise TypeError(f"a JSON object is needed, not {type(data).__name__}")
        unknown = sorted(set(data) - {f.name for f in fields(cls)})
        if unknown:
            raise KeyError(f"unknown keys {', '.join(unknown)}")
        for key in ("quantity", "offsets", "ppo"):
            if key not in data:
                raise KeyError(f"no {key!r}")
        if not isinstance(data["ppo"], dict):
            raise TypeError(f"'ppo' must be an object, not {type(data['ppo']).__name__}")
        if not isinstance(data["offsets"], list) or not all(
                isinstance(o, int | float) and not isinstance(o, bool) for o in data["offsets"]):
            raise TypeError(f"'offsets' must be a list of numbers (got {data['offsets']!r})")
        data = dict(data)
        data.setdefault("observation", "raw")  # runs from before observations were compressed
        data.setdefault("agent", "unicycle")
        data.setdefault("protocol", "text")  # runs from before the protocols were named
        if data.setdefault("signals", 1) == 1 and data["quantity"] == "vorticity":
            data["quantity"] = "vorticity-magnitude"  # what "vorticity" meant then
        data["signals"] = SIGNALS
        data["offsets"] = tuple(data["offsets"])
        ppo = dict(data["ppo"])
        if ppo.get("fixed_std") is not None:
            ppo["fixed_std"] = AnnealedStd(**ppo["fixed_std"])
        data["ppo"] = PPOSettings(**ppo)
        return cls(**data)


MODELS = ("final", "best")
"""The policies an instance keeps: its final one (``model``, or its last checkpoint while it
trains), and its best (``best``, the checkpoint with the highest success over its last 1000
episodes)."""


def make_env(config: TrainConfig, scale: float | None = None):
    """The training environment of ``config`` (a ``VecEnv`` of ``n_envs`` agents), its readings
    compressed (:mod:`train.observation`) with ``scale``, by default the field's."""
    from trailtrack.flows.named import build_field
    from trailtrack.swimmer.sensors import make_sensors
    from trailtrack.tasks.observation import OBSERVATIONS, reading_scale
    from trailtrack.train.observation import CompressedReadings

    choice("agent", config.agent, AGENTS)
    choice("observation", config.observation, OBSERVATIONS)
    from trailtrack.dynamics.protocol import named_protocol

    rules = named_protocol(config.protocol)
    field_ = rules.field(build_field(config.flow, seed=config.seed,
                                     duration=config.time_limit * 1.05 + 2))
    sensors = make_sensors(field_, config.quantity, config.reading, config.offsets)
    env = _fish_envs(config, field_, sensors) if config.agent == "fish" else \
        _unicycle_env(config, field_, sensors, rules)
    if config.observation == "raw":
        return env
    if scale is None:
        scale = reading_scale(field_, config.quantity, config.reading)
    return CompressedReadings(env, scale, len(sensors))


_VEC_ENV_OPTIONS = ("quantity", "reading", "offsets", "omega", "speed", "dt", "time_limit",
                    "observation", "protocol")


def make_vec_env(task: str = "traveling_wave", n_envs: int = 256, *, agent: str = "unicycle",
                 seed: int = 0, **options) -> VecEnv:
    """The training environment of a suite task (either spelling: ``traveling_wave``,
    ``foil-re5000-st0.25``) as a stable-baselines3 ``VecEnv`` of ``n_envs`` agents, seeded with
    ``seed``: for the unicycle the batched environment (every agent stepped by the evaluator's
    compiled kernels), for the fish ``n_envs`` suite tasks side by side. Actions: the
    unicycle's turn rate scaled to ``[-1, 1]``, the fish's joint targets as its task bounds
    them; observations: the readings, compressed unless ``observation="raw"`` (then a fish's
    joint state). ``options`` are
    :class:`TrainConfig`'s: ``quantity`` (default the field's), ``reading``, ``offsets``,
    ``omega``, ``speed``, ``dt`` and ``time_limit`` (periods T), ``observation``, ``protocol``.
    """
    from trailtrack.flows.named import field_name
    from trailtrack.swimmer.agent import default_quantity, default_reading

    unknown = sorted(set(options) - set(_VEC_ENV_OPTIONS))
    if unknown:
        raise ParameterError(f"make_vec_env takes no option {', '.join(unknown)}; it takes "
                             f"{', '.join(_VEC_ENV_OPTIONS)}")
    flow = field_name(task)
    options.setdefault("quantity", default_quantity(flow))
    options.setdefault("reading", default_reading(flow))
    env = make_env(TrainConfig(agent=agent, flow=flow, n_envs=n_envs, seed=seed,
                               **{k: tuple(v) if k == "offsets" else v
                                  for k, v in options.items()}))
    env.seed(seed)
    return env


def _unicycle_env(config: TrainConfig, field_, sensors, rules):
    from trailtrack.train.batched_env import BatchedTrailEnv

    return BatchedTrailEnv(field_, sensors, config.n_envs, omega=config.omega,
                           speed=config.speed, dt=config.dt, time_limit=config.time_limit,
                           starts=rules.training, hold_when_blank=rules.hold_when_blank)


def _fish_envs(config: TrainConfig, field_, sensors):
    """``n_envs`` fish tasks in one field, each in the Gymnasium adapter with episode stats;
    their observations are the readings, then the joint angles and velocities."""
    from stable_baselines3.common.monitor import Monitor

    from trailtrack.tasks import fish
    from trailtrack.tasks.gym import DmControlEnv
    from trailtrack.train.fish_envs import FishEnvs

    def make():  # seeded through the VecEnv's seed(), as the batched environment is
        # the joint targets as the task bounds them, the readings as they are (make_env
        # compresses them for every body alike)
        return Monitor(DmControlEnv(fish.make_environment(field_, sensors,
                                                          time_limit=config.time_limit),
                                    normalize_actions=False, observation="raw"))

    return FishEnvs([make] * config.n_envs)


def observation_record(env) -> dict:
    """What ``observation.json`` records of ``env``'s observations (see :func:`make_env`)."""
    scale = getattr(env, "scale", None)
    return {"observation": "raw" if scale is None else "asinh", "scale": scale}


def action_bounds(config: TrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of the actions the policies of ``config`` give: the unicycle's turn rate in
    ``[-1, 1]`` (times Omega), the fish's joint targets as its model bounds them."""
    if config.agent == "fish":
        from trailtrack.tasks.fish import joint_target_bounds

        return joint_target_bounds()
    return np.array([-1.0]), np.array([1.0])


def saved_scale(folder: str | Path) -> float | None:
    """The readings' scale an instance learned with (``observation.json``); None for raw
    readings, and for runs from before readings were compressed (they have no such file)."""
    record = Path(folder) / "observation.json"
    return read_record(record, DAMAGED)["scale"] if record.exists() else None


def new_model(config: TrainConfig, env, tensorboard_log: str | None = None):
    """An untrained PPO learner of ``config`` on ``env`` (actor and critic 64 x 32, tanh),
    logging to TensorBoard in ``tensorboard_log`` when given."""
    import torch
    from stable_baselines3 import PPO

    p = config.ppo
    batch = min(p.batch_size, p.n_steps * config.n_envs)  # at most one rollout's samples
    log_std = p.log_std_init if p.fixed_std is None else float(np.log(p.fixed_std.start))
    model = PPO("MlpPolicy", env, learning_rate=p.learning_rate, n_steps=p.n_steps,
               batch_size=batch, n_epochs=p.n_epochs, gamma=p.gamma,
               gae_lambda=p.gae_lambda, clip_range=p.clip_range, ent_coef=p.ent_coef,
               vf_coef=p.vf_coef, seed=config.seed, verbose=0,
               max_grad_norm=float("inf") if p.max_grad_norm is None else p.max_grad_norm,
               device="cpu", tensorboard_log=tensorboard_log, policy_kwargs={
                   "net_arch": {"pi": [64, 32], "vf": [64, 32]},
                   "activation_fn": torch.nn.Tanh, "log_std_init": log_std})
    if p.fixed_std is not None:
        hold_std(model, p.fixed_std.start)
    return model


def hold_std(model, std: float) -> None:
    """Set the policy's action deviation to ``std`` and keep it out of the optimisation."""
    model.policy.log_std.requires_grad_(False)
    model.policy.log_std.data.fill_(float(np.log(std)))


COLUMNS = ("episode", "return", "length", "success")


def tensorboard_folder(folder: Path) -> str | None:
    """Where an instance logs for TensorBoard: ``folder/tensorboard`` when tensorboard is
    installed (``pip install trailtrack[tensorboard]``), nowhere otherwise."""
    import importlib.util

    return str(folder / "tensorboard") if importlib.util.find_spec("tensorboard") else None


def read_rows(path: Path, keep: int) -> list[list]:
    """The first ``keep`` episodes of ``progress.csv``; a damaged row is a one-line error."""
    if not path.exists():
        return []
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))[1:keep + 1]
    try:
        return [[int(e), float(r), int(n), int(s)] for e, r, n, s in rows]
    except ValueError as error:  # a row of other length or a value that is no number
        raise ParameterError(f"{path} is damaged ({error}); {DAMAGED}") from None


def write_rows(path: Path, rows: list[list]) -> None:
    with atomic_path(path, suffix=".csv") as tmp, tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows(rows)


def use_one_core() -> None:
    """Run this process's numba and torch on one thread each. numba first: its OpenMP pool
    can be torch's, and its first parallel region (the readings' scale samples 20,000 points)
    would give torch every core again; two instances, each with every core, spin in OpenMP
    barriers (docs/notes/training.md)."""
    import numba
    import torch

    numba.set_num_threads(1)
    torch.set_num_threads(1)


LIVE = ".live.json"
"""An instance's episodes so far and the success of its last 100, rewritten after each rollout
while it trains and removed when it ends: what the run's progress bar reads."""

DAMAGED = "delete the instance folder to train it again from its start"
"""How to recover an instance whose records are damaged: they cannot be resumed from."""


def _resume(model, env, folder: Path, state: dict) -> tuple[bool, dict]:
    """Put ``model`` and ``env`` where the instance in ``folder`` stopped, if it did: from
    ``resume.npz`` the learner, its streams and its agents, exactly; from a run's
    ``checkpoint.zip`` of before resume files the learner alone (its tensors: the pickled
    entries of a zip can run code), its agents starting new episodes. Returns whether it
    resumed, and the instance's state."""
    checkpoint, resume_path = folder / "checkpoint.zip", folder / "resume.npz"
    if resume_path.exists():
        return True, resume.load(resume_path, model, env, DAMAGED)
    if not (checkpoint.exists() and state["episodes"] > 0):
        return False, state
    try:  # SB3 reads the zip's tensors with torch's weights-only loader, never its data
        model.set_parameters(str(checkpoint), exact_match=True, device="cpu")
    except pickle.UnpicklingError as error:  # pickles more than tensors: code, maybe
        raise weights.refused_pickle(checkpoint, error, DAMAGED) from None
    except (zipfile.BadZipFile, KeyError, ValueError, TypeError, RuntimeError, EOFError,
            AssertionError) as error:
        raise ParameterError(f"{checkpoint} is damaged ({error}); {DAMAGED}") from None
    model.num_timesteps = state["timesteps"]
    return True, state


def open_instance(config: TrainConfig, folder: Path) -> dict:
    """The state of the instance in ``folder`` (``state.json``; new: none done), its
    ``config.json`` written, or checked against ``config``."""
    folder.mkdir(parents=True, exist_ok=True)
    config_path, state_path = folder / "config.json", folder / "state.json"
    if config_path.exists():
        if TrainConfig.from_json(read_record(config_path, DAMAGED)) != config:
            raise ParameterError(f"{folder} holds a run with other parameters; choose another "
                                 "--out or delete it")
    else:
        write_json(config_path, config.to_json())
    # best_success None: no best policy yet; a run begun before best policies were kept
    # (no such key) keeps none, since the best of its earlier checkpoints is gone
    if state_path.exists():
        return read_record(state_path, DAMAGED)
    return {"episodes": 0, "timesteps": 0, "done": False, "best_success": None}


def train_instance(config: TrainConfig, folder: str | Path, progress: bool = False) -> dict:
    """Train (or resume, or skip if finished) one instance into ``folder``; returns its
    state: episodes, timesteps, done, and the success rate of its last 1000 episodes."""
    if config.ppo.trainer != "stable-baselines3":
        raise ParameterError(f"train_instance runs stable-baselines3; the {config.ppo.trainer} "
                             "trainer's instances train with train.instances.train_one")
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.utils import ConstantSchedule

    use_one_core()  # instances run side by side
    folder = Path(folder)
    state = open_instance(config, folder)
    if state["done"]:
        return state
    observation_path = folder / "observation.json"
    if observation_path.exists():  # the scale the network learned with, whatever the field
        env = make_env(config, saved_scale(folder))
    else:
        env = make_env(config)
        write_json(observation_path, observation_record(env))
    checkpoint, resume_path = folder / "checkpoint.zip", folder / "resume.npz"
    model = new_model(config, env, tensorboard_folder(folder))
    resumed, state = _resume(model, env, folder, state)
    rows = read_rows(folder / "progress.csv", state["episodes"])
    annealed = config.ppo.fixed_std
    if annealed is not None:
        state.setdefault("action_std", annealed.start)
        state.setdefault("std_threshold", annealed.threshold)
        hold_std(model, state["action_std"])

    def save_checkpoint(done: bool) -> None:
        write_rows(folder / "progress.csv", rows)
        recent = float(np.mean([r[3] for r in rows[-1000:]])) if rows else 0.0
        targets = ["model" if done else "checkpoint"]
        if rows and "best_success" in state and (state["best_success"] is None
                                                 or recent > state["best_success"]):
            targets.append("best")
            state.update(best_success=recent, best_episode=len(rows))
        policy = weights.from_model(model, getattr(env, "scale", None))
        for name in targets:
            with atomic_path(folder / f"{name}.zip", suffix=".zip") as tmp:
                model.save(tmp)
            policy.save(folder / f"{name}.npz")
        state.update(episodes=len(rows), timesteps=int(model.num_timesteps), done=done,
                     recent_success=recent)
        if not done:
            resume.save(resume_path, model, env, state)  # the checkpoint's commit point
        write_json(folder / "state.json", state)

    class Bookkeeping(BaseCallback):
        due = False  # a checkpoint, at the next rollout boundary

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info and len(rows) < config.episodes:
                    e = info["episode"]
                    rows.append([len(rows), round(e["r"], 6), e["l"], int(info["success"])])
                    self.logger.record_mean("rollout/success_rate", float(info["success"]))
                    if annealed is not None and len(rows) % annealed.window == 0:
                        state["action_std"], state["std_threshold"] = annealed.next(
                            state["action_std"], state["std_threshold"],
                            [r[1] for r in rows[-annealed.window:]])
                    self.due |= len(rows) % config.checkpoint_episodes == 0
            return len(rows) < config.episodes

        def _on_rollout_start(self) -> None:
            # after the update: a rollout is sampled and trained on with one deviation
            if annealed is not None:
                hold_std(self.model, state["action_std"])
            if self.due:  # between rollouts, where the learner's state is whole
                save_checkpoint(False)
                self.due = False

        def _on_rollout_end(self) -> None:
            recent = [r[3] for r in rows[-100:]]
            write_json(folder / LIVE, {"episodes": len(rows),
                                       "success": float(np.mean(recent)) if recent else None})
            # annealed over episodes, which SB3's schedules (over timesteps) cannot see
            p = config.ppo
            if p.final_learning_rate is not None:
                done = min(len(rows) / config.episodes, 1.0)
                self.model.lr_schedule = ConstantSchedule(
                    p.learning_rate + (p.final_learning_rate - p.learning_rate) * done)

    model.learn(total_timesteps=10**12, callback=Bookkeeping(), tb_log_name="ppo",
                reset_num_timesteps=not resumed, progress_bar=False)
    save_checkpoint(True)
    for leftover in (checkpoint, checkpoint.with_suffix(".npz"), resume_path, folder / LIVE):
        leftover.unlink(missing_ok=True)
    return state
