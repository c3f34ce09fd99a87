"""Temporal strategies: a delay acts as a trailing sensor; cells resume; bad input is refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trailtrack.analysis.temporal import grid_of, plot, temporal_study
from trailtrack.core.validation import ParameterError


def test_a_delay_turns_the_neutral_centre_sensor_into_a_trailing_one(tmp_path, monkeypatch):
    """In the traveling wave a sensor at the centre is neutral (docs/science.md section 6). Read
    tau late by a swimmer heading upstream, it reports the wave where the wave frame had the swimmer
    (V + lambda f) tau behind: tau = 0.2 T puts it a quarter wavelength back, where upstream
    motion is stable."""
    path = tmp_path / "temporal.json"
    record = temporal_study("traveling-wave", strategies=("excitatory", "temporal-difference"),
                            taus=(0.05, 0.2), omegas=(3.0,), trials=800, workers=1, path=path,
                            progress=False)
    delayed = grid_of(record, "excitatory")[0]
    assert delayed[1] >= 0.99  # tau = 0.2 T: l = -(0.25 + 1) 0.2 = -0.25 lambda
    assert delayed[0] < 0.95  # tau = 0.05 T: l = -0.06 lambda, nearly neutral
    assert 0.0 <= grid_of(record, "temporal-difference").min() <= 1.0

    def not_again(*args, **kwargs):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr("trailtrack.analysis.temporal._run_cells", not_again)
    again = temporal_study("traveling-wave", strategies=("excitatory", "temporal-difference"),
                           taus=(0.05, 0.2), omegas=(3.0,), trials=800, workers=1, path=path,
                           progress=False)
    assert again["cells"] == json.loads(path.read_text())["cells"]
    plot(record, tmp_path / "temporal.png")
    assert (tmp_path / "temporal.png").stat().st_size > 5000


def test_temporal_study_refuses_bad_input():
    with pytest.raises(ParameterError, match="whole number of decision steps"):
        temporal_study("traveling-wave", taus=(0.07,), trials=10, progress=False)
    with pytest.raises(ParameterError, match="gradient"):
        temporal_study("traveling-wave", reading="raw", trials=10, progress=False)
    with pytest.raises(ParameterError, match="Omega"):
        temporal_study("traveling-wave", omegas=(0.0,), trials=10, progress=False)



def test_the_two_temporal_difference_signs_are_mirror_images_in_a_symmetric_plume():
    """The laminar plume is symmetric about its axis: a reflection turns every left turn into a
    right one, so the rule from a start and its inverse from the mirror-image start (y -> -y,
    heading -> -heading) end alike, trial by trial."""
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import Trials, protocol_trials
    from trailtrack.flows.laminar_plume import LaminarPlume
    from trailtrack.swimmer.agent import make_swimmer
    from trailtrack.swimmer.sensors import Sensor

    plume = LaminarPlume()
    starts = protocol_trials(plume, nx=6, ny=5, n_phases=1)
    sy = plume.source[1]
    mirror = Trials(starts.x, 2 * sy - starts.y, np.mod(-starts.heading, 2 * np.pi),
                    starts.phase, starts.trial_id)
    runs = {}
    for name, trials in (("temporal-difference", starts),
                         ("temporal-difference-inverse", mirror)):
        swimmer = make_swimmer(name, Sensor("odor", "raw"), omega=2.0, tau=0.25)
        runs[name] = evaluate(plume, swimmer, trials, time_limit=60.0, progress=False)
    rule, inverse = runs["temporal-difference"], runs["temporal-difference-inverse"]
    assert 0.0 < rule.success_rate < 1.0
    agree = rule.outcome == inverse.outcome
    assert agree.mean() >= 0.99, agree.mean()
    np.testing.assert_allclose(rule.final_y[agree] - sy, sy - inverse.final_y[agree], atol=1e-6)
