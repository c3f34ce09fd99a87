"""Policies as data: a trained network's weights in a pickle-free ``.npz``.

A stable-baselines3 ``.zip`` keeps part of its state (``data``: spaces, schedules) as
cloudpickle, so loading one runs whatever code it carries. A policy someone shares must stay
data, so every policy trailtrack trains is also written as ``NAME.npz`` beside ``NAME.zip``,
and that is the file trailtrack reads:

- one float32 array per tensor of the policy's state dict, under SB3's names
  (``mlp_extractor.policy_net.0.weight``, ``action_net.bias``, ``log_std``, the critic's too),
  so ``policy.load_state_dict`` of an SB3 ``MlpPolicy`` of the same shape takes them back;
- ``metadata``, a JSON string: ``format`` (``"trailtrack-policy"``), ``version``, the
  ``activation`` (``"tanh"``), the ``observation`` size and ``scale`` (the readings'
  ``s0``, None for raw readings), the ``action`` bounds and (version 2) the
  ``action_activation`` after the action layer (None; ``"tanh"`` for the study's actor, whose
  mean action is squashed into ``[-1, 1]``). Version 1 files have none.

Files are read with ``allow_pickle=False`` after their declared sizes are checked, so a
file cannot run code or exhaust memory; every defect is a one-line :class:`ParameterError`.
The ``.zip`` stays for resuming training and for SB3 users (``PPO.load``).
"""

from __future__ import annotations

import functools
import io
import json
import pickle
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trailtrack.core.archives import declared_bytes, write_arrays
from trailtrack.core.records import parse_json, regular_file
from trailtrack.core.validation import ParameterError

FORMAT = "trailtrack-policy"
VERSION = 2
READS = (1, 2)
"""The versions this trailtrack reads."""
MAX_BYTES = 64 * 2**20
"""The most a policy file may hold once inflated (trailtrack's networks take about 40 kB)."""

ACTIVATIONS = {"tanh": np.tanh}
_ACTOR_HIDDEN = re.compile(r"mlp_extractor\.policy_net\.(\d+)\.weight")


@dataclass(frozen=True)
class PolicyWeights:
    """A policy's tensors (``tensors``, by state-dict name) and what reading them needs."""

    tensors: dict[str, np.ndarray]
    activation: str
    observation_size: int
    observation_scale: float | None
    action_low: np.ndarray
    action_high: np.ndarray
    action_activation: str | None = None

    @functools.cached_property
    def actor(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The actor's affine layers in order, the hidden ones (each followed by the
        activation) then the action layer, as float64 ``(weight (in, out), bias)``: made once,
        as every decision step of every agent goes through them."""
        return [(np.ascontiguousarray(self.tensors[f"{name}.weight"].T, dtype=np.float64),
                 self.tensors[f"{name}.bias"].astype(np.float64))
                for name in _actor_layers(self.tensors)]

    def mean_action(self, observations: np.ndarray) -> np.ndarray:
        """The actor's mean action ``(N, n_actions)`` on network inputs ``(N, size)``, in
        float64 (SB3's ``predict(deterministic=True)`` before its clip to the bounds)."""
        h = np.asarray(observations, dtype=np.float64)
        activation = ACTIVATIONS[self.activation]
        for k, (weight, bias) in enumerate(self.actor):
            h = h @ weight + bias
            if k < len(self.actor) - 1:
                h = activation(h)
        return h if self.action_activation is None else \
            ACTIVATIONS[self.action_activation](h)

    def metadata(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "activation": self.activation,
                "observation": {"size": self.observation_size,
                                "scale": self.observation_scale},
                "action": {"low": self.action_low.tolist(), "high": self.action_high.tolist()},
                "action_activation": self.action_activation}

    def save(self, path: str | Path) -> None:
        """Write the policy to ``path`` (``.npz``), atomically."""
        arrays = {name: np.asarray(t, dtype=np.float32) for name, t in self.tensors.items()}
        write_arrays(path, {"metadata": np.array(json.dumps(self.metadata())), **arrays})


def _actor_layers(tensors: dict[str, np.ndarray]) -> list[str]:
    hidden = sorted(int(m.group(1)) for m in map(_ACTOR_HIDDEN.fullmatch, tensors) if m)
    return [f"mlp_extractor.policy_net.{i}" for i in hidden] + ["action_net"]


def from_model(model, scale: float | None) -> PolicyWeights:
    """The weights of an SB3 ``PPO`` learner whose readings were compressed with ``scale``."""
    import torch

    activation = model.policy.activation_fn
    if activation is not torch.nn.Tanh:
        raise ParameterError(f"only tanh policies can be stored as data (got {activation})")
    space = model.action_space
    tensors = {name: t.detach().cpu().numpy().copy()
               for name, t in model.policy.state_dict().items()}
    return PolicyWeights(tensors, "tanh", int(model.observation_space.shape[0]), scale,
                         np.asarray(space.low, np.float64).reshape(-1),
                         np.asarray(space.high, np.float64).reshape(-1))


def refused_pickle(path: str | Path, error: pickle.UnpicklingError, what_to_do: str,
                   member: str = "a .pth entry") -> ParameterError:
    """The one-line error for an SB3 zip whose tensors file (``member``) torch's
    ``weights_only`` loader refused, ``error``: it pickles more than tensors (an object that,
    unpickled, could run code; the loader ran none of it), or is no pickle torch reads;
    ``what_to_do`` ends the line."""
    paragraphs = [" ".join(p.split()) for p in str(error).split("\n\n") if p.strip()]
    if len(paragraphs) > 1 and paragraphs[0].startswith("Weights only load failed"):
        paragraphs = paragraphs[1:]  # torch's preamble on its defaults: the reason is next
    reason = paragraphs[0].rstrip(".") if paragraphs else type(error).__name__
    return ParameterError(f"{path}: {member} is not plain tensors, and loading it could run code "
                          f"(torch's weights-only loader: {reason}); nothing of it was loaded "
                          f"or run: {what_to_do}")


NOT_WEIGHTS = ("ask whoever made the run for its .npz policies (written by 'trailtrack "
               "train'), or train it again")
"""What to do with a zip whose policy cannot be read as weights alone."""


def from_state_dict(zip_path: str | Path, scale: float | None, action_low, action_high,
                    ) -> PolicyWeights:
    """The weights of an SB3 ``.zip`` trailtrack trained (tanh), read from its
    ``policy.pth`` alone with torch's ``weights_only`` loader: its pickled ``data`` is never
    opened. ``scale`` and the action bounds come from the instance's own records."""
    import torch

    zip_path = Path(zip_path)
    try:
        with zipfile.ZipFile(regular_file(zip_path)) as archive:
            info = archive.getinfo("policy.pth")
            if info.file_size > MAX_BYTES:
                raise ParameterError(f"{zip_path}: its policy.pth declares {info.file_size} "
                                     f"bytes, more than a policy holds ({MAX_BYTES})")
            state = torch.load(io.BytesIO(archive.read(info)), map_location="cpu",
                               weights_only=True)
    except pickle.UnpicklingError as error:
        raise refused_pickle(zip_path, error, NOT_WEIGHTS, "its policy.pth") from None
    except (zipfile.BadZipFile, KeyError, OSError, RuntimeError, EOFError, ValueError) as error:
        raise ParameterError(f"{zip_path} is not a stable-baselines3 policy zip ({error})") \
            from None
    if not isinstance(state, dict) or not all(isinstance(t, torch.Tensor)
                                              for t in state.values()):
        raise ParameterError(f"{zip_path}: its policy.pth is not a state dict of tensors")
    tensors = {str(k): t.detach().numpy().copy() for k, t in state.items()}
    first = tensors.get("mlp_extractor.policy_net.0.weight")
    if first is None or first.ndim != 2:
        raise ParameterError(f"{zip_path}: its policy has no MLP actor "
                             "(mlp_extractor.policy_net.0.weight)")
    weights = PolicyWeights(tensors, "tanh", int(first.shape[1]), scale,
                            np.asarray(action_low, np.float64).reshape(-1),
                            np.asarray(action_high, np.float64).reshape(-1))
    _check(weights, zip_path)
    return weights


def load(path: str | Path) -> PolicyWeights:
    """The policy in ``path`` (a ``.npz`` of this format); a one-line error for anything
    else."""
    path = Path(path)
    try:
        size = declared_bytes(path)  # before anything inflates
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
        raise ParameterError(f"{path} is not a trailtrack policy file (.npz of arrays): "
                             f"{error}") from None
    if size > MAX_BYTES:
        raise ParameterError(f"{path} declares {size} bytes of arrays, more than a policy "
                             f"holds ({MAX_BYTES}); it is not a trailtrack policy")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (ValueError, TypeError, OSError, EOFError, zipfile.BadZipFile) as error:
        raise ParameterError(f"{path} is corrupt or truncated ({error})") from None
    metadata = _metadata(arrays.pop("metadata", None), path)
    try:
        observation, action = metadata["observation"], metadata["action"]
        weights = PolicyWeights(arrays, metadata["activation"], observation["size"],
                                observation["scale"], np.asarray(action["low"], np.float64),
                                np.asarray(action["high"], np.float64),
                                metadata.get("action_activation"))
    except (KeyError, TypeError, ValueError) as error:
        raise ParameterError(f"{path}: its metadata lacks or garbles {error}") from None
    _check(weights, path)
    return weights


def _metadata(entry: np.ndarray | None, path: Path) -> dict:
    if entry is None or entry.dtype.kind != "U" or entry.ndim != 0:
        raise ParameterError(f"{path} has no metadata string; it is not a trailtrack policy")
    try:
        metadata = parse_json(str(entry))
    except ValueError as error:
        raise ParameterError(f"{path}: its metadata is not JSON ({error})") from None
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise ParameterError(f"{path} is not a trailtrack policy (format is not {FORMAT!r})")
    if metadata.get("version") not in READS:
        raise ParameterError(f"{path} is a trailtrack policy of version "
                             f"{metadata.get('version')!r}; this trailtrack reads versions "
                             f"{', '.join(map(str, READS))}: upgrade trailtrack, or convert the "
                             "run again")
    return metadata


def _check(weights: PolicyWeights, path: Path) -> None:
    """The tensors are finite floats and the actor's layers chain from the observation to the
    action bounds."""
    for kind in ("activation", "action_activation"):
        name = getattr(weights, kind)
        if name not in ACTIVATIONS and not (kind == "action_activation" and name is None):
            raise ParameterError(f"{path}: unknown {kind} {name!r}; this trailtrack "
                                 f"evaluates {', '.join(ACTIVATIONS)}")
    for name, tensor in weights.tensors.items():
        if tensor.dtype.kind != "f" or not np.all(np.isfinite(tensor)):
            raise ParameterError(f"{path}: tensor {name} is not finite floats")
    size = weights.observation_size
    if not isinstance(size, int) or isinstance(size, bool) or size < 1:
        raise ParameterError(f"{path}: observation size must be a whole number >= 1 "
                             f"(got {size!r})")
    scale = weights.observation_scale
    if scale is not None and not (isinstance(scale, (int, float)) and np.isfinite(scale)
                                  and scale > 0):
        raise ParameterError(f"{path}: observation scale must be None or > 0 (got {scale!r})")
    low, high = weights.action_low, weights.action_high
    if low.ndim != 1 or low.shape != high.shape or not np.all(low <= high) or low.size < 1:
        raise ParameterError(f"{path}: action bounds must be two equal lists with low <= high")
    width = size
    for name in _actor_layers(weights.tensors):
        weight, bias = weights.tensors.get(f"{name}.weight"), weights.tensors.get(f"{name}.bias")
        if weight is None or bias is None:
            raise ParameterError(f"{path}: the actor lacks {name}.weight or {name}.bias")
        if weight.ndim != 2 or weight.shape[1] != width or bias.shape != (weight.shape[0],):
            raise ParameterError(f"{path}: {name} has weight {weight.shape} and bias "
                                 f"{bias.shape}, which do not take {width} inputs")
        width = weight.shape[0]
    if width != low.size:
        raise ParameterError(f"{path}: the actor gives {width} actions and the bounds "
                             f"{low.size}")
