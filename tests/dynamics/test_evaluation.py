"""The evaluation protocol and rollout: docs/science.md section 6's stability result, gradient
ascent in the laminar plume, exact straight lines in uniform flow, agreement of the compiled and
stepwise rollouts, reproducibility, and clear errors."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import FULL_TRIALS, protocol_trials
from trailtrack.dynamics.rules import OUTCOMES
from trailtrack.flows.base import EMPTY_DATA, QUANTITIES, Field, FieldKernel, no_velocity
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.turbulent_plume import TurbulentPlume
from trailtrack.flows.uniform import UniformFlow
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor


def test_protocol_grid_is_the_spec_grid():
    wave = TravelingWave()
    trials = protocol_trials(wave)
    assert len(trials) == FULL_TRIALS == 45 * 17 * 20 * 5
    xs, ys = np.unique(trials.x), np.unique(trials.y)
    assert xs.size == 45 and ys.size == 17
    assert xs.max() == pytest.approx(-1.0) and np.allclose(np.diff(xs), 0.2)
    assert ys.min() == pytest.approx(-1.6) and ys.max() == pytest.approx(1.6)
    assert np.unique(trials.heading).size == 20 and np.unique(trials.phase).size == 5
    assert trials.phase.max() < wave.period
    shifted = protocol_trials(TravelingWave(source=(2.0, 1.0)))
    np.testing.assert_allclose(shifted.x, trials.x + 2.0)
    np.testing.assert_allclose(shifted.y, trials.y + 1.0)


def test_subsets_are_seeded():
    trials = protocol_trials(TravelingWave())
    a, b, c = trials.subset(100, 1), trials.subset(100, 1), trials.subset(100, 2)
    np.testing.assert_array_equal(a.trial_id, b.trial_id)
    assert not np.array_equal(a.trial_id, c.trial_id)
    with pytest.raises(ParameterError, match="number of trials must be in"):
        trials.subset(0, 1)


@pytest.fixture(scope="module")
def wave_trials():
    """3,000 trials drawn from the full protocol grid."""
    return protocol_trials(TravelingWave()).subset(3000, 0)


def _rate(field, strategy, sensor, trials, **kwargs):
    swimmer = make_swimmer(strategy, sensor, omega=kwargs.pop("omega", 3.0))
    return evaluate(field, swimmer, trials, progress=False, **kwargs).success_rate


@pytest.mark.parametrize("strategy", ["excitatory", "inhibitory"])
def test_a_trailing_sensor_swims_upstream_and_a_leading_one_does_not(wave_trials, strategy):
    """docs/science.md section 6: for l < 0 the upstream equilibrium is stable, for l > 0 the
    downstream."""
    wave = TravelingWave()
    behind = _rate(wave, strategy, Sensor("speed", "transverse", -0.25), wave_trials)
    centre = _rate(wave, strategy, Sensor("speed", "transverse", 0.0), wave_trials)
    ahead = _rate(wave, strategy, Sensor("speed", "transverse", 0.25), wave_trials)
    assert behind > 0.98
    assert ahead < 0.1  # about 1 in 20 start facing exactly upstream, where the reading is 0
    assert ahead + 0.2 < centre < behind - 0.1


def test_gradient_ascent_finds_the_laminar_plume_source():
    plume = LaminarPlume()
    trials = protocol_trials(plume, nx=23, ny=9, spacing=0.4, n_headings=8, n_phases=1)
    rate = _rate(plume, "excitatory", Sensor("odor", "transverse", 0.0), trials)
    assert rate > 0.995


def test_straight_swimmers_in_uniform_flow_follow_exact_lines():
    """No signal, no turning: arrival, terminal y and the flow parameters are exact."""
    flow = UniformFlow()
    trials = protocol_trials(flow, n_phases=1).subset(3000, 0)
    swimmer = make_swimmer("excitatory", Sensor("speed", "transverse", -0.25))
    result = evaluate(flow, swimmer, trials, progress=False)
    c, s = np.cos(trials.heading), np.sin(trials.heading)
    with np.errstate(divide="ignore"):
        time_to_goal = np.where(c > 1e-12, -trials.x / (0.25 * np.where(c > 0, c, 1.0)), np.inf)
    y_at_goal = trials.y + 0.25 * s * time_to_goal
    arrives = (time_to_goal <= 200.0) & (np.abs(y_at_goal) <= 8.0)
    np.testing.assert_array_equal(result.success, arrives)
    ok = result.success
    np.testing.assert_allclose(result.arrival_time[ok], time_to_goal[ok], rtol=1e-9)
    np.testing.assert_allclose(result.terminal_y[ok], y_at_goal[ok], atol=1e-9)
    np.testing.assert_allclose(result.thrust[ok], s[ok] ** 2, atol=1e-9)
    np.testing.assert_array_equal(result.flow_agreement[ok], 0.0)
    assert np.all(np.isnan(result.arrival_time[~ok]))
    for compiled in (True, False):  # outcomes alone: the same trials, no flow parameters
        bare = evaluate(flow, swimmer, trials, progress=False, compiled=compiled,
                        flow_parameters=False)
        np.testing.assert_array_equal(bare.arrival_time, result.arrival_time)
        assert np.isnan(bare.thrust).all() and not bare.parameters["flow_parameters"]


class _PythonRule:
    """A controller with no compiled form, as a trained policy is."""

    n_inputs = 1
    omega = 3.0

    def __call__(self, readings):
        return -self.omega * np.sign(readings[:, 0])


@pytest.mark.parametrize(
    ("field", "strategy", "sensor"),
    [
        (TravelingWave(), "inhibitory", Sensor("speed", "transverse", -0.25, threshold=0.5)),
        (TravelingWave(), "excitatory", Sensor("pressure", "longitudinal", 0.1, noise=0.3,
                                               delay=0.1)),
        (LaminarPlume(), "proportional", Sensor("odor", "transverse", 0.0)),
        (UniformFlow(), "excitatory", Sensor("speed", "transverse", -0.25, noise=0.01)),
        (TurbulentPlume(duration=41.0, seed=3), "temporal-difference",
         Sensor("odor", "raw", 0.0)),
    ],
    ids=["threshold", "noise-delay", "proportional", "uniform-noise", "turbulent-td"],
)
def test_compiled_and_stepwise_rollouts_agree(field, strategy, sensor):
    trials = protocol_trials(field).subset(400, 5)
    swimmer = make_swimmer(strategy, sensor, gain=20.0)
    kwargs = dict(time_limit=40.0, seed=11, progress=False)
    compiled = evaluate(field, swimmer, trials, compiled=True, **kwargs)
    stepwise = evaluate(field, swimmer, trials, compiled=False, **kwargs)
    np.testing.assert_array_equal(compiled.outcome, stepwise.outcome)
    np.testing.assert_array_equal(compiled.steps, stepwise.steps)
    for name in ("arrival_time", "terminal_y", "final_x", "final_y", "flow_agreement", "thrust"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(stepwise, name), name)
    assert 0 < compiled.success_rate < 1 or strategy == "proportional"


def test_a_python_controller_plugs_into_the_same_place(wave_trials):
    wave = TravelingWave()
    sensor = Sensor("speed", "transverse", -0.25)
    python = evaluate(wave, make_swimmer("inhibitory", sensor).__class__(_PythonRule(), (sensor,)),
                      wave_trials, progress=False)
    compiled = evaluate(wave, make_swimmer("inhibitory", sensor), wave_trials, progress=False)
    assert python.parameters["kernel"] == "stepwise"
    np.testing.assert_array_equal(python.outcome, compiled.outcome)
    np.testing.assert_array_equal(python.steps, compiled.steps)


def test_delay_holds_the_first_readings_at_zero():
    """In uniform flow a raw speed sensor reads U > 0: the swimmer goes straight until its
    delayed reading arrives, then circles at Omega."""
    flow = UniformFlow()
    trials = protocol_trials(flow, nx=1, ny=1, n_headings=1, n_phases=1)
    swimmer = make_swimmer("excitatory", Sensor("speed", "raw", 0.0, delay=0.5), omega=2.0)
    result = evaluate(flow, swimmer, trials, time_limit=2.0, compiled=False, record_paths=True,
                      progress=False)
    path = result.paths[:, 0]
    straight = path[:11]  # 10 steps of 0.05 before the first reading arrives
    np.testing.assert_allclose(straight[:, 1], straight[0, 1], atol=1e-15)
    np.testing.assert_allclose(np.diff(straight[:, 0]), 0.25 * 0.05, rtol=1e-12)
    assert path[12, 1] > path[11, 1]  # then turning left, counter-clockwise


def test_same_seed_same_results_and_plume_seeds_differ():
    trials = protocol_trials(TravelingWave()).subset(1500, 2)
    noisy = make_swimmer("inhibitory", Sensor("speed", "transverse", 0.0, noise=2.0))
    a = evaluate(TravelingWave(), noisy, trials, seed=4, progress=False)
    b = evaluate(TravelingWave(), noisy, trials, seed=4, progress=False)
    c = evaluate(TravelingWave(), noisy, trials, seed=5, progress=False)
    np.testing.assert_array_equal(a.outcome, b.outcome)
    np.testing.assert_array_equal(a.arrival_time, b.arrival_time)
    assert not np.array_equal(a.steps, c.steps)
    swimmer = make_swimmer("temporal-difference", Sensor("odor", "raw", 0.0))
    runs = [evaluate(TurbulentPlume(duration=31.0, seed=s), swimmer, trials, time_limit=30.0,
                     progress=False) for s in (0, 0, 1)]
    np.testing.assert_array_equal(runs[0].steps, runs[1].steps)
    assert not np.array_equal(runs[0].steps, runs[2].steps)


def test_summary_and_record_hold_the_documented_keys(wave_trials):
    result = evaluate(TravelingWave(), make_swimmer("excitatory", Sensor()), wave_trials,
                      progress=False)
    record = result.record()
    assert set(record) == {"success_rate", "n_trials", "agent_steps", "parameters", "summary",
                           "timing"}
    assert set(record["timing"]) == {"wall_time_s", "agent_steps_per_s", "compile_s"}
    assert "compile_s" not in record["parameters"]
    assert 0.0 <= record["success_rate"] <= 1.0
    assert record["n_trials"] == len(wave_trials)
    assert record["agent_steps"] == int(result.steps.sum()) > 0
    summary = record["summary"]
    assert sum(summary["outcomes"].values()) == len(wave_trials)
    assert set(summary["outcomes"]) == set(OUTCOMES)
    assert sum(summary["histograms"]["terminal_y"]["counts"]) == summary["n_success"]
    assert record["parameters"]["swimmer"]["sensors"][0]["offset"] == 0.0


@nb.njit
def _nan_beyond(params, data, x, y, t, q):
    return (np.nan, 0.0, 0.0) if x > -3.0 else (x, 1.0, 0.0)


class _BrokenField(Field):
    quantities = QUANTITIES

    def __init__(self):
        super().__init__(FieldKernel(_nan_beyond, no_velocity, np.zeros(1), EMPTY_DATA), (0.0, 0.0),
                         None)

    wavelength = period = 1.0

    def parameters(self):
        return {}


@pytest.mark.parametrize("compiled", [True, False])
def test_nan_in_a_field_is_reported_clearly(compiled):
    trials = protocol_trials(TravelingWave(), nx=5, ny=3, n_headings=4, n_phases=1)
    swimmer = make_swimmer("excitatory", Sensor("speed", "raw", 0.0))
    message = r"_BrokenField returned NaN or infinity for speed in 60 trials.*x=-1, y="
    with pytest.raises(ParameterError, match=message):
        evaluate(_BrokenField(), swimmer, trials, compiled=compiled, progress=False)


def test_bad_run_parameters_are_refused(wave_trials):
    wave, swimmer = TravelingWave(), make_swimmer("excitatory", Sensor())
    with pytest.raises(ParameterError, match="decision step dt must be at most one period"):
        evaluate(wave, swimmer, wave_trials, dt=1.5)
    with pytest.raises(ParameterError, match="decision step dt must be > 0"):
        evaluate(wave, swimmer, wave_trials, dt=-0.05)
    with pytest.raises(ParameterError, match="time limit must be a finite"):
        evaluate(wave, swimmer, wave_trials, time_limit=math.nan)
    with pytest.raises(ParameterError, match="has no 'speed' signal"):
        evaluate(LaminarPlume(), swimmer, protocol_trials(LaminarPlume()))
    with pytest.raises(ParameterError, match=r"defined for t in .*longer duration"):
        evaluate(TurbulentPlume(duration=10.0), make_swimmer("excitatory", Sensor("odor")),
                 protocol_trials(LaminarPlume()), time_limit=20.0)


def test_a_stepwise_run_says_how_long_it_may_take_only_when_long():
    """After its first decisions a run of a Python controller projects its longest time (every
    trial still running at every decision) and says it under the bar when over a minute."""
    from trailtrack.dynamics import evaluation

    class Bar:
        def __init__(self):
            self.lines = []

        def write(self, line):
            self.lines.append(line)

    steps = evaluation.FORESIGHT_STEPS
    quick, slow = Bar(), Bar()
    evaluation._say_if_long(quick, 0.1, 4000, 76_500)  # 0.005 s a decision: 20 s at most
    evaluation._say_if_long(slow, 0.1 * steps, 4000, 76_500)  # 0.1 s a decision: 6.7 min
    assert quick.lines == []
    assert slow.lines == ["a controller that runs from Python steps all 76,500 trials one "
                          "decision at a time: up to 4,000 decisions, about 7 min here at most "
                          "(trials that end early shorten it; fewer trials run faster)"]
