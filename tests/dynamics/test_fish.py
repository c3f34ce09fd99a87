"""The fish's shared stepping pieces: the heading the sensors are read with, and the control
step as whole physics steps, the same for the fish task and the school."""

from __future__ import annotations

import collections

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.fish import HeadingAverage, control_substeps
from trailtrack.dynamics.protocol import Trials
from trailtrack.dynamics.school import evaluate_fish
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.fish import BraitenbergGait
from trailtrack.swimmer.sensors import Sensor
from trailtrack.tasks import suite


def test_the_heading_is_the_circular_mean_of_the_last_window():
    window, rng = 5, np.random.default_rng(0)
    average = HeadingAverage(2, window)
    start = np.array([3.1, -0.4])
    average.reset(start)
    recent = [collections.deque([h], maxlen=window) for h in start]
    for _ in range(12):
        headings = np.array([np.pi - 0.05, 0.0]) + rng.normal(0.0, 0.1, 2)
        average.append(headings)
        for body in range(2):
            recent[body].append(headings[body])
            expected = np.arctan2(np.sin(recent[body]).mean(), np.cos(recent[body]).mean())
            assert average.mean()[body] == expected
    assert abs(abs(average.mean()[0]) - np.pi) < 0.2  # across the +-pi cut: not 0


def test_a_control_step_of_whole_physics_steps_is_taken_and_any_other_refused():
    assert control_substeps(0.02, 0.002) == 10
    assert control_substeps(0.002, 0.002) == 1
    with pytest.raises(ParameterError, match=r"whole multiple of the 0\.002 physics step"):
        control_substeps(0.021, 0.002)
    with pytest.raises(ParameterError, match="whole multiple"):
        suite.load("fish", "traveling_wave", task_kwargs={"control_timestep": 0.003})
    starts = Trials(np.array([-3.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]),
                    np.arange(1))
    with pytest.raises(ParameterError, match="whole multiple"):
        evaluate_fish(TravelingWave(), Sensor(), BraitenbergGait(1), starts,
                      control_timestep=0.003, progress=False)
