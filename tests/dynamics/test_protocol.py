"""The named protocols (docs/science.md sections 5.1 and 5.7): the text's preset is the grid and
times every result so far used, the study's places its domain, grid and times where the study's
code puts them, and its swimmers fail and hold exactly as the straight-line kinematics say."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import (
    FULL_TRIALS,
    PROTOCOLS,
    STUDY,
    TEXT,
    Trials,
    named_protocol,
    protocol_trials,
)
from trailtrack.dynamics.rules import LEFT_DOMAIN, SUCCESS
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.uniform import UniformFlow
from trailtrack.swimmer.agent import STRATEGIES, Swimmer, make_swimmer
from trailtrack.swimmer.sensors import Sensor

FOIL_SOURCE = (-0.75, 0.0)
"""The foil's trailing edge in trailtrack's frame: the study's frame is this one mirrored in x,
with the pivot at the origin."""


class AlwaysTurn:
    """A policy stepped from Python that asks for the largest left turn whatever it reads."""

    n_inputs, omega = 1, 3.0

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        return np.full(len(readings), self.omega)


def test_the_text_protocol_is_the_grid_and_times_every_earlier_result_used():
    wave = TravelingWave()
    ours, grid = TEXT.trials(wave), protocol_trials(wave)
    for name in ("x", "y", "heading", "phase", "trial_id"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(grid, name))
    assert TEXT.field(wave) is wave
    assert (TEXT.dt_periods(wave), TEXT.time_limit_periods(wave)) == (0.05, 200.0)


def test_the_study_grid_lies_where_the_study_code_puts_it_in_the_foil_wake():
    field = UniformFlow(source=FOIL_SOURCE)
    trials = STUDY.trials(field)
    assert len(trials) == FULL_TRIALS
    # the study's frame: x_study = -x, 45 points from 2 to 11 L behind the pivot
    np.testing.assert_allclose(np.unique(-trials.x), np.linspace(2.0, 11.0, 45), atol=1e-12)
    np.testing.assert_allclose(np.unique(trials.y), np.linspace(-1.6, 1.6, 17), atol=1e-12)
    np.testing.assert_allclose(np.unique(trials.phase), [0.0, 0.2, 0.4, 0.6, 0.8])
    assert np.unique(trials.heading).size == 20


def test_the_study_domain_fails_a_swimmer_where_the_study_code_does():
    field = STUDY.field(UniformFlow(source=FOIL_SOURCE))
    b = field.bounds
    # |y| > 6, x_study < -2.5 (upstream of the pivot), x_study > 20.5 (downstream)
    assert (b.xmin, b.xmax, b.ymin, b.ymax) == pytest.approx((-20.5, 2.5, -6.0, 6.0))


def test_the_study_times_are_its_steps_of_0_05_time_units_for_4070_decisions():
    for period in (0.8, 2.0, 4.9):
        field = TravelingWave(frequency=1.0 / period)
        assert STUDY.dt_periods(field) * field.period == pytest.approx(0.05)
        assert round(STUDY.time_limit_periods(field) / STUDY.dt_periods(field)) == 4070
        assert round(STUDY.episode_periods(field) / STUDY.dt_periods(field)) == 1900


def test_a_swimmer_heading_downstream_leaves_the_study_domain_at_its_far_edge():
    field = STUDY.field(UniformFlow(source=FOIL_SOURCE))
    # in uniform flow the speed gradient is exactly zero: the rule never turns
    swimmer = make_swimmer("excitatory", Sensor("speed", "transverse", -0.25))
    start = Trials(np.array([-3.0]), np.array([0.5]), np.array([np.pi]), np.zeros(1),
                   np.zeros(1, np.int64))
    dt, limit = STUDY.dt_periods(field), STUDY.time_limit_periods(field)
    result = evaluate(field, swimmer, start, dt=dt, time_limit=limit, progress=False)
    assert result.outcome[0] == LEFT_DOMAIN
    # the first step past x = -20.5: (20.5 - 3) / V time units
    assert result.steps[0] == int(np.floor((20.5 - 3.0) / 0.25 / 0.05)) + 1
    assert result.final_x[0] < -20.5 <= result.final_x[0] + 0.25 * 0.05


def test_a_policy_reading_nothing_holds_its_course_under_the_study_protocol_only():
    field = STUDY.field(UniformFlow(source=FOIL_SOURCE))
    swimmer = Swimmer(AlwaysTurn(), (Sensor("odor", "transverse", -0.25),))
    start = Trials(np.array([-5.0]), np.array([0.3]), np.zeros(1), np.zeros(1),
                   np.zeros(1, np.int64))
    dt, limit = STUDY.dt_periods(field), STUDY.time_limit_periods(field)
    held = evaluate(field, swimmer, start, dt=dt, time_limit=limit, progress=False,
                    hold_when_blank=True)
    # straight upstream from x = -5 to the trailing edge at -0.75: 4.25 / V time units
    assert held.outcome[0] == SUCCESS
    assert held.arrival_time[0] == pytest.approx(4.25 / 0.25)
    assert held.terminal_y[0] == pytest.approx(0.3)
    circling = evaluate(field, swimmer, start, dt=dt, time_limit=limit, progress=False)
    assert circling.outcome[0] != SUCCESS  # a circle of radius V / Omega never reaches it


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_compiled_rule_already_holds_its_course_on_blank_readings(strategy):
    swimmer = make_swimmer(strategy, Sensor())
    blank = np.zeros((3, swimmer.controller.n_inputs))
    np.testing.assert_array_equal(swimmer.controller(blank), 0.0)


def test_an_unknown_protocol_is_refused_with_the_choices():
    with pytest.raises(ParameterError, match="text, study"):
        named_protocol("paper")
    assert tuple(PROTOCOLS) == ("text", "study")


@pytest.mark.parametrize("column", ["x", "y", "heading", "phase", "trial_id"])
def test_trials_with_a_column_of_another_length_are_refused(column):
    """The compiled kernels read every column at each trial's index: a shorter column once
    let them read past its end and report success 1.0."""
    columns = {name: np.zeros(4) for name in ("x", "y", "heading", "phase")}
    columns["trial_id"] = np.arange(4)
    columns[column] = columns[column][:3]
    with pytest.raises(ParameterError, match="of one length"):
        Trials(**columns)
    columns[column] = np.zeros(4)
    if column != "trial_id":
        columns[column][1] = np.nan
        with pytest.raises(ParameterError, match="must be finite"):
            Trials(**columns)
