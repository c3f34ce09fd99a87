"""Body-mounted sensors (docs/science.md section 3): where they sit, what they read, how they are
impaired.

A sensor at offset ``l`` along the body (``l > 0`` ahead of the centre, ``l < 0`` behind) reads a
quantity ``g`` as its transverse gradient ``n . grad g``, its longitudinal gradient
``t . grad g`` or its raw value, with ``t = (cos theta, sin theta)`` the heading and ``n`` the left
normal. Impairments, in the order a real sensor suffers them: additive Gaussian noise, a detection
threshold ``s_min`` below which the reading is 0, and a delay ``tau`` (the controller sees the
reading taken ``tau`` ago, and nothing before the first ``tau``).

Noise comes from a counter-based generator keyed by (seed, trial, step, channel), so a trial's
noise is the same whatever else runs beside it, in whatever order, on however many threads. In
the training and Gymnasium environments the trial is the episode: its count since the
environment was last seeded, offset by that seed (:func:`episode_trial`), so that seeding
again replays the noise and no two seeds share it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numba as nb
import numpy as np

from trailtrack.core.validation import ParameterError, choice, finite, non_negative
from trailtrack.flows.base import QUANTITIES, Field

READINGS: tuple[str, ...] = ("transverse", "longitudinal", "raw")
TRANSVERSE, LONGITUDINAL, RAW = 0, 1, 2


@dataclass(frozen=True)
class Sensor:
    """One sensing channel: a quantity read at a body offset, with its impairments.

    Attributes:
        quantity: one of ``speed``, ``pressure``, ``vorticity``, ``odor``.
        reading: ``transverse`` (n . grad g), ``longitudinal`` (t . grad g) or ``raw`` (g).
        offset: position ``l`` along the body axis from the centre, in units of L.
        threshold: detection threshold ``s_min``; readings with ``|s| < s_min`` are 0.
        noise: standard deviation of additive Gaussian noise.
        delay: time ``tau`` between taking a reading and the controller seeing it.
    """

    quantity: str = "speed"
    reading: str = "transverse"
    offset: float = 0.0
    threshold: float = 0.0
    noise: float = 0.0
    delay: float = 0.0

    def __post_init__(self) -> None:
        choice("sensor quantity", self.quantity, QUANTITIES)
        choice("sensor reading", self.reading, READINGS)
        finite("sensor offset", self.offset)
        non_negative("sensor threshold s_min", self.threshold)
        non_negative("sensor noise", self.noise)
        non_negative("sensor delay tau", self.delay)

    def delay_steps(self, dt: float) -> int:
        """The delay as a whole number of decision steps ``dt``."""
        steps = round(self.delay / dt)
        if abs(steps * dt - self.delay) > 1e-9 * max(1.0, self.delay):
            raise ParameterError(
                f"sensor delay tau must be a whole number of decision steps dt = {dt:g} "
                f"(got {self.delay:g}; nearest allowed: {steps * dt:g})"
            )
        return steps


def check_offsets(sensors: tuple[Sensor, ...], extent: float) -> None:
    """Refuse a sensor farther from the body than the field is long (``extent``, L): it
    would read outside the field wherever the swimmer is."""
    for sensor in sensors:
        if abs(sensor.offset) > extent:
            raise ParameterError(f"sensor offset l ({sensor.offset:g} L) must be within the "
                                 f"field's length ({extent:g} L) of the body")


def check_delays(sensors: tuple[Sensor, ...], time_limit: float) -> None:
    """Refuse a sensor delay longer than the trial (``time_limit``, time units): its
    swimmer would never read anything, and its delay line would hold every step of it."""
    for sensor in sensors:
        if sensor.delay > time_limit:
            raise ParameterError(f"sensor delay tau ({sensor.delay:g}) must be at most the "
                                 f"time limit ({time_limit:g}, in time units)")


@dataclass(frozen=True)
class SensorTable:
    """Several sensors as the flat arrays compiled code reads."""

    offset: np.ndarray
    quantity: np.ndarray
    reading: np.ndarray
    threshold: np.ndarray
    noise: np.ndarray
    delay_steps: np.ndarray

    @classmethod
    def build(cls, sensors: tuple[Sensor, ...], quantity_ids: list[int], dt: float) -> SensorTable:
        return cls(
            offset=np.array([s.offset for s in sensors], dtype=np.float64),
            quantity=np.array(quantity_ids, dtype=np.int64),
            reading=np.array([READINGS.index(s.reading) for s in sensors], dtype=np.int64),
            threshold=np.array([s.threshold for s in sensors], dtype=np.float64),
            noise=np.array([s.noise for s in sensors], dtype=np.float64),
            delay_steps=np.array([s.delay_steps(dt) for s in sensors], dtype=np.int64),
        )


def make_sensors(field: Field, quantity: str, reading: str = "transverse",
                 offsets: tuple[float, ...] = (0.25, -0.25), offset_units: str = "L",
                 threshold: float = 0.0, noise: float = 0.0,
                 delay: float = 0.0) -> tuple[Sensor, ...]:
    """One sensor per offset, all reading ``quantity`` the same way."""
    choice("offset units", offset_units, ("L", "lambda"))
    scale = field.wavelength if offset_units == "lambda" else 1.0
    if isinstance(offsets, (str, bytes)) or not isinstance(offsets, Iterable):
        raise ParameterError("sensor offsets must be a sequence of numbers, one per sensor, "
                             f"e.g. (0.25, -0.25) (got {type(offsets).__name__})")
    offsets = [finite("sensor offset", o) for o in offsets]
    if not offsets:
        raise ParameterError("a task needs at least one sensor offset")
    return tuple(Sensor(quantity, reading, o * scale, threshold, noise, delay)
                 for o in offsets)


@nb.njit(cache=True, error_model="numpy", inline="always")
def sensor_position(x, y, cos_theta, sin_theta, offset):
    """Where a sensor at body offset ``l`` sits on an agent at ``(x, y)`` heading ``theta``."""
    return x + offset * cos_theta, y + offset * sin_theta


@nb.njit(cache=True, error_model="numpy", inline="always")
def reading_of(value, gx, gy, cos_theta, sin_theta, reading):
    """What a sensor reads from a sampled value and gradient: ``n . grad g``, ``t . grad g``
    or ``g``, with ``t = (cos theta, sin theta)`` the heading and ``n`` the left normal."""
    transverse = -sin_theta * gx + cos_theta * gy
    longitudinal = cos_theta * gx + sin_theta * gy  # both, then a selection: no branch
    return transverse if reading == TRANSVERSE else (
        longitudinal if reading == LONGITUDINAL else value)


EPISODES_PER_SEED = 2**32
"""Episodes an environment may run after one seeding before its noise keys meet the next
seed's."""

EPISODE_SEED_LIMIT = 2**63 // EPISODES_PER_SEED - 1
"""Seeds an environment is reset with lie below this (``2^31 - 1``): the noise key of their
episodes, :func:`episode_trial`, is a signed 64-bit integer in the compiled kernels."""


def episode_trial(seed: int | None, episode: int) -> int:
    """The noise key's trial of the ``episode``-th episode (from 0) since seeding with
    ``seed`` (None: never seeded)."""
    return (0 if seed is None else (int(seed) + 1) * EPISODES_PER_SEED) + int(episode)


@nb.njit(cache=True)
def _splitmix64(z):
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True)
def gaussian(seed, trial, step, channel):
    """A standard normal deviate determined by ``(seed, trial, step, channel)`` (Box-Muller)."""
    key = _splitmix64(np.uint64(seed))
    key = _splitmix64(key ^ np.uint64(trial))
    key = _splitmix64(key ^ np.uint64(step))
    key = _splitmix64(key ^ np.uint64(channel))
    u1 = (float(key >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)
    u2 = float(_splitmix64(key) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@nb.njit(cache=True, error_model="numpy")
def noisy(value, noise, seed, trial, step, channel):
    """The reading with the channel's noise added."""
    if noise > 0.0:
        value += noise * gaussian(seed, trial, step, channel)
    return value


@nb.njit(cache=True, error_model="numpy", inline="always")
def detected(value, threshold):
    """The reading after the channel's detection threshold (0 below it)."""
    return 0.0 if abs(value) < threshold else value


@nb.njit(cache=True, error_model="numpy")
def impair(value, threshold, noise, seed, trial, step, channel):
    """Add the channel's noise, then apply its detection threshold."""
    return detected(noisy(value, noise, seed, trial, step, channel), threshold)


@nb.njit(cache=True)
def read_batch(value, gx, gy, cos_theta, sin_theta, reading):
    """:func:`reading_of` over arrays of agents (one reading mode)."""
    out = np.empty(value.size)
    for i in range(value.size):
        out[i] = reading_of(value[i], gx[i], gy[i], cos_theta[i], sin_theta[i], reading)
    return out


@nb.njit(cache=True)
def impair_batch(value, threshold, noise, seed, trial, step, channel):
    """:func:`impair` over arrays of agents (``trial`` their trial ids) at one step."""
    out = np.empty(value.size)
    for i in range(value.size):
        out[i] = impair(value[i], threshold, noise, seed, trial[i], step, channel)
    return out
