"""Sweeps over sensor offset and turning radius: physics in the wave, workers, resuming."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trailtrack.analysis.sweep import grid_of, plot, sweep


def test_sweep_in_the_wave_follows_the_sensor_side_and_resumes(tmp_path, monkeypatch):
    path = tmp_path / "sweep.json"
    record = sweep("traveling-wave", offsets=np.array([-0.25, 0.25]),
                   radii=np.array([0.05, 0.2]), trials=600, workers=2, path=path,
                   progress=False)
    for strategy in ("excitatory", "inhibitory"):
        grid = grid_of(record, strategy)
        assert (grid[:, 0] > 0.97).all(), grid  # behind the centre: upstream, every radius
        assert (grid[:, 1] < 0.1).all(), grid  # ahead: downstream (1 start in 20 faces it)
    assert len(record["cells"]) == 8 and all(c["agent_steps"] > 0 for c in record["cells"])
    serial = sweep("traveling-wave", offsets=np.array([-0.25, 0.25]),
                   radii=np.array([0.05, 0.2]), trials=600, workers=1, progress=False)
    assert [c["success_rate"] for c in serial["cells"]] == \
        [c["success_rate"] for c in record["cells"]]  # workers change nothing

    def not_again(*args, **kwargs):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr("trailtrack.analysis.sweep._run_cells", not_again)
    again = sweep("traveling-wave", offsets=np.array([-0.25, 0.25]),
                  radii=np.array([0.05, 0.2]), trials=600, workers=1, path=path,
                  progress=False)
    assert again["cells"] == json.loads(path.read_text())["cells"]
    plot(record, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 5000


def test_sweep_refuses_bad_input():
    from trailtrack.core.validation import ParameterError

    with pytest.raises(ParameterError, match="turning radii"):
        sweep("traveling-wave", radii=np.array([0.0, 0.1]), trials=10, progress=False)
    with pytest.raises(ParameterError, match="strategy"):
        sweep("traveling-wave", strategies=("sideways",), trials=10, progress=False)


def test_a_sweep_under_the_study_protocol_runs_its_trials_and_records_it():
    from trailtrack.analysis.evaluate import evaluate_named

    record = sweep("traveling-wave", strategies=("inhibitory",), offsets=np.array([-0.25]),
                   radii=np.array([0.25 / 3.0]), trials=300, protocol="study", workers=1,
                   progress=False)
    assert record["parameters"]["protocol"] == "study"
    (cell,) = record["cells"]
    # the same rule, trials and protocol through the evaluate command's path
    same = evaluate_named("traveling-wave", strategy="inhibitory", offset=-0.25,
                          offset_units="lambda", protocol="study", trials=300, progress=False)
    assert cell["success_rate"] == same["success_rate"]
    text = sweep("traveling-wave", strategies=("inhibitory",), offsets=np.array([-0.25]),
                 radii=np.array([0.25 / 3.0]), trials=300, workers=1, progress=False)
    assert "protocol" not in text["parameters"]  # earlier records stay resumable


def test_a_truncated_sweep_record_is_a_one_line_error_and_not_overwritten(tmp_path):
    from click.testing import CliRunner

    from trailtrack.cli import main

    record = tmp_path / "sweep.json"
    record.write_text('{"parameters": {"flow": "traveling-wave", "cel')
    result = CliRunner().invoke(main, ["sweep", "--out", str(tmp_path), "--no-progress"])
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines()[-1].startswith(f"Error: {record} is damaged")
    assert record.read_text().endswith('"cel')  # kept for the user to inspect
