"""Many unicycles following a trail at once, as a stable-baselines3 ``VecEnv``.

The training counterpart of the suite's unicycle task (:mod:`trailtrack.tasks.unicycle`): the
same episodes, with every agent advanced by the evaluator's compiled batch functions
(:func:`trailtrack.dynamics.evaluation.rollout_kernels`: the sensors' reading and impairments,
the exact arc, the goal line and the domain), the sensors' delay line
(:class:`trailtrack.dynamics.delay.DelayLine`), the reward and its terminal bonus
(:mod:`trailtrack.dynamics.rules`), and the starts drawn as the task draws them
(:func:`trailtrack.dynamics.protocol.draw_starts`, one seeded random stream per agent).
A test checks that it gives the Gymnasium adapter's episodes for the same seeds and actions.
Episodes end as dm_control ends them: on reaching the source or leaving the domain
(terminated), or at the time limit (truncated, which takes precedence on its step).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from trailtrack.core.constants import DT, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.streams import set_stream_states, stream_states
from trailtrack.core.validation import ParameterError, flag
from trailtrack.dynamics.delay import DelayLine
from trailtrack.dynamics.evaluation import rollout_kernels
from trailtrack.dynamics.protocol import StartRegion, draw_starts
from trailtrack.dynamics.rules import (
    RUNNING,
    SUCCESS,
    crossing,
    distance_to_source,
    field_geometry,
    step_reward,
)
from trailtrack.flows.base import PARALLEL_POINTS, Field
from trailtrack.swimmer.sensors import Sensor, SensorTable, episode_trial


class BatchedTrailEnv(VecEnv):
    """``num_envs`` unicycles in ``field``; observations are the sensor readings, the action
    the turn rate, scaled to ``[-1, 1]`` (``normalize_actions``) or in ``[-Omega, Omega]``.
    Episodes start in ``starts`` (default: the text protocol's region); with
    ``hold_when_blank``, an agent whose every reading is exactly zero does not turn, whatever
    its action (the study's code, :class:`dynamics.protocol.Protocol`)."""

    def __init__(self, field: Field, sensors: tuple[Sensor, ...], num_envs: int, *,
                 omega: float = OMEGA, speed: float = SPEED, dt: float = DT,
                 time_limit: float = TIME_LIMIT, normalize_actions: bool = True,
                 noise_seed: int = 0, starts: StartRegion | None = None,
                 hold_when_blank: bool = False):
        if num_envs < 1:
            raise ParameterError(f"num_envs must be at least 1 (got {num_envs})")
        self.field, self.sensors = field, tuple(sensors)
        self.omega, self.speed, self.normalize_actions = float(omega), float(speed), \
            flag("normalize_actions", normalize_actions)
        self.step_time = dt * field.period
        # dm_control's rule: the episode is truncated once steps >= limit / control step
        self.step_limit = time_limit * field.period / self.step_time
        self.noise_seed = noise_seed
        self.starts, self.hold_when_blank = starts, flag("hold_when_blank", hold_when_blank)
        quantities = [field.quantity_id(s.quantity) for s in self.sensors]
        self.table = SensorTable.build(self.sensors, quantities, self.step_time)
        self._delay = DelayLine(self.table.delay_steps, num_envs)
        kernel = field.kernel
        _, self._sense, self._advance = rollout_kernels(kernel.sample, kernel.velocity,
                                                        num_envs >= PARALLEL_POINTS)
        high = 1.0 if normalize_actions else self.omega
        action_space = spaces.Box(-high, high, (1,), np.float32)
        limit = np.float32(np.finfo(np.float32).max)
        observation_space = spaces.Box(-limit, limit, (len(self.sensors),), np.float32)
        n = num_envs
        self.render_mode = None
        self._random = [np.random.RandomState() for _ in range(n)]
        self.x, self.y, self.theta = np.zeros(n), np.zeros(n), np.zeros(n)
        self.phase, self.steps = np.zeros(n), np.zeros(n, np.int64)
        self.reads, self.episodes = np.zeros(n, np.int64), np.full(n, -1, np.int64)
        self.distance, self.returns = np.zeros(n), np.zeros(n)
        self._actions, self._blank = np.zeros(n), np.zeros(n, bool)
        self.rewards = np.zeros(n)
        """The last step's rewards in double precision (``step`` gives them as float32, as
        stable-baselines3 stores them)."""
        super().__init__(n, observation_space, action_space)

    # --- episodes ------------------------------------------------------------------------------

    def _start(self, i: int) -> None:
        start = draw_starts(self.field, 1, self._random[i], region=self.starts)
        self.x[i], self.y[i], self.theta[i] = start.x[0], start.y[0], start.heading[0]
        self.phase[i] = start.phase[0]
        self.steps[i] = self.reads[i] = 0
        self.episodes[i] += 1
        self.returns[i] = 0.0
        self.distance[i] = distance_to_source(self.field, self.x[i], self.y[i])

    def _observe(self, index: np.ndarray) -> np.ndarray:
        t = self.phase[index] + self.steps[index] * self.step_time
        k = self.field.kernel
        _, impaired = self._sense(
            k.params, k.data, self.x[index], self.y[index], np.cos(self.theta[index]),
            np.sin(self.theta[index]), t, self.episodes[index], self.reads[index],
            self.table.offset, self.table.quantity, self.table.reading, self.table.threshold,
            self.table.noise, self.noise_seed)
        readings = self._delay.push(impaired, self.reads[index], index)
        self.reads[index] += 1
        self._blank[index] = (readings == 0.0).all(axis=1)
        return readings.astype(np.float32)

    def reset(self) -> np.ndarray:
        for i, seed in enumerate(self._seeds):
            if seed is not None:  # start over, as the Gymnasium adapter's reset(seed=) does
                self._reseed(i, seed)
            self._start(i)
        self._reset_seeds()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._observe(np.arange(self.num_envs))

    def start(self, index: np.ndarray, seeds: list[int]) -> np.ndarray:
        """Start a new episode in each agent of ``index``, drawn as after ``seed(seed)`` and
        ``reset()`` (its start from a stream seeded with its seed, its readings' noise keyed by
        it): an episode's course is its seed's, whichever agent runs it. Returns their first
        observations."""
        index = np.asarray(index, dtype=np.int64)
        for i, seed in zip(index, seeds, strict=True):
            self._reseed(int(i), int(seed))
            self._start(int(i))
        return self._observe(index)

    def _reseed(self, i: int, seed: int) -> None:
        """Agent ``i``'s starts and readings' noise from ``seed`` on, as if just seeded."""
        self._random[i].seed(seed)
        self.episodes[i] = episode_trial(seed, -1)

    def step_async(self, actions: np.ndarray) -> None:
        """Take one turn rate per agent, refusing a non-finite one as the Gymnasium adapter
        does (a NaN would move the agent nowhere and earn a NaN reward)."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.size != self.num_envs:
            raise ParameterError(f"actions must be one turn rate per environment, "
                                 f"{self.num_envs} in all (got shape {actions.shape})")
        actions = actions.reshape(self.num_envs)
        bad = np.flatnonzero(~np.isfinite(actions))
        if bad.size:
            others = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
            raise ParameterError(f"the action of environment {bad[0]} is {actions[bad[0]]}"
                                 f"{others}; actions must be finite turn rates (a NaN is "
                                 "often a diverged policy)")
        self._actions = actions * self.omega if self.normalize_actions else actions

    def step_wait(self):
        n = self.num_envs
        turn = np.clip(self._actions, -self.omega, self.omega)
        if self.hold_when_blank:
            turn[self._blank] = 0.0
        k = self.field.kernel
        t = self.phase + self.steps * self.step_time
        x0, y0 = self.x.copy(), self.y.copy()
        x, y, theta, _, _, status, fraction, _, _ = self._advance(
            self.field.has_velocity, k.params, k.data, x0, y0, self.theta, np.cos(self.theta),
            np.sin(self.theta), t, turn, self.speed, self.omega, self.step_time,
            *field_geometry(self.field))
        won = status == SUCCESS
        xc = np.where(won, crossing(x0, x, fraction), x)
        yc = np.where(won, crossing(y0, y, fraction), y)
        reward = step_reward(self.field, self.distance, xc, yc, status)
        self.distance = distance_to_source(self.field, xc, yc)
        self.x, self.y, self.theta = x, y, theta
        self.steps += 1
        self.returns += reward
        self.rewards = reward
        truncated = self.steps >= self.step_limit
        done = truncated | (status != RUNNING)
        observation = self._observe(np.arange(n))
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        for i in np.flatnonzero(done):
            infos[i] = {"terminal_observation": observation[i].copy(),
                        "TimeLimit.truncated": bool(truncated[i]),
                        "success": bool(won[i]),
                        "episode": {"r": float(self.returns[i]), "l": int(self.steps[i])}}
            self._start(i)
        if done.any():
            index = np.flatnonzero(done)
            observation[index] = self._observe(index)
        return observation, reward.astype(np.float32), done, infos

    # --- checkpoints ----------------------------------------------------------------------------

    _STATE = ("x", "y", "theta", "phase", "steps", "reads", "episodes", "distance", "returns",
              "_blank")

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything the next steps depend on, as arrays (copies): every agent's pose, clock,
        counters, delay line and stream of starts (:mod:`train.resume`)."""
        return {**{name: getattr(self, name).copy() for name in self._STATE},
                "delay": self._delay.history.copy(), **stream_states(self._random)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Continue from ``state`` (:meth:`get_state` of an environment built alike)."""
        shapes = {**{name: getattr(self, name).shape for name in self._STATE},
                  "delay": self._delay.history.shape}
        for name, shape in shapes.items():
            if state[name].shape != shape:
                raise ValueError(f"its environment state {name} has shape "
                                 f"{state[name].shape}, not {shape}")
        set_stream_states(self._random, state)
        for name in self._STATE:
            getattr(self, name)[:] = state[name]
        self._delay.history[:] = state["delay"]
        self._reset_seeds()  # the streams are restored: a later reset() must not reseed them

    # --- the VecEnv plumbing -------------------------------------------------------------------

    def close(self) -> None:
        return None

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        raise NotImplementedError(f"the batched environment has no per-agent {method_name}()")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
