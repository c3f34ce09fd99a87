"""The reduced dynamics in the traveling wave (docs/science.md section 6): its equilibria, its
symmetry, and its agreement with the evaluator."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trailtrack.analysis.stability import WaveSwimmer, basin_map, basins


@pytest.mark.parametrize("reading", ["transverse", "longitudinal"])
def test_sensor_behind_the_centre_attracts_upstream_ahead_of_it_downstream(reading):
    behind = basins(WaveSwimmer(-0.25, reading=reading), starts=400, seed=1)
    ahead = basins(WaveSwimmer(+0.25, reading=reading), starts=400, seed=1)
    assert behind["upstream"] >= 0.98, behind
    assert ahead["downstream"] >= 0.98, ahead
    neutral = basins(WaveSwimmer(0.0, reading=reading), starts=400, seed=1)
    assert max(neutral["upstream"], neutral["downstream"]) < 0.6, neutral  # l = 0: neutral


def test_heading_upstream_with_no_reading_swims_straight():
    # at theta = 0 the transverse reading is zero, so nothing turns the swimmer
    swimmer = WaveSwimmer(-0.25)
    times, z, theta = swimmer.integrate(np.array([0.3]), np.array([0.0]), 10.0, samples=11)
    np.testing.assert_allclose(theta[0], 0.0, atol=0)
    np.testing.assert_allclose(z[0], 0.3 + (swimmer.speed + 1.0) * times, rtol=1e-9)


def test_inhibitory_rule_is_the_excitatory_one_half_a_wavelength_on():
    rng = np.random.default_rng(0)
    z0, theta0 = rng.uniform(0, 1, 50), rng.uniform(-np.pi, np.pi, 50)
    _, z_ex, theta_ex = WaveSwimmer(-0.25, sign=1).integrate(z0 + 0.5, theta0, 20.0, dt=0.001)
    _, z_in, theta_in = WaveSwimmer(-0.25, sign=-1).integrate(z0, theta0, 20.0, dt=0.001)
    # sin(k (z + lambda / 2)) = -sin(k z): the same path, shifted; round-off at a switching
    # curve can delay one switch by a step, so most paths agree to the step's turn
    close = np.abs(theta_ex[:, -1] - theta_in[:, -1]) < 1e-6
    assert close.mean() > 0.9
    np.testing.assert_allclose(z_ex[close, -1] - 0.5, z_in[close, -1], atol=1e-6)


def test_basin_map_agrees_with_the_evaluator_and_resumes(tmp_path, monkeypatch):
    path = tmp_path / "stability.json"
    record = basin_map(np.array([-0.25, 0.25]), np.array([1.0]), starts=300, trials=400,
                       workers=1, path=path, progress=False)
    cells = {c["offset"]: c for c in record["cells"]}
    assert cells[-0.25]["upstream"] > 0.95 and cells[-0.25]["evaluator_success"] > 0.95
    # ahead of the centre: downstream, and the evaluator's only successes are the starts that
    # face the source already (1 heading in 20)
    assert cells[0.25]["downstream"] > 0.95 and cells[0.25]["evaluator_success"] < 0.1
    saved = json.loads(path.read_text())

    def not_again(*args, **kwargs):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr("trailtrack.analysis.stability.basins", not_again)
    again = basin_map(np.array([-0.25, 0.25]), np.array([1.0]), starts=300, trials=400,
                      workers=1, path=path, progress=False)
    assert again["cells"] == saved["cells"]
