"""What every trail-following task shares, whatever the body: where episodes start, how the
body's sensor sites read the field, the reward and when an episode ends.

The step's rules, the reward and the delay line are the dynamics layer's
(:mod:`trailtrack.dynamics.rules`, :mod:`trailtrack.dynamics.delay`), so the batched evaluator,
the training environments and these MuJoCo tasks compute the same numbers. Reaching the source
streamwise ends an episode with the bonus; leaving the flow domain ends it without.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence

import numpy as np
from dm_control.rl.control import FLAT_OBSERVATION_KEY
from dm_control.suite import base
from dm_env import specs

from trailtrack.core.constants import DT, OMEGA, SPEED
from trailtrack.core.streams import set_stream_states, stream_states
from trailtrack.core.validation import (
    ParameterError,
    instance,
    positive,
    random_state,
    swimming_speed,
    turn_rate,
)
from trailtrack.dynamics.delay import DelayLine
from trailtrack.dynamics.protocol import Trials, draw_starts
from trailtrack.dynamics.rules import (
    LEFT_DOMAIN,
    RUNNING,
    SUCCESS,
    clip_turn,
    crossing,
    distance_to_source,
    step_reward,
)
from trailtrack.flows.base import Field
from trailtrack.swimmer.sensors import (
    READINGS,
    Sensor,
    check_delays,
    check_offsets,
    episode_trial,
    impair,
    reading_of,
)


class SensorReadout:
    """The sensors of one body, read from their sites' frames: the same reading, noise,
    threshold and delay as the evaluator (:mod:`swimmer.sensors`), one episode at a time."""

    def __init__(self, field: Field, sensors: Sequence[Sensor], step: float, seed: int = 0):
        self.field, self.sensors, self.seed = field, tuple(sensors), seed
        for sensor in self.sensors:
            field.quantity_id(sensor.quantity)  # a clear error for a quantity the field lacks
        self._codes = [READINGS.index(s.reading) for s in self.sensors]
        self._delay = DelayLine([s.delay_steps(step) for s in self.sensors], 1)
        # the channels of each sensed quantity, sampled in one call a step
        quantities = [s.quantity for s in self.sensors]
        self._groups = {q: [c for c, other in enumerate(quantities) if other == q]
                        for q in dict.fromkeys(quantities)}
        self.reset(0)

    def reset(self, trial: int) -> None:
        self.trial, self.step = int(trial), 0

    def snapshot(self) -> dict[str, np.ndarray]:
        """The episode's noise key, step count and delay line, as arrays."""
        return {"trial": np.array(self.trial), "step": np.array(self.step),
                "delay": self._delay.history.copy()}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        """Go on from :meth:`snapshot`'s state."""
        self.trial, self.step = int(snapshot["trial"]), int(snapshot["step"])
        self._delay.history[:] = snapshot["delay"]

    def read(self, positions: np.ndarray, headings: np.ndarray, t: float) -> np.ndarray:
        """Readings of the sensors at ``positions`` (n, 2) with body axes ``headings`` (n, 2:
        cos, sin) at flow time ``t``; advances the channel's step counter."""
        out = np.empty(len(self.sensors))
        values, gradients = np.empty(len(self.sensors)), np.empty((len(self.sensors), 2))
        for quantity, channels in self._groups.items():
            sample = self.field.sample(quantity, positions[channels], t)
            values[channels], gradients[channels] = sample.value, sample.gradient
        for c, sensor in enumerate(self.sensors):
            gx, gy = gradients[c]
            value = reading_of(float(values[c]), float(gx), float(gy),
                               float(headings[c, 0]), float(headings[c, 1]), self._codes[c])
            if not math.isfinite(value):
                raise FloatingPointError(
                    f"{type(self.field).__name__} returned {value} for {sensor.quantity} at "
                    f"({positions[c, 0]:.4g}, {positions[c, 1]:.4g}), t = {t:.4g}; check the "
                    "field's data")
            out[c] = impair(value, sensor.threshold, sensor.noise, self.seed, self.trial,
                            self.step, c)
        delayed = self._delay.push(out[None, :], self.step)[0]
        self.step += 1
        return delayed


def checked_starts(starts) -> Trials | None:
    """``starts`` as a task takes them: None (drawn each episode) or a :class:`Trials` of at
    least one start."""
    if starts is None:
        return None
    instance("starts", starts, Trials, "None or a dynamics.protocol.Trials, e.g. "
             "protocol_trials(field)")
    if not len(starts):
        raise ParameterError("starts holds no trials; give at least one, or None to draw them")
    return starts


def check_sensors(field: Field, sensors: Sequence[Sensor], time_limit: float) -> None:
    """Refuse the sensors the evaluator refuses: one farther from the body than the field is
    long, or delayed past the time limit (periods T), whose delay line would hold every step."""
    check_offsets(tuple(sensors), field.bounds.xmax - field.bounds.xmin)
    check_delays(tuple(sensors), time_limit * field.period)


def checked_action(action, spec: specs.BoundedArray) -> np.ndarray:
    """``action`` as an array of ``spec``'s shape, refused when it holds another number of
    values or a non-finite one (rather than cut, broadcast or passed to MuJoCo)."""
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"the action must be numbers of shape {spec.shape} (got "
                             f"{action!r})") from None
    if array.size != int(np.prod(spec.shape)):
        raise ParameterError(f"the action must have shape {spec.shape} (got shape "
                             f"{array.shape})")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"the action must be finite (got {array.reshape(-1).tolist()})")
    return array.reshape(spec.shape)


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
        self._starts = checked_starts(starts)
        random = random_state("random", random)
        self.step_time = positive("decision step dt", dt) * field.period
        self.readout = SensorReadout(field, sensors, self.step_time, noise_seed)
        self._seed: int | None = None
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

    def reseed(self, seed: int) -> None:
        """Start over: the next episodes draw the starts a task made with ``random=seed``
        draws, and their sensor noise is keyed by ``seed`` (:func:`swimmer.sensors.
        episode_trial`), so the same seed replays them exactly, noise included."""
        self.random.seed(seed)
        self._episode, self._seed = -1, int(seed)

    def initialize_episode(self, physics) -> None:
        self._episode += 1
        physics.show_field(self.field, self.sensors[0].quantity,  # in every render
                           lambda: self.flow_time(physics))
        if self._starts is not None:
            i = self._episode % len(self._starts)
            start = self._starts.take(np.array([i]))
            trial = int(start.trial_id[0])
        else:
            start = draw_starts(self.field, 1, self.random)
            trial = episode_trial(self._seed, self._episode)
        self.phase = float(start.phase[0])
        self.set_start(physics, float(start.x[0]), float(start.y[0]), float(start.heading[0]))
        self.readout.reset(trial)
        self.status, self.fraction = RUNNING, 1.0
        self._distance = float(distance_to_source(self.field, *self.centre(physics)))
        self._last_reward = 0.0
        super().initialize_episode(physics)

    def snapshot(self) -> dict[str, np.ndarray]:
        """The episode's bookkeeping, the readout's and the stream of starts, as arrays: with
        the physics' state, what the task needs to go on as if never stopped (a checkpoint
        holds data, never pickles)."""
        return {"episode": np.array(self._episode),
                "seed": np.array(-1 if self._seed is None else self._seed),
                "status": np.array(self.status), "fraction": np.array(self.fraction),
                "phase": np.array(self.phase), "distance": np.array(self._distance),
                "last_reward": np.array(self._last_reward),
                **{f"readout_{k}": v for k, v in self.readout.snapshot().items()},
                **stream_states([self.random])}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        """Go on from :meth:`snapshot`'s state."""
        self._episode, seed = int(snapshot["episode"]), int(snapshot["seed"])
        self._seed = None if seed < 0 else seed
        self.status, self.fraction = int(snapshot["status"]), float(snapshot["fraction"])
        self.phase, self._distance = float(snapshot["phase"]), float(snapshot["distance"])
        self._last_reward = float(snapshot["last_reward"])
        self.readout.restore({k.removeprefix("readout_"): v for k, v in snapshot.items()
                              if k.startswith("readout_")})
        set_stream_states([self.random], snapshot)

    def flow_time(self, physics) -> float:
        """Time in the field: the episode's wake phase plus the simulated time."""
        return self.phase + float(physics.data.time)

    def finish_step(self, x: float, y: float, status: int, fraction: float,
                    x_previous: float, y_previous: float) -> None:
        """Record a decision step's outcome (and its reward) once the body has moved."""
        if status == SUCCESS:  # the crossing point of the goal line
            x, y = crossing(x_previous, x, fraction), crossing(y_previous, y, fraction)
        self.status, self.fraction = status, fraction
        reward = step_reward(self.field, np.array(self._distance), np.array(x), np.array(y),
                             np.array(status))
        self._last_reward = float(reward)
        self._distance = float(distance_to_source(self.field, x, y))

    flat_observation = False
    """Whether the environment flattens the observation (dm_control's ``flat_observation``),
    so that :meth:`observation_spec` describes the one array it then returns."""

    def named_observation_spec(self, physics) -> collections.OrderedDict:
        """The spec of each named observation array, before any flattening."""
        return collections.OrderedDict(
            sensors=specs.Array((len(self.sensors),), np.float64, name="sensors"))

    def observation_spec(self, physics) -> collections.OrderedDict:
        spec = self.named_observation_spec(physics)
        if not self.flat_observation:
            return spec
        size = sum(int(np.prod(s.shape)) for s in spec.values())
        return collections.OrderedDict({FLAT_OBSERVATION_KEY: specs.Array(
            (size,), np.float64, name=FLAT_OBSERVATION_KEY)})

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
        self.omega, self.speed = turn_rate(omega), swimming_speed(speed)
        super().__init__(field, sensors, **kwargs)

    def action_spec(self, physics) -> specs.BoundedArray:
        return specs.BoundedArray((1,), np.float64, -self.omega, self.omega, name="turn_rate")

    def turn_rate(self, action) -> float:
        action = checked_action(action, self.action_spec(None))
        return clip_turn(float(action[0]), self.omega)
