"""Gymnasium environments over the task suite, registered as ``trailtrack/BODY-FIELD-v0``
(``trailtrack.GYMNASIUM_IDS``).

``gymnasium.make("trailtrack/Unicycle-TravelingWave-v0")`` (after ``import trailtrack``) gives
one of the suite's tasks as Gymnasium expects it: actions in ``[-1, 1]``, scaled inside to the
body's own range (the unicycle's turn rate ``[-Omega, Omega]``, the fish's joint targets); the
observation one float32 vector, the sensor readings first (compressed as training compresses
them, :mod:`tasks.observation`, unless ``observation="raw"``), then a fish's joint angles and
velocities; the time limit truncates an episode, reaching the source or leaving the domain
terminates it; ``reset(seed=...)`` replays an episode exactly, sensor noise included.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from dm_control.rl import control

from trailtrack.core.validation import choice, flag
from trailtrack.core.validation import seed as check_seed
from trailtrack.dynamics.rules import SUCCESS
from trailtrack.flows.named import field_name, suite_spelling
from trailtrack.swimmer.sensors import EPISODE_SEED_LIMIT
from trailtrack.tasks.observation import OBSERVATIONS, compress_observation, reading_scale
from trailtrack.tasks.suite import FIELDS, load
from trailtrack.tasks.trail import checked_action

_NUMERIC_LIMIT = np.float32(np.finfo(np.float32).max)


def flatten_observation(observation) -> np.ndarray:
    """A task's observation (an OrderedDict of arrays) as one float32 vector, in order."""
    return np.concatenate([np.asarray(v, dtype=np.float32).ravel()
                           for v in observation.values()])


class DmControlEnv(gym.Env):
    """A dm_control environment of the suite seen through the Gymnasium API.

    Args:
        env: the suite's environment (:func:`tasks.suite.load`).
        render_mode: ``None`` or ``"rgb_array"`` (the ``camera`` view, ``width`` x ``height``).
        normalize_actions: take actions in ``[-1, 1]`` and scale them to the task's bounds
            (``False``: the task's own bounds).
        observation: ``"asinh"``, the readings compressed as ``asinh(s / s0)`` (``s0`` the
            field's median reading, :func:`tasks.observation.reading_scale`, kept as
            ``reading_scale``), or ``"raw"``, the readings themselves.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, env: control.Environment, render_mode: str | None = None,
                 camera: str = "tracking", width: int = 640, height: int = 480,
                 normalize_actions: bool = True, observation: str = "asinh"):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' (got {render_mode!r})")
        choice("observation", observation, OBSERVATIONS)
        normalize_actions = flag("normalize_actions", normalize_actions)
        self.env, self.render_mode = env, render_mode
        self._camera, self._size = camera, (height, width)
        spec = env.action_spec()
        self._low = np.broadcast_to(spec.minimum, spec.shape).astype(np.float64)
        self._high = np.broadcast_to(spec.maximum, spec.shape).astype(np.float64)
        self.normalize_actions = normalize_actions
        low, high = (-np.ones(spec.shape), np.ones(spec.shape)) if normalize_actions else \
            (self._low, self._high)
        self.action_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                           spec.shape, np.float32)
        size = sum(int(np.prod(s.shape)) for s in env.observation_spec().values())
        self.observation_space = gym.spaces.Box(-_NUMERIC_LIMIT, _NUMERIC_LIMIT, (size,),
                                                np.float32)
        task = env.task
        self.readings = len(task.sensors)
        self.reading_scale = None if observation == "raw" else reading_scale(
            task.field, task.sensors[0].quantity, task.sensors[0].reading)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / env.control_timestep())}

    def _observe(self, observation) -> np.ndarray:
        return compress_observation(flatten_observation(observation), self.reading_scale,
                                    self.readings)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:  # the task's RandomState and the episodes' noise keys take it
            seed = check_seed(seed, EPISODE_SEED_LIMIT)
        super().reset(seed=seed)
        if seed is not None:
            self.env.task.reseed(seed)
        timestep = self.env.reset()
        return self._observe(timestep.observation), self._info()

    def step(self, action):
        action = checked_action(action, self.env.action_spec())
        if self.normalize_actions:
            action = self._low + (np.clip(action, -1.0, 1.0) + 1.0) * (self._high - self._low) / 2
        timestep = self.env.step(action)
        terminated = bool(timestep.last() and timestep.discount == 0.0)
        truncated = bool(timestep.last() and not terminated)
        return (self._observe(timestep.observation), float(timestep.reward), terminated,
                truncated, self._info())

    def _info(self) -> dict[str, Any]:
        task = self.env.task
        return {"status": int(task.status), "success": task.status == SUCCESS,
                "flow_time": task.flow_time(self.env.physics)}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        height, width = self._size
        return self.env.physics.render(height, width, camera_id=self._camera)

    def close(self) -> None:
        self.env.close()


def make_gym(domain_name: str, task_name: str, render_mode: str | None = None,
             environment_kwargs: dict | None = None, normalize_actions: bool = True,
             observation: str = "asinh", **task_kwargs) -> DmControlEnv:
    """The Gymnasium environment of a suite task (task kwargs as :func:`tasks.suite.load`)."""
    flag("normalize_actions", normalize_actions)  # refused before the task's field is built
    choice("observation", observation, OBSERVATIONS)
    return DmControlEnv(load(domain_name, task_name, task_kwargs, environment_kwargs),
                        render_mode=render_mode, normalize_actions=normalize_actions,
                        observation=observation)


def make_registered(domain_name: str, task_name: str, wake: str | None = None,
                    **kwargs) -> DmControlEnv:
    """The entry point of the registered ids: :func:`make_gym`, with ``wake`` (a wake's name
    in either spelling: ``cylinder-re300``, ``foil_re5000_st0_25``) choosing the field of
    the ``Wake`` ids."""
    if wake is not None:
        if task_name != "wake":
            raise ValueError(f"wake= chooses the field of the Wake ids only (got it for "
                             f"{task_name})")
        task_name = suite_spelling(field_name(wake))
        choice("wake", task_name, tuple(FIELDS))
    return make_gym(domain_name, task_name, **kwargs)
