"""Robustness to the decision step and the threshold: blind swimmers, resuming, policies."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.analysis.robustness import curves, robustness
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.traveling_wave import TravelingWave


def _straight_successes(trials: int) -> float:
    """The fraction of protocol starts whose straight path meets the goal line in the domain
    within the 200 T time limit (V = 0.25): what a swimmer that never turns achieves."""
    wave = TravelingWave()
    b, chosen = wave.bounds, protocol_trials(wave).subset(trials, seed=0)
    c, s = np.cos(chosen.heading), np.sin(chosen.heading)
    with np.errstate(divide="ignore"):
        distance = (wave.source[0] - chosen.x) / c
    y = chosen.y + s * distance
    return float(np.mean((c > 1e-12) & (y > b.ymin) & (y < b.ymax) & (distance <= 50.0)))


def test_rules_are_robust_at_the_default_step_and_blind_above_every_gradient(tmp_path,
                                                                           monkeypatch):
    path = tmp_path / "robustness.json"  # its cells on worker processes (one per core)
    record = robustness("traveling-wave", dts=(0.05, 0.5), thresholds=(0.0, 1.5), trials=500,
                        path=path, progress=False)
    blind = _straight_successes(500)
    for rule in ("excitatory", "inhibitory"):
        c = curves(record, rule)
        assert c["dt"][0, 1] == 1.0  # dt = 0.05 T, sensor a quarter wavelength behind
        # s_min above the largest gradient: every reading is 0, the swimmer never turns
        assert c["threshold"][-1, 1] == pytest.approx(blind, abs=1e-12)
    assert 0.2 < blind < 0.5

    def not_again(*args, **kwargs):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr("trailtrack.dynamics.evaluation.evaluate", not_again)
    again = robustness("traveling-wave", dts=(0.05, 0.5), thresholds=(0.0, 1.5), trials=500,
                       workers=1, path=path, progress=False)
    assert again["cells"] == record["cells"]


def test_trained_policies_join_the_rules_on_the_same_trials(tmp_path):
    from trailtrack.core.validation import ParameterError
    from trailtrack.train.ppo import TrainConfig, train_instance

    folder = tmp_path / "instance-00"
    train_instance(TrainConfig(episodes=16, checkpoint_episodes=16, n_envs=8, time_limit=10.0),
                   folder)
    record = robustness("traveling-wave", policies=(folder,), dts=(0.05,), thresholds=(0.0,),
                        trials=200, workers=1, progress=False)
    assert record["parameters"]["subjects"] == ["excitatory", "inhibitory",
                                                "policy instance-00"]
    assert 0.0 <= curves(record, "policy instance-00")["dt"][0, 1] <= 1.0
    with pytest.raises(ParameterError, match="trained in traveling-wave"):
        robustness("laminar-plume", quantity="odor", policies=(folder,), trials=10,
                   progress=False)
