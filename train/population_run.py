"""Training instances of the study's trainer as one population (:mod:`train.population`):
their batches collected in one batched environment, their updates one batched computation,
each instance's files in its own folder as :func:`train.ppo.train_instance` writes them.

An instance's folder holds ``config.json``, ``observation.json``, ``progress.csv`` (one row per
episode taken into a batch: episode, return, length, success), ``state.json``, its policy as
data (``checkpoint.npz`` while it trains, ``model.npz`` at the end, ``best.npz``: the
checkpoint with the highest success over its last 1000 episodes; :mod:`train.weights`), and,
while it trains, ``resume.npz``: its weights, Adam's moments and step count, its deviation,
threshold and episodes, written at the first batch boundary after every
``checkpoint_episodes`` episodes, atomically, as the checkpoint's commit point. Between
batches an instance has no episode in flight (those started past a batch's last are dropped
and drawn again from their seeds), so a killed run resumes to the uninterrupted one bit for
bit, whichever instances share its population then.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from trailtrack.core.records import write_json
from trailtrack.core.validation import ParameterError
from trailtrack.train import resume
from trailtrack.train.population import Learner, Population, Round, collect, update
from trailtrack.train.ppo import (
    DAMAGED,
    LIVE,
    TrainConfig,
    make_env,
    observation_record,
    open_instance,
    read_rows,
    saved_scale,
    use_one_core,
    write_rows,
)
from trailtrack.train.weights import PolicyWeights

FORMAT, VERSION = "trailtrack-population-resume", 1

MAX_BYTES = 16 * 2**20
"""The most an instance's resume file may declare (its weights and moments take 60 kB)."""


def train_population(configs: list[TrainConfig], folders: list[str | Path],
                     device: str = "cpu") -> list[dict]:
    """Train (or resume, or skip if finished) the instances of ``configs`` (the study's
    trainer; equal but for their seeds) into ``folders``, as one population on ``device``
    (torch's); returns each one's state, as :func:`train.ppo.train_instance` does."""
    first = configs[0]
    _check(configs)
    use_one_core()  # populations run side by side
    folders = [Path(f) for f in folders]
    states = [open_instance(config, folder)
              for config, folder in zip(configs, folders, strict=True)]
    live = [i for i, state in enumerate(states) if not state["done"]]
    if not live:
        return states
    configs, folders = [configs[i] for i in live], [folders[i] for i in live]
    width = first.n_envs
    scales = {saved_scale(f) if (f / "observation.json").exists() else None for f in folders}
    env = make_env(replace(first, n_envs=len(live) * width),
                   next(iter(scales)) if len(scales) == 1 else None)
    for folder in folders:
        if not (folder / "observation.json").exists():
            write_json(folder / "observation.json", observation_record(env))
    scale = getattr(env, "scale", None)
    settings = first.ppo
    population = Population([c.seed for c in configs], env.observation_space.shape[0],
                            settings.learning_rate, device)
    learners, rows = [], []
    for i, (config, folder) in enumerate(zip(configs, folders, strict=True)):
        learner, state = _resume(population, i, config, folder, states[live[i]])
        states[live[i]] = state
        learners.append(learner)
        rows.append(read_rows(folder / "progress.csv", learner.episodes))
    slots = [width] * len(live)
    due = [len(r) // first.checkpoint_episodes for r in rows]
    while not all(states[j]["done"] for j in live):
        round_ = collect(env, population, learners, slots, settings.fixed_std,
                         settings.batch_size, first.episodes)
        update(population, round_.batch, round_.std, settings)
        for i, (config, folder) in enumerate(zip(configs, folders, strict=True)):
            state = states[live[i]]
            if state["done"]:
                continue
            rows[i].extend([e.index, round(e.total, 6), e.length, int(e.success)]
                           for e in round_.episodes[i])
            slots[i] = _slots(round_, i, width, settings.batch_size)
            done = learners[i].episodes >= config.episodes
            if done or len(rows[i]) // config.checkpoint_episodes > due[i]:
                due[i] = len(rows[i]) // config.checkpoint_episodes
                _checkpoint(population, i, learners[i], rows[i], state, folder, scale,
                            settings.n_epochs, done)
            recent = [r[3] for r in rows[i][-100:]]
            if not done:
                write_json(folder / LIVE, {"episodes": len(rows[i]), "success":
                                           float(np.mean(recent)) if recent else None})
    return states


def _check(configs: list[TrainConfig]) -> None:
    from trailtrack.flows.named import SEEDED_FIELDS

    first = configs[0]
    if first.ppo.trainer != "study":
        raise ParameterError("a population trains with the study's trainer only "
                             "(ppo trainer=study)")
    if first.agent != "unicycle":
        raise ParameterError("the study's trainer trains the unicycle only (the batched "
                             "environment); train the fish with trainer=stable-baselines3")
    if any(replace(c, seed=first.seed) != first for c in configs):
        raise ParameterError("the instances of a population differ in more than their seeds")
    if first.flow in SEEDED_FIELDS and len(configs) > 1:
        raise ParameterError(f"{first.flow} is drawn from each instance's seed: train its "
                             "instances one per population")


def _resume(population: Population, i: int, config: TrainConfig, folder: Path,
            state: dict) -> tuple[Learner, dict]:
    """Instance ``i``'s learner, and its weights in the population, from ``resume.npz`` if
    it stopped mid-run, else new."""
    path = folder / "resume.npz"
    anneal = config.ppo.fixed_std
    if not path.exists():
        state.update(episodes=0, timesteps=0, action_std=anneal.start,
                     std_threshold=anneal.threshold)
        return Learner(config.seed, anneal.start, anneal.threshold), state
    try:
        header, arrays = resume.read_file(path, (FORMAT, VERSION), MAX_BYTES)
        population.load_instance_state(i, arrays)
        learner = Learner(**header["learner"])
        if learner.seed != config.seed:
            raise ValueError(f"it is the resume of seed {learner.seed}, not {config.seed}")
        return learner, header["state"]
    except resume.READ_ERRORS as error:
        raise ParameterError(f"{path} is damaged ({error}); {DAMAGED}") from None


def _slots(round_: Round, i: int, width: int, samples: int) -> int:
    """The agents instance ``i`` runs its next episodes on: about as many episodes as a batch
    takes, one more, and at most ``width`` (the results do not depend on it; the time a round
    takes and the episodes dropped at its end do)."""
    lengths = [e.length for e in round_.episodes[i]]
    if not lengths:
        return width
    return int(min(width, math.ceil(samples / np.mean(lengths)) + 1))


def policy_weights(population: Population, i: int, scale: float | None,
                   std: float) -> PolicyWeights:
    """Instance ``i``'s actor and critic as a policy file's tensors, under stable-baselines3's
    names (its fixed deviation as ``log_std``), the actor's mean squashed by ``tanh``."""
    tensors: dict[str, np.ndarray] = {}
    for net, hidden, head in ((population.actor, "policy_net", "action_net"),
                              (population.critic, "value_net", "value_net")):
        layers = net.layers(i)
        names = [f"mlp_extractor.{hidden}.{2 * k}" for k in range(len(layers) - 1)] + [head]
        for name, (weight, bias) in zip(names, layers, strict=True):
            tensors[f"{name}.weight"], tensors[f"{name}.bias"] = weight, bias
    tensors["log_std"] = np.array([math.log(std)], np.float32)
    return PolicyWeights(tensors, "tanh", population.actor.weights[0].shape[1], scale,
                         np.array([-1.0]), np.array([1.0]), action_activation="tanh")


def _checkpoint(population: Population, i: int, learner: Learner, rows: list[list],
                state: dict, folder: Path, scale: float | None, epochs: int,
                done: bool) -> None:
    """Write instance ``i``'s progress, policies and (mid-run) resume file, then its state."""
    write_rows(folder / "progress.csv", rows)
    recent = float(np.mean([r[3] for r in rows[-1000:]])) if rows else 0.0
    targets = ["model" if done else "checkpoint"]
    if rows and (state["best_success"] is None or recent > state["best_success"]):
        targets.append("best")
        state.update(best_success=recent, best_episode=len(rows))
    policy = policy_weights(population, i, scale, learner.std)
    for name in targets:
        policy.save(folder / f"{name}.npz")
    state.update(episodes=len(rows), timesteps=int(sum(r[2] for r in rows)), done=done,
                 recent_success=recent, action_std=learner.std, std_threshold=learner.threshold,
                 updates=int(population.optimizer.steps[i]) // epochs)
    if done:
        write_json(folder / "state.json", state)
        for leftover in ("checkpoint.npz", "resume.npz", LIVE):
            (folder / leftover).unlink(missing_ok=True)
        return
    header = {"state": state,
              "learner": {"seed": learner.seed, "std": learner.std,
                          "threshold": learner.threshold, "episodes": learner.episodes,
                          "window": learner.window}}
    resume.write_file(folder / "resume.npz", (FORMAT, VERSION), header,
                      population.instance_state(i))
    write_json(folder / "state.json", state)
