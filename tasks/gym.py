"""Gymnasium environments over the task suite: ``make_gym(domain_name, task_name, **kwargs)``.

A small adapter of dm_control's ``Environment``: the observation is the flat concatenation of
the task's observation arrays (in their order), the action the task's bounded action; the
time limit truncates an episode, reaching the source or leaving the domain terminates it.
``render_mode="rgb_array"`` renders the tracking camera offscreen.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from dm_control.rl import control

from trailtrack.dynamics.rules import SUCCESS
from trailtrack.tasks.suite import load

_NUMERIC_LIMIT = np.float32(np.finfo(np.float32).max)


def flatten_observation(observation) -> np.ndarray:
    """A task's observation (an OrderedDict of arrays) as one float32 vector, in order."""
    return np.concatenate([np.asarray(v, dtype=np.float32).ravel()
                           for v in observation.values()])


class DmControlEnv(gym.Env):
    """A dm_control environment seen through the Gymnasium API."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, env: control.Environment, render_mode: str | None = None,
                 camera: str = "tracking", width: int = 640, height: int = 480):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' (got {render_mode!r})")
        self.env, self.render_mode = env, render_mode
        self._camera, self._size = camera, (height, width)
        spec = env.action_spec()
        low = np.broadcast_to(spec.minimum, spec.shape).astype(np.float32)
        high = np.broadcast_to(spec.maximum, spec.shape).astype(np.float32)
        self.action_space = gym.spaces.Box(low, high, spec.shape, np.float32)
        size = sum(int(np.prod(s.shape)) for s in env.observation_spec().values())
        self.observation_space = gym.spaces.Box(-_NUMERIC_LIMIT, _NUMERIC_LIMIT, (size,),
                                                np.float32)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / env.control_timestep())}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.task.random.seed(seed)
        timestep = self.env.reset()
        return flatten_observation(timestep.observation), self._info()

    def step(self, action):
        timestep = self.env.step(np.asarray(action, dtype=np.float64))
        terminated = bool(timestep.last() and timestep.discount == 0.0)
        truncated = bool(timestep.last() and not terminated)
        return (flatten_observation(timestep.observation), float(timestep.reward), terminated,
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
             environment_kwargs: dict | None = None, **task_kwargs) -> DmControlEnv:
    """The Gymnasium environment of a suite task (task kwargs as :func:`tasks.suite.load`)."""
    return DmControlEnv(load(domain_name, task_name, task_kwargs, environment_kwargs),
                        render_mode=render_mode)
