"""``trailtrack evaluate3d``: its record and picture, volume files, and clear errors."""

from __future__ import annotations

import json

from click.testing import CliRunner

from trailtrack.cli import main


def test_evaluate3d_writes_json_and_a_picture(tmp_path):
    runner = CliRunner()
    out, picture = tmp_path / "result.json", tmp_path / "paths.png"
    result = runner.invoke(main, [
        "evaluate3d", "--field", "wave3d", "--strategy", "inhibitory", "--offset", "-0.25",
        "--trials", "300", "--time-limit", "80", "--seed", "2", "--json", str(out),
        "--plot", str(picture), "--plot-trials", "6", "--no-progress",
    ])
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    assert record["n_trials"] == 300 and 0.8 < record["success_rate"] <= 1.0
    summary = record["summary"]
    assert sum(summary["outcomes"].values()) == 300
    assert sum(summary["histograms"]["terminal_z"]["counts"]) == summary["n_success"]
    parameters = record["parameters"]
    assert parameters["agent"]["strategy"] == "inhibitory"
    assert parameters["agent"]["sensor"]["offset"] == -0.25
    assert parameters["time_limit_periods"] == 80 and parameters["seed"] == 2
    assert parameters["field"]["bounds"] == [-24, 8, -8, 8, -8, 8]
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "success" in result.output and "wrote" in result.output


def test_evaluate3d_reads_a_volume_file_and_refuses_bad_input(tmp_path, gridded_wave):
    runner = CliRunner()
    path = tmp_path / "wave.npz"
    gridded_wave.save(path)
    result = runner.invoke(main, ["evaluate3d", "--field", str(path), "--offset", "-0.25",
                                  "--offset-units", "L", "--trials", "200", "--time-limit",
                                  "60", "--no-progress", "--json", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.output
    record = json.loads((tmp_path / "r.json").read_text())
    assert record["parameters"]["field"]["name"] == "traveling-wave-3d-gridded"
    assert record["success_rate"] > 0.8
    for arguments, message in ((["--dt", "0"], "decision step dt must be > 0"),
                               (["--field", "nowhere"], "unknown 3D flow 'nowhere'"),
                               (["--omega", "-1"], "turn rate Omega must be > 0")):
        result = runner.invoke(main, ["evaluate3d", "--trials", "5", "--no-progress",
                                      *arguments])
        assert result.exit_code == 2 and message in result.output, result.output
