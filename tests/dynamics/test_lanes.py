"""The evaluator's lane kernel (several trials at once per core) against the one-trial-at-a-time
kernel the GPU also runs: trial for trial the same numbers, bit for bit, in every field kind,
every rule, with noise, thresholds, delays, two channels, the flow terms, trials that leave the
domain, time out or read NaN, and batches that do not fill the lanes."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from trailtrack.core.compiled import bound_module
from trailtrack.dynamics.evaluation import _prepare
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.dynamics.rules import INVALID, field_geometry
from trailtrack.flows.base import EMPTY_DATA, Field, FieldKernel, no_velocity
from trailtrack.flows.catalogue import DEFAULT_WAKE, open_wake
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.turbulent_plume import TurbulentPlume
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor


def _both(field: Field, swimmer, trials, *, time_limit: float = 200.0, seed: int = 3,
          velocity: bool = True):
    """The lane kernel's and the per-trial kernel's columns for the same run."""
    step, max_steps, table = _prepare(field, swimmer, trials, 0.05, time_limit)
    k = field.kernel
    kernels = bound_module("trailtrack.dynamics.rollout_kernels", sample=k.sample,
                           velocity=k.velocity)
    rule = swimmer.controller
    arguments = (velocity and field.has_velocity, k.params, k.data, trials.x, trials.y,
                 trials.heading, trials.phase, trials.trial_id, table.offset, table.quantity,
                 table.reading, table.threshold, table.noise, table.delay_steps, rule.code,
                 rule.params, swimmer.speed, swimmer.omega, step, max_steps,
                 *field_geometry(field), seed)
    return kernels.rollout(*arguments), kernels.rollout_per_trial(*arguments)


def _assert_same(lanes, per_trial):
    names = ("outcome", "steps", "elapsed", "x_end", "y_end", "agreement", "thrust")
    for name, a, b in zip(names, lanes, per_trial, strict=True):
        assert np.array_equal(a, b, equal_nan=True), f"{name} differs in " \
            f"{int(np.sum(~((a == b) | (np.isnan(a) & np.isnan(b)))))} trials"


def _sample_of(trials, every: int):
    return trials.take(np.arange(0, len(trials), every))


CASES = {
    "wave, excitatory": (TravelingWave(), "excitatory", Sensor("speed", "transverse", -0.25)),
    "wave, inhibitory, threshold": (TravelingWave(), "inhibitory",
                                    Sensor("speed", "transverse", 0.25, threshold=3.0)),
    "wave, temporal difference, noise, delay": (
        TravelingWave(), "temporal-difference",
        Sensor("speed", "transverse", -0.25, noise=0.5, delay=0.15)),
    "wave, proportional": (TravelingWave(), "proportional",
                           Sensor("speed", "transverse", -0.25, noise=0.2)),
    "laminar plume, inhibitory, longitudinal": (
        LaminarPlume(), "inhibitory", Sensor("odor", "longitudinal", 0.25, noise=0.05)),
}


@pytest.mark.parametrize("case", CASES)
def test_the_lane_kernel_ends_every_trial_exactly_as_the_per_trial_kernel(case):
    field, strategy, sensor = CASES[case]
    trials = _sample_of(protocol_trials(field), 37)  # 2,068 trials: not a multiple of the lanes
    lanes, per_trial = _both(field, make_swimmer(strategy, sensor, omega=3.0, speed=0.25),
                             trials)
    _assert_same(lanes, per_trial)
    assert 0 < (lanes[0] == 0).sum() < len(trials) or case.startswith("wave, excitatory")


def test_in_the_default_wake_with_the_flow_terms_too():
    wake = open_wake(DEFAULT_WAKE)
    trials = _sample_of(protocol_trials(wake), 53)
    swimmer = make_swimmer("excitatory", Sensor("vorticity", "transverse", -0.25 * 4.5),
                           omega=3.0, speed=0.25)
    lanes, per_trial = _both(wake, swimmer, trials)
    _assert_same(lanes, per_trial)
    assert np.nanmax(np.abs(lanes[5])) > 0.0 and np.nanmax(lanes[6]) > 0.0  # flow terms ran


def test_in_the_turbulent_plume_and_with_timeouts():
    plume = TurbulentPlume(seed=4, duration=12.0)
    trials = _sample_of(protocol_trials(plume), 97)
    swimmer = make_swimmer("temporal-difference", Sensor("odor", "raw", 0.0), omega=2.0,
                           speed=0.25, tau=1.0)
    lanes, per_trial = _both(plume, swimmer, trials, time_limit=10.0)
    _assert_same(lanes, per_trial)
    assert (lanes[0] == 2).any()  # some trials timed out


@nb.njit(inline="always")
def _nan_beyond(params, data, x, y, t, q):
    return (np.nan, np.nan, np.nan) if x > params[0] else (math.sin(3.0 * y), 0.0, 1.0)


class _NanBeyond(TravelingWave):
    """The wave's domain, but its samples are NaN downstream of ``x = -3``."""

    def __init__(self):
        super().__init__()
        self._kernel = FieldKernel(_nan_beyond, no_velocity, np.array([-3.0]), EMPTY_DATA)


def test_trials_that_read_nan_end_invalid_at_the_same_step():
    field = _NanBeyond()
    trials = _sample_of(protocol_trials(field), 41)
    swimmer = make_swimmer("excitatory", Sensor("speed", "transverse", 0.0), omega=3.0,
                           speed=0.25)
    lanes, per_trial = _both(field, swimmer, trials)
    _assert_same(lanes, per_trial)
    invalid = lanes[0] == INVALID
    assert invalid.any() and (~invalid).any() and (lanes[1][invalid] > 0).any()


def test_one_trial_and_fewer_trials_than_lanes():
    field, strategy, sensor = CASES["wave, temporal difference, noise, delay"]
    swimmer = make_swimmer(strategy, sensor)
    for count in (1, 5, 16, 17):
        trials = protocol_trials(field).take(np.arange(count) * 1000)
        _assert_same(*_both(field, swimmer, trials))
