"""Many independent training instances of one configuration (``trailtrack train``): their
seeds, folders and run record, run in parallel worker processes or as Ray tasks
(:func:`core.pool.worker_pool`); one instance is :func:`train.ppo.train_instance`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailtrack.core.records import read_json, read_record, write_json
from trailtrack.core.validation import ParameterError, choice
from trailtrack.swimmer.agent import AGENTS
from trailtrack.train.ppo import LIVE, PPO_PRESETS, TrainConfig, train_instance

__all__ = ["N_ENVS", "train_instances", "train_run"]


def train_instances(config: TrainConfig, instances: int, out: str | Path,
                    workers: int | None = None, progress: bool = True,
                    restart: bool = False, ray: str | None = None) -> list[dict]:
    """Train ``instances`` independent instances (seeds ``config.seed + i``) into
    ``out/instance-NN`` in parallel worker processes (default: one per core), or as Ray tasks
    given a Ray address ``ray`` (:func:`core.pool.worker_pool`; ``out`` must then be a folder
    every worker sees); finished instances are kept, interrupted ones resume (``restart``: an
    earlier run's ``run.json`` and instance folders are deleted first, and every instance
    starts over)."""
    import shutil
    from concurrent.futures import FIRST_COMPLETED, wait
    from dataclasses import replace

    from tqdm.auto import tqdm

    from trailtrack.core.pool import check_ray, worker_pool

    check_ray(ray, workers)
    if instances < 1:
        raise ParameterError(f"instances must be at least 1 (got {instances})")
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
        futures = {pool.submit(train_instance, jobs[i], folders[i]): i for i in jobs}
        waiting = set(futures)
        while waiting:
            finished, waiting = wait(waiting, timeout=2.0, return_when=FIRST_COMPLETED)
            for future in finished:
                states[futures[future]] = future.result()
            if progress:
                _show(bar, [states.get(i) or _live(folders[i]) for i in jobs])
    return [states[i] for i in sorted(states)]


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
              restart: bool = False, ray: str | None = None, **config) -> list[dict]:
    """``trailtrack train``: :func:`train_instances` of the :class:`TrainConfig` of these
    options (the rest of its fields in ``config``; ``ppo`` the :class:`PPOSettings` that differ
    from the preset ``ppo_preset`` of :data:`PPO_PRESETS`; the sensed quantity and reading
    default as in the task suite, ``n_envs`` as the preset, else :data:`N_ENVS`; the decision
    step and, unless given, the episode ``time_limit`` (periods T) the ``protocol``'s). An
    unknown field is refused before any worker starts; ``restart`` and ``ray`` as
    :func:`train_instances`."""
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
    field_ = build_field(flow)  # a clear error for an unknown field, before any worker starts
    preset, preset_envs = PPO_PRESETS[ppo_preset]
    timing = {} if rules.name == "text" else {"dt": rules.dt_periods(field_)}
    settings = TrainConfig(agent=agent, flow=flow, quantity=quantity or default_quantity(flow),
                           reading=reading or default_reading(flow),
                           n_envs=n_envs or preset_envs or N_ENVS[agent],
                           ppo=replace(preset, **ppo or {}), protocol=protocol,
                           time_limit=rules.episode_periods(field_) if time_limit is None
                           else time_limit, **timing, **config)
    return train_instances(settings, instances, out, workers, progress, restart, ray)
