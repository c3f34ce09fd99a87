"""What every trail-following task shares, whatever the body: where episodes start, how the
body's sensor sites read the field, the reward of SPEC section 4 and when an episode ends.

The reward of one decision step is the progress toward the source's trailing edge,
``d(t - dt) - d(t)``, plus ``50 exp(-y^2)`` (``y`` the lateral offset from the source) once the
swimmer reaches the source streamwise, which ends the episode; leaving the flow domain ends it
too, without a bonus. These functions work on arrays of agents, so the batched environments
of the training code and the MuJoCo tasks compute the same numbers.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence

import numpy as np
from dm_control.suite import base
from dm_env import specs

from trailtrack.core.constants import DT, OMEGA, SPEED
from trailtrack.dynamics.evaluation import LEFT_DOMAIN, RUNNING, SUCCESS, clip_turn
from trailtrack.dynamics.protocol import Trials, draw_starts
from trailtrack.flows.base import Field
from trailtrack.swimmer.sensors import READINGS, Sensor, impair, reading_of

BONUS = 50.0
"""Terminal bonus ``50 exp(-y^2)`` for reaching the source (SPEC section 4)."""


def distance_to_source(field: Field, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``d``: distance from the body centre to the source's trailing edge."""
    sx, sy = field.source
    return np.hypot(np.asarray(x) - sx, np.asarray(y) - sy)


def step_outcome(field: Field, x_previous, x, y) -> tuple[np.ndarray, np.ndarray]:
    """How a step from ``x_previous`` to ``(x, y)`` ended, for bodies that MuJoCo moves (the
    unicycle's compiled step, :func:`dynamics.evaluation.advance`, applies the same rule):
    ``LEFT_DOMAIN`` outside the domain, else ``SUCCESS`` on or past the goal line ``x =
    source x``, with the fraction of the step at the crossing, else ``RUNNING``."""
    x_previous, x, y = (np.asarray(a, dtype=np.float64) for a in (x_previous, x, y))
    b, goal = field.bounds, field.source[0]
    inside = (x >= b.xmin) & (x <= b.xmax) & (y >= b.ymin) & (y <= b.ymax)
    won = inside & (x >= goal)
    status = np.where(inside, np.where(won, SUCCESS, RUNNING), LEFT_DOMAIN)
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(won & (x > x_previous), (goal - x_previous) / (x - x_previous), 1.0)
    return status, fraction


def step_reward(field: Field, previous_distance: np.ndarray, x: np.ndarray, y: np.ndarray,
                status: np.ndarray) -> np.ndarray:
    """Reward of one decision step ending at ``(x, y)`` (the crossing point on success) with
    ``status`` (``RUNNING``, ``SUCCESS`` or ``LEFT_DOMAIN``)."""
    progress = previous_distance - distance_to_source(field, x, y)
    bonus = BONUS * np.exp(-(np.asarray(y) - field.source[1]) ** 2)
    return progress + np.where(np.asarray(status) == SUCCESS, bonus, 0.0)


class SensorReadout:
    """The sensors of one body, read from their sites' frames: the same reading, noise,
    threshold and delay as the evaluator (:mod:`swimmer.sensors`), one episode at a time."""

    def __init__(self, field: Field, sensors: Sequence[Sensor], step: float, seed: int = 0):
        self.field, self.sensors, self.seed = field, tuple(sensors), seed
        for sensor in self.sensors:
            field.quantity_id(sensor.quantity)  # a clear error for a quantity the field lacks
        self._codes = [READINGS.index(s.reading) for s in self.sensors]
        self._delays = np.array([s.delay_steps(step) for s in self.sensors], dtype=np.int64)
        self.reset(0)

    def reset(self, trial: int) -> None:
        self.trial, self.step = int(trial), 0
        self._history = np.zeros((int(self._delays.max(initial=0)) + 1, len(self.sensors)))

    def read(self, positions: np.ndarray, headings: np.ndarray, t: float) -> np.ndarray:
        """Readings of the sensors at ``positions`` (n, 2) with body axes ``headings`` (n, 2:
        cos, sin) at flow time ``t``; advances the channel's step counter."""
        depth = self._history.shape[0]
        out = np.empty(len(self.sensors))
        for c, sensor in enumerate(self.sensors):
            sample = self.field.sample(sensor.quantity, positions[c:c + 1], t)
            gx, gy = sample.gradient[0]
            value = reading_of(float(sample.value[0]), float(gx), float(gy),
                               float(headings[c, 0]), float(headings[c, 1]), self._codes[c])
            if not math.isfinite(value):
                raise FloatingPointError(
                    f"{type(self.field).__name__} returned {value} for {sensor.quantity} at "
                    f"({positions[c, 0]:.4g}, {positions[c, 1]:.4g}), t = {t:.4g}; check the "
                    "field's data")
            value = impair(value, sensor.threshold, sensor.noise, self.seed, self.trial,
                           self.step, c)
            self._history[self.step % depth, c] = value
            d = self._delays[c]
            out[c] = self._history[(self.step - d) % depth, c] if self.step >= d else 0.0
        self.step += 1
        return out


class TrailFollowing(base.Task):
    """Follow the trail to its source: start in the evaluation region, act on the readings of
    body-mounted sensors, earn the progress toward the source, end at it or out of bounds.

    Subclasses move the body (:meth:`before_step`) and say where its sensors are
    (:meth:`sensor_frames`); this class keeps the bookkeeping every body shares.
    """

    def __init__(self, field: Field, sensors: Sequence[Sensor], *, dt: float = DT,
                 starts: Trials | None = None, noise_seed: int = 0, random=None):
        """``dt``: the decision step in periods T; ``starts``: fixed initial conditions, one per
        episode in turn (default: drawn from the evaluation region with the task's random)."""
        self.field = field
        self.step_time = dt * field.period
        self.readout = SensorReadout(field, sensors, self.step_time, noise_seed)
        self._starts = starts
        self._episode = -1
        self.status, self.fraction = RUNNING, 1.0
        self.phase = 0.0
        self._distance = 0.0
        self._last_reward = 0.0
        super().__init__(random=random)

    @property
    def sensors(self) -> tuple[Sensor, ...]:
        return self.readout.sensors

    # --- what a body supplies -----------------------------------------------------------------

    def set_start(self, physics, x: float, y: float, heading: float) -> None:
        raise NotImplementedError

    def centre(self, physics) -> tuple[float, float]:
        raise NotImplementedError

    def sensor_frames(self, physics) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # --- the episode ---------------------------------------------------------------------------

    def initialize_episode(self, physics) -> None:
        self._episode += 1
        if self._starts is not None:
            i = self._episode % len(self._starts)
            start = self._starts.take(np.array([i]))
            trial = int(start.trial_id[0])
        else:
            start = draw_starts(self.field, 1, self.random)
            trial = self._episode
        self.phase = float(start.phase[0])
        self.set_start(physics, float(start.x[0]), float(start.y[0]), float(start.heading[0]))
        self.readout.reset(trial)
        self.status, self.fraction = RUNNING, 1.0
        self._distance = float(distance_to_source(self.field, *self.centre(physics)))
        self._last_reward = 0.0
        super().initialize_episode(physics)

    def flow_time(self, physics) -> float:
        """Time in the field: the episode's wake phase plus the simulated time."""
        return self.phase + float(physics.data.time)

    def finish_step(self, x: float, y: float, status: int, fraction: float,
                    x_previous: float, y_previous: float) -> None:
        """Record a decision step's outcome (and its reward) once the body has moved."""
        if status == SUCCESS:  # the crossing point of the goal line
            x = x_previous + fraction * (x - x_previous)
            y = y_previous + fraction * (y - y_previous)
        self.status, self.fraction = status, fraction
        reward = step_reward(self.field, np.array(self._distance), np.array(x), np.array(y),
                             np.array(status))
        self._last_reward = float(reward)
        self._distance = float(distance_to_source(self.field, x, y))

    def observation_spec(self, physics) -> collections.OrderedDict:
        return collections.OrderedDict(
            sensors=specs.Array((len(self.sensors),), np.float64, name="sensors"))

    def get_observation(self, physics) -> collections.OrderedDict:
        positions, headings = self.sensor_frames(physics)
        readings = self.readout.read(positions, headings, self.flow_time(physics))
        return collections.OrderedDict(sensors=readings)

    def get_reward(self, physics) -> float:
        return self._last_reward

    def get_termination(self, physics) -> float | None:
        if self.status in (SUCCESS, LEFT_DOMAIN):
            return 0.0
        return None


class TurnRateTask(TrailFollowing):
    """A trail-following task whose action is the turn rate, clipped to ``[-Omega, Omega]``."""

    def __init__(self, field: Field, sensors: Sequence[Sensor], *, omega: float = OMEGA,
                 speed: float = SPEED, **kwargs):
        self.omega, self.speed = float(omega), float(speed)
        super().__init__(field, sensors, **kwargs)

    def action_spec(self, physics) -> specs.BoundedArray:
        return specs.BoundedArray((1,), np.float64, -self.omega, self.omega, name="turn_rate")

    def turn_rate(self, action) -> float:
        return clip_turn(float(np.asarray(action, dtype=np.float64).reshape(-1)[0]), self.omega)
