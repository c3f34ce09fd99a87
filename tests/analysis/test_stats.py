"""Trajectory statistics: analytic outcomes in uniform flow, gradient directions in the wave."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.analysis.stats import part, plot, trajectory_statistics
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.uniform import UniformFlow


def test_a_swimmer_that_never_turns_has_the_thrust_of_its_heading(tmp_path):
    """Uniform flow has no gradient: every swimmer keeps its heading, so along a successful
    straight path the thrust parameter is sin^2(theta_0) (v = 0), the flow agreement 0, and the
    arrival time the streamwise distance over V cos(theta_0)."""
    record = trajectory_statistics("uniform", trials=2000, path_trials=50, path=None,
                                   progress=False)
    outcomes = part(record, "outcomes")
    field = UniformFlow()
    starts = protocol_trials(field).subset(2000, seed=0)
    c, s = np.cos(starts.heading), np.sin(starts.heading)
    with np.errstate(divide="ignore"):
        time = (field.source[0] - starts.x) / (0.25 * c)
    y = starts.y + s * 0.25 * time
    b = field.bounds
    ok = (c > 1e-12) & (y > b.ymin) & (y < b.ymax) & (time <= 200 * field.period)
    assert outcomes["success_rate"] == pytest.approx(ok.mean(), abs=1e-12)
    assert outcomes["thrust"]["mean"] == pytest.approx(np.mean(s[ok] ** 2), rel=1e-9)
    assert outcomes["flow_agreement"]["mean"] == 0.0
    assert outcomes["arrival_time_periods"]["mean"] == pytest.approx(
        np.mean(time[ok]) / field.period, rel=1e-6)
    assert sum(outcomes["terminal_y"]["counts"]) == ok.sum()
    assert part(record, "directions")["grid"]["n"] == 0  # no gradient anywhere


def test_two_runs_of_the_same_statistics_write_the_same_bytes(tmp_path):
    """A study record holds what was run and what came of it, no wall times: two runs of the
    command, each into its own folder, write byte-identical records."""
    from click.testing import CliRunner

    from trailtrack.cli import main

    written = []
    for run in ("first", "second"):
        result = CliRunner().invoke(main, [
            "stats", "--field", "traveling-wave", "--trials", "30", "--path-trials", "5",
            "--no-progress", "--out", str(tmp_path / run)])
        assert result.exit_code == 0, result.output
        written.append((tmp_path / run / "stats.json").read_bytes())
    assert written[0] == written[1]
    assert b"wall_time" not in written[0] and b"compile_s" not in written[0]


def test_gradient_directions_in_the_wave_lie_along_the_stream_and_the_run_resumes(
        tmp_path, monkeypatch):
    path = tmp_path / "stats.json"
    record = trajectory_statistics("traveling-wave", trials=1000, path_trials=40, path=path,
                                   progress=False)
    directions = part(record, "directions")
    for key in ("grid", "paths", "successful_paths"):
        d = directions[key]
        assert d["n"] > 1000
        assert d["cross_stream_fraction"] == 0.0
        assert d["axial_resultant_length"] == pytest.approx(1.0, abs=1e-9)  # 0 or pi only
        counts = np.array(d["counts"])
        assert counts[0] + counts[len(counts) // 2] == d["n"]
    assert directions["successful_paths"]["n"] <= directions["paths"]["n"]
    assert part(record, "outcomes")["success_rate"] == 1.0

    def not_again(*args, **kwargs):
        raise AssertionError("a finished part was computed again")

    monkeypatch.setattr("trailtrack.dynamics.evaluation.evaluate", not_again)
    again = trajectory_statistics("traveling-wave", trials=1000, path_trials=40, path=path,
                                  progress=False)
    assert again == record
    plot(record, tmp_path / "stats.png")
    assert (tmp_path / "stats.png").stat().st_size > 10_000


def test_under_the_studys_protocol_the_statistics_run_its_step_limit_and_grid():
    """The study's protocol: steps of 0.05 L/U, a limit of 203.5 L/U and its start grid; the
    wave's gradient still lies along the stream everywhere its swimmers go."""
    from trailtrack.dynamics.protocol import STUDY
    from trailtrack.flows.traveling_wave import TravelingWave

    record = trajectory_statistics("traveling-wave", protocol="study", trials=300,
                                   path_trials=30, progress=False)
    period = TravelingWave().period
    assert record["parameters"]["protocol"] == "study"
    assert record["parameters"]["time_limit_periods"] == pytest.approx(
        STUDY.time_limit / period)
    assert part(record, "outcomes")["n_trials"] == 300
    directions = part(record, "directions")
    assert directions["successful_paths"]["n"] > 0
    for key in ("grid", "paths", "successful_paths"):
        assert directions[key]["cross_stream_fraction"] == 0.0
