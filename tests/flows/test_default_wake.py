"""The shipped default wake: the cylinder at Re 200 made by the project's own generator."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.catalogue import DEFAULT_WAKE, open_wake
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor


@pytest.fixture(scope="module")
def wake():
    return open_wake("default")


def test_it_is_small_and_records_how_it_was_made(wake):
    assert DEFAULT_WAKE.stat().st_size < 10e6
    meta = wake.metadata
    assert meta["command"].startswith("trailtrack wake generate cylinder-re200")
    assert meta["pack_command"].startswith("trailtrack wake pack cylinder-re200")
    assert meta["solver"] == "pylbm" and meta["reynolds"] == 200.0
    assert wake.bounds.as_tuple() == pytest.approx((-24.0, 8.0, -8.0, 8.0), abs=0.2)


def test_it_sheds_at_the_cylinder_strouhal_number_with_a_wake_deficit(wake):
    assert wake.metadata["strouhal"] == pytest.approx(0.2, rel=0.1)
    assert wake.period == pytest.approx(1.0 / wake.metadata["strouhal"])
    x = np.linspace(-8.0, -2.0, 13)
    points = np.column_stack([x, np.zeros_like(x)])
    mean_u = np.mean([wake.velocity(points, t).velocity[:, 0] for t in wake.t], axis=0)
    assert np.all(mean_u > -0.95)  # the free stream is u = -1: a deficit on the centreline
    # the street's wavelength is its phase speed (a little under U) times the period
    assert 0.7 * wake.period < wake.wavelength < 1.0 * wake.period


@pytest.mark.parametrize("quantity", ["speed", "pressure", "vorticity", "odor"])
def test_far_field_gradient_noise_is_small_against_the_wake(wake, quantity):
    """Swimmers act on the sign of tiny far-field gradients: the unsteady part of the gradient
    far from the wake must be small against the wake's."""
    rng = np.random.default_rng(0)

    def unsteady_gradient(xlim, ylim):
        points = np.column_stack([rng.uniform(*xlim, 400), rng.uniform(*ylim, 400)])
        grads = np.stack([wake.sample(quantity, points, t).gradient for t in wake.t])
        return np.sqrt(np.mean((grads - grads.mean(axis=0)) ** 2))

    far = unsteady_gradient((-20.0, 4.0), (5.5, 7.5))
    near = unsteady_gradient((-10.0, -1.0), (-1.5, 1.5))
    assert far < 0.05 * near


def test_the_evaluator_runs_in_it_and_trailing_sensors_reach_the_source(wake):
    trials = protocol_trials(wake).subset(2000, 1)
    swimmer = make_swimmer("excitatory", Sensor("vorticity-magnitude", "transverse",
                                                -0.25 * wake.wavelength))
    result = evaluate(wake, swimmer, trials, progress=False)
    assert result.success_rate > 0.8
    assert np.isfinite(result.flow_agreement[result.success]).all()


def test_sensed_vorticity_is_the_flows_signed_vorticity_and_its_magnitude_its_size(wake):
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-15.0, 1.0, 3000), rng.uniform(-3.0, 3.0, 3000)])
    for t in (0.0, 0.37 * wake.period):
        signed = wake.sample("vorticity", points, t)
        size = wake.sample("vorticity-magnitude", points, t)
        np.testing.assert_array_equal(signed.value, wake.velocity(points, t).vorticity)
        np.testing.assert_array_equal(size.value, np.abs(signed.value))
        sign = np.where(signed.value >= 0.0, 1.0, -1.0)[:, None]
        np.testing.assert_array_equal(size.gradient, sign * signed.gradient)
    assert (signed.value < 0).mean() > 0.2 and (signed.value > 0).mean() > 0.2


def test_signed_vorticity_rules_reach_the_goal_line_on_mirrored_rows_beside_the_source(wake):
    """The street's two rows carry vorticity of opposite signs, and flipping the rule's sign
    swaps which one it climbs: the two rules cross the goal line on mirrored sides, well off
    the centreline, where the magnitude's rule ends near it (the study's swimmers that "move
    upstream but miss the source")."""
    trials = protocol_trials(wake).subset(300, 0)
    ends = {}
    for quantity in ("vorticity", "vorticity-magnitude"):
        for strategy in ("excitatory", "inhibitory"):
            sensor = Sensor(quantity, "transverse", -0.25 * wake.wavelength)
            result = evaluate(wake, make_swimmer(strategy, sensor), trials, progress=False,
                              flow_parameters=False)
            assert result.success_rate > 0.8 or quantity != "vorticity", (quantity, strategy)
            ends[quantity, strategy] = np.median(result.terminal_y[result.success])
    excitatory, inhibitory = ends["vorticity", "excitatory"], ends["vorticity", "inhibitory"]
    assert min(abs(excitatory), abs(inhibitory)) > 1.5  # body lengths off the centreline
    assert excitatory * inhibitory < 0 and abs(excitatory + inhibitory) < 0.5
    assert abs(ends["vorticity-magnitude", "excitatory"]) < 0.5
