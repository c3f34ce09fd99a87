"""Many independent training instances of one configuration (``trailtrack train``): their
seeds, folders and run record, run in parallel worker processes or as Ray tasks
(:func:`core.pool.worker_pool`); one instance is :func:`train.ppo.train_instance`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailtrack.core.records import read_json, read_record, write_json
from trailtrack.core.validation import ParameterError, choice
from trailtrack.swimmer.agent import AGENTS
from trailtrack.train.population_run import train_population
from trailtrack.train.ppo import LIVE, TrainConfig, train_instance
from trailtrack.train.settings import PPO_PRESETS

__all__ = ["N_ENVS", "train_instances", "train_one", "train_run"]


def train_instances(config: TrainConfig, instances: int, out: str | Path,
                    workers: int | None = None, progress: bool = True,
                    restart: bool = False, ray: str | None = None,
                    device: str = "cpu") -> list[dict]:
    """Train ``instances`` independent instances (seeds ``config.seed + i``) into
    ``out/instance-NN`` in parallel worker processes (default: one per core), or as Ray tasks
    given a Ray address ``ray`` (:func:`core.pool.worker_pool`; ``out`` must then be a folder
    every worker sees); finished instances are kept, interrupted ones resume (``restart``: an
    earlier run's ``run.json`` and instance folders are deleted first, and every instance
    starts over). With the study's trainer the instances are split into one population per
    worker (:func:`train.population_run.train_population`, on torch's ``device``), which
    gives each instance what it would learn alone."""
    import shutil
    from concurrent.futures import FIRST_COMPLETED, wait
    from dataclasses import replace

    from tqdm.auto import tqdm

    from trailtrack.core.pool import check_ray, parallel_slots, worker_pool

    check_ray(ray, workers)
    if instances < 1:
        raise ParameterError(f"instances must be at least 1 (got {instances})")
    check_device(device, config)
    out = Path(out)
    jobs = {i: replace(config, seed=config.seed + i) for i in range(instances)}
    folders = {i: out / f"instance-{i:02d}" for i in jobs}
    run_path = out / "run.json"
    if restart:
        run_path.unlink(missing_ok=True)
        for folder in out.glob("instance-[0-9][0-9]*"):
            shutil.rmtree(folder)
    if run_path.exists() and TrainConfig.from_json(
            read_record(run_path, "delete it")["config"]) != config:
        raise ParameterError(f"{out} holds a run with other parameters; choose another --out "
                             "or delete it")  # before anything of it is overwritten
    write_json(run_path, {"config": config.to_json(), "instances": instances,
                          "seeds": [c.seed for c in jobs.values()]})
    states: dict[int, dict] = {}
    with worker_pool(workers, ray, tasks=instances) as pool, \
            tqdm(total=instances * config.episodes, desc="train", unit="episode",
                 disable=not progress) as bar:
        if config.ppo.trainer == "study":
            futures = {pool.submit(train_population, [jobs[i] for i in group],
                                   [folders[i] for i in group], device): group
                       for group in populations(config, instances, parallel_slots(pool))}
        else:
            futures = {pool.submit(train_instance, jobs[i], folders[i]): [i] for i in jobs}
        waiting = set(futures)
        while waiting:
            finished, waiting = wait(waiting, timeout=2.0, return_when=FIRST_COMPLETED)
            for future in finished:
                result = future.result()
                states.update(zip(futures[future], result if isinstance(result, list)
                                  else [result], strict=True))
            if progress:
                _show(bar, [states.get(i) or _live(folders[i]) for i in jobs])
    return [states[i] for i in sorted(states)]


def train_one(config: TrainConfig, folder: str | Path) -> dict:
    """Train (or resume, or skip if finished) one instance into ``folder`` on its trainer:
    :func:`train.ppo.train_instance`, or the study's as a population of one."""
    if config.ppo.trainer == "study":
        return train_population([config], [folder])[0]
    return train_instance(config, folder)


def populations(config: TrainConfig, instances: int, slots: int) -> list[list[int]]:
    """The instances' split into populations, one per worker (``slots`` at once), in
    consecutive runs of seeds; one instance each in a field drawn from its seed."""
    from trailtrack.flows.named import SEEDED_FIELDS

    if config.flow in SEEDED_FIELDS:
        return [[i] for i in range(instances)]
    return [group.tolist() for group in np.array_split(np.arange(instances),
                                                       min(slots, instances))]


def check_device(device: str, config: TrainConfig) -> None:
    """A one-line error, before any worker starts, for a torch device the run cannot use."""
    import torch

    if device == "cpu":
        return
    if config.ppo.trainer != "study":
        raise ParameterError(f"--device {device}: stable-baselines3's trainer runs on the "
                             "cpu here; the study's trainer (--ppo-preset study) takes a device")
    try:
        kind = torch.device(device).type
    except RuntimeError as error:
        raise ParameterError(f"--device: {error} (cpu, cuda or cuda:N)") from None
    if kind != "cuda" or not torch.cuda.is_available():
        raise ParameterError(f"--device {device}: no such torch device here (torch "
                             f"{torch.__version__}, CUDA available: "
                             f"{torch.cuda.is_available()}); use cpu")


def _live(folder: Path) -> dict:
    """An instance's progress as it trains (:data:`train.ppo.LIVE`), else as it last
    committed (``state.json``), else none yet."""
    for name in (LIVE, "state.json"):
        try:
            record = read_json(folder / name)
        except (OSError, ValueError):  # not yet written, or being replaced
            continue
        if isinstance(record, dict):
            return record
    return {}


def _show(bar, records: list[dict]) -> None:
    """Episodes over all instances, and the mean success of the instances' recent episodes."""
    bar.n = sum(int(r.get("episodes", 0)) for r in records)
    rates = [r.get("success", r.get("recent_success")) for r in records]
    rates = [float(x) for x in rates if isinstance(x, int | float)]
    bar.set_postfix_str(f"success {np.mean(rates):.0%} ({len(rates)} instances)" if rates
                        else "", refresh=False)
    bar.refresh()


N_ENVS = {"unicycle": 256, "fish": 8}
"""Agents stepped together in one instance unless told: unicycles in the batched environment,
fish side by side."""


def train_run(out: str | Path, *, instances: int = 20, workers: int | None = None,
              progress: bool = True, agent: str = "unicycle", flow: str = "traveling-wave",
              quantity: str | None = None, reading: str | None = None,
              n_envs: int | None = None, ppo_preset: str = "trailtrack", ppo: dict | None = None,
              protocol: str = "text", time_limit: float | None = None,
              omega: float | None = None, observation: str | None = None,
              restart: bool = False, ray: str | None = None, device: str = "cpu",
              **config) -> list[dict]:
    """``trailtrack train``: :func:`train_instances` of the :class:`TrainConfig` of these
    options (the rest of its fields in ``config``; ``ppo`` the :class:`PPOSettings` that differ
    from the preset ``ppo_preset`` of :data:`PPO_PRESETS`; the sensed quantity and reading
    default as in the task suite, ``n_envs``, the turn rate ``omega`` trained at and the
    ``observation`` as the preset; the decision step and, unless given, the episode
    ``time_limit`` (periods T) the ``protocol``'s). An unknown field is refused before any
    worker starts; ``restart``, ``ray`` and ``device`` as :func:`train_instances`."""
    from dataclasses import replace

    from trailtrack.dynamics.protocol import named_protocol
    from trailtrack.flows.named import build_field
    from trailtrack.swimmer.agent import default_quantity, default_reading

    choice("agent", agent, AGENTS)
    choice("PPO preset", ppo_preset, tuple(PPO_PRESETS))
    rules = named_protocol(protocol)
    if agent == "fish" and rules.name != "text":
        raise ParameterError("the fish trains under the text protocol only (the suite's fish "
                             "task draws its own starts); drop --protocol")
    preset = PPO_PRESETS[ppo_preset]
    settings = replace(preset.ppo, **ppo or {})
    if agent == "fish" and settings.trainer == "study":
        raise ParameterError("the study's trainer trains the unicycle only (the batched "
                             "environment); train the fish with --ppo trainer=stable-baselines3")
    field_ = build_field(flow)  # a clear error for an unknown field, before any worker starts
    timing = {} if rules.name == "text" else {"dt": rules.dt_periods(field_)}
    config = TrainConfig(agent=agent, flow=flow, quantity=quantity or default_quantity(flow),
                         reading=reading or default_reading(flow),
                         n_envs=n_envs or preset.n_envs or N_ENVS[agent], ppo=settings,
                         protocol=protocol, omega=preset.omega if omega is None else omega,
                         test_omega=preset.test_omega,
                         observation=observation or preset.observation,
                         time_limit=rules.episode_periods(field_) if time_limit is None
                         else time_limit, **timing, **config)
    return train_instances(config, instances, out, workers, progress, restart, ray, device)
