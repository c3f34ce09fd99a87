"""A training instance's state at a rollout boundary, as data, so that a killed instance resumes
to the same episodes, bit for bit, as one never interrupted.

After PPO's update and before its next rollout, what a learner does next depends on its
network and optimiser (their tensors), the random streams that sample its actions (torch's) and
shuffle its minibatches (numpy's global one; Python's too, for safety), the observations and
episode starts it acts on next, its step count, and its environment's own state (every agent's
pose, clock, delay line and stream of starts: ``get_state`` / ``set_state`` of
:class:`train.batched_env.BatchedTrailEnv` and :class:`train.fish_envs.FishEnvs`). :func:`save`
writes them with the instance's bookkeeping (``state.json``'s entries) as one ``.npz`` of
arrays and a JSON header, atomically: the file is the commit point of a checkpoint, so a kill
before it leaves the last one whole. :func:`load` reads it without pickles. The optimiser's
state round-trips through ``state_dict``, so its moments and step counts are the saved ones
exactly.
"""

from __future__ import annotations

import json
import random
import zipfile
from pathlib import Path

import numpy as np

from trailtrack.core.archives import open_arrays, write_arrays
from trailtrack.core.records import parse_json
from trailtrack.core.validation import ParameterError

FORMAT, VERSION = "trailtrack-resume", 1

MAX_BYTES = 512 * 2**20
"""The most a resume file may declare: a learner of a few thousand weights and the state of a
few thousand agents need well under a megabyte."""


READ_ERRORS = (OSError, ValueError, KeyError, TypeError, RuntimeError, EOFError,
               zipfile.BadZipFile)
"""What reading a damaged resume file raises (its caller makes it one line)."""


def write_file(path: str | Path, kind: tuple[str, int], header: dict,
               arrays: dict[str, np.ndarray]) -> None:
    """Write a resume file of ``kind`` (format, version): ``header`` as JSON beside
    ``arrays``, atomically."""
    header = {"format": kind[0], "version": kind[1], **header}
    write_arrays(path, {"header": np.array(json.dumps(header)), **arrays})


def read_file(path: str | Path, kind: tuple[str, int], limit: int
              ) -> tuple[dict, dict[str, np.ndarray]]:
    """The header and arrays of the resume file of ``kind`` at ``path`` (at most ``limit``
    bytes, read without pickles); one of :data:`READ_ERRORS` if it is damaged or another
    kind."""
    with open_arrays(path, limit, "resume", ValueError) as archive:
        arrays = {name: archive[name] for name in archive.files}
    header = parse_json(str(arrays.pop("header")))
    if (header.get("format"), header.get("version")) != kind:
        raise ValueError(f"it is not a {kind[0]} file of version {kind[1]}")
    return header, arrays


def base_env(env):
    """The environment under ``env``'s ``VecEnvWrapper`` layers."""
    while hasattr(env, "venv"):
        env = env.venv
    return env


def save(path: str | Path, model, env, state: dict) -> None:
    """Write ``model``'s learner, the random streams, the next observations and ``env``'s
    state, with the instance's bookkeeping ``state``, to ``path`` (``.npz``), atomically."""
    import torch

    arrays = {f"policy/{k}": v.detach().cpu().numpy() for k, v in
              model.policy.state_dict().items()}
    optimiser = model.policy.optimizer.state_dict()
    for index, moments in optimiser["state"].items():
        for key, value in moments.items():
            arrays[f"optimizer/{index}/{key}"] = value.detach().cpu().numpy()
    arrays.update({f"env/{k}": np.asarray(v) for k, v in base_env(env).get_state().items()})
    _, keys, position, has_gauss, cached = np.random.get_state()  # noqa: NPY002 (SB3 shuffles with it)
    python = random.getstate()
    arrays.update({"random/torch": torch.get_rng_state().numpy(), "random/numpy": keys,
                   "random/python": np.array(python[1], np.int64),
                   "last_obs": np.asarray(model._last_obs),
                   "last_episode_starts": np.asarray(model._last_episode_starts)})
    header = {"state": state,
              "timesteps": int(model.num_timesteps), "updates": int(model._n_updates),
              "optimizer_groups": optimiser["param_groups"],
              "numpy_random": [int(position), int(has_gauss), float(cached)],
              "python_random": [python[0], python[2]]}
    write_file(path, (FORMAT, VERSION), header, arrays)


def load(path: str | Path, model, env, recovery: str) -> dict:
    """Restore what :func:`save` wrote to ``path`` into ``model`` and ``env`` (built as the
    run built them) and return the bookkeeping state; a damaged file is one line, naming it
    and ``recovery``."""
    import torch

    path = Path(path)
    try:
        header, arrays = read_file(path, (FORMAT, VERSION), MAX_BYTES)
        policy = {k.removeprefix("policy/"): torch.from_numpy(v) for k, v in arrays.items()
                  if k.startswith("policy/")}
        model.policy.load_state_dict(policy)
        moments: dict[int, dict] = {}
        for name, value in arrays.items():
            if name.startswith("optimizer/"):
                _, index, key = name.split("/")
                moments.setdefault(int(index), {})[key] = torch.from_numpy(value)
        model.policy.optimizer.load_state_dict({"state": moments,
                                                "param_groups": header["optimizer_groups"]})
        base_env(env).set_state({k.removeprefix("env/"): v for k, v in arrays.items()
                                 if k.startswith("env/")})
        position, has_gauss, cached = header["numpy_random"]
        np.random.set_state(  # noqa: NPY002 (SB3 shuffles with the legacy global stream)
            ("MT19937", arrays["random/numpy"], position, has_gauss, cached))
        version, gauss = header["python_random"]
        random.setstate((version, tuple(int(v) for v in arrays["random/python"]), gauss))
        torch.set_rng_state(torch.from_numpy(arrays["random/torch"]))
        model._last_obs = arrays["last_obs"]
        model._last_episode_starts = arrays["last_episode_starts"]
        model.num_timesteps, model._n_updates = header["timesteps"], header["updates"]
        return header["state"]
    except READ_ERRORS as error:
        raise ParameterError(f"{path} is damaged ({error}); {recovery}") from None
