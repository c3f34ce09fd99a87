"""A trained actor in the evaluator's compiled rollout (its lanes run swimmer/network.py's
layers): it decides there what it decides stepped from Python, bit for bit, with noise, a
threshold, compressed readings and the study's hold where every reading is zero; and it runs
stepwise wherever the kernel cannot hold it."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.uniform import UniformFlow
from trailtrack.swimmer import Sensor, Swimmer
from trailtrack.swimmer.network import MAX_INPUTS
from trailtrack.train.policy import PolicyController
from trailtrack.train.weights import PolicyWeights


def _weights(n_inputs: int, widths: tuple[int, ...], scale: float | None,
             squash: bool) -> PolicyWeights:
    """An actor that turns away from the last reading's sign (the inhibitory rule on the tail
    sensor, through a steep first unit), with seeded small weights everywhere else."""
    rng = np.random.default_rng(len(widths) + n_inputs)
    sizes = (n_inputs, *widths, 1)
    tensors = {}
    names = [f"mlp_extractor.policy_net.{2 * k}" for k in range(len(widths))] + ["action_net"]
    for name, fan_in, fan_out in zip(names, sizes[:-1], sizes[1:], strict=True):
        weight = rng.normal(scale=0.1, size=(fan_out, fan_in)).astype(np.float32)
        weight[0, -1 if name.endswith(".0") else 0] = 20.0 if name != "action_net" else -3.0
        tensors[f"{name}.weight"] = weight
        tensors[f"{name}.bias"] = rng.normal(scale=0.05, size=fan_out).astype(np.float32)
    return PolicyWeights(tensors, "tanh", n_inputs, scale, np.array([-1.0]), np.array([1.0]),
                         action_activation="tanh" if squash else None)


@pytest.mark.parametrize(
    ("n_inputs", "widths", "scale", "squash", "noise", "threshold", "hold"),
    [(2, (64, 32), None, True, 0.0, 0.0, True),  # the study's actor, raw readings, its hold
     (1, (64, 64), 0.3, False, 0.05, 0.0, False),  # trailtrack's preset: compressed, unsquashed
     (3, (5,), 0.3, True, 0.0, 0.4, True)],  # an odd width, a threshold: readings of 0 held
    ids=["study", "compressed-noisy", "odd-width-threshold"],
)
def test_a_policy_decides_in_the_compiled_rollout_what_it_decides_stepped(
        n_inputs, widths, scale, squash, noise, threshold, hold):
    wave = TravelingWave()
    offsets = (0.25, 0.0, -0.25)[-n_inputs:] if n_inputs > 1 else (-0.25,)
    sensors = tuple(Sensor("speed", "transverse", o, noise=noise, threshold=threshold)
                    for o in offsets)
    swimmer = Swimmer(PolicyController(_weights(n_inputs, widths, scale, squash), 3.0), sensors)
    trials = protocol_trials(wave).subset(600, 2)
    runs = [evaluate(wave, swimmer, trials, time_limit=40.0, seed=4, progress=False,
                     compiled=compiled, hold_when_blank=hold) for compiled in (None, False)]
    compiled, stepwise = runs
    assert (compiled.parameters["kernel"], stepwise.parameters["kernel"]) == (
        "compiled", "stepwise")
    np.testing.assert_array_equal(compiled.outcome, stepwise.outcome)
    np.testing.assert_array_equal(compiled.steps, stepwise.steps)
    for name in ("arrival_time", "final_x", "final_y", "flow_agreement", "thrust"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(stepwise, name), name)
    assert 0.2 < compiled.success_rate < 1.0  # the actor follows the wave from some starts


def test_the_hold_keeps_a_policy_straight_where_it_reads_only_zeros():
    """Transverse speed reads 0 in uniform flow: held, the policy goes straight downstream of
    nothing and times out having swum a straight line; not held, its bias turns it."""
    flow = UniformFlow()
    weights = _weights(2, (8,), None, True)
    weights.tensors["action_net.bias"][:] = 0.5  # a turn where it reads nothing
    swimmer = Swimmer(PolicyController(weights, 3.0), (Sensor("speed", "transverse", 0.25),
                                                       Sensor("speed", "transverse", -0.25)))
    trials = protocol_trials(flow, nx=2, ny=2, n_headings=2, n_phases=1)
    held, free = (evaluate(flow, swimmer, trials, time_limit=2.0, progress=False,
                           hold_when_blank=hold) for hold in (True, False))
    assert held.parameters["kernel"] == "compiled"
    speed, duration = swimmer.speed, held.steps * 0.05 * flow.period
    travelled = np.hypot(held.final_x - trials.x, held.final_y - trials.y)
    np.testing.assert_allclose(travelled, speed * duration, rtol=1e-12)
    free_travelled = np.hypot(free.final_x - trials.x, free.final_y - trials.y)
    assert (free_travelled < speed * free.steps * 0.05 * flow.period - 1e-6).all()


def test_a_policy_the_kernel_cannot_hold_runs_stepwise_and_cuda_refuses_it():
    wave = TravelingWave()
    wide = PolicyController(_weights(MAX_INPUTS + 1, (4,), None, True), 3.0)
    assert wide.code is None
    sensors = tuple(Sensor("speed", "transverse", 0.01 * k) for k in range(MAX_INPUTS + 1))
    trials = protocol_trials(wave).subset(20, 1)
    result = evaluate(wave, Swimmer(wide, sensors), trials, time_limit=5.0, progress=False)
    assert result.parameters["kernel"] == "stepwise"
    with pytest.raises(ParameterError, match="no compiled form"):
        evaluate(wave, Swimmer(wide, sensors), trials, time_limit=5.0, progress=False,
                 compiled=True)
    study = PolicyController(_weights(2, (64, 32), None, True), 3.0)
    with pytest.raises(ParameterError, match="device cuda runs compiled rules only"):
        evaluate(wave, Swimmer(study, sensors[:2]), trials, progress=False, device="cuda")
