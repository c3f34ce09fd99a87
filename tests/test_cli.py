"""The ``trailtrack`` command: help, the evaluate job's JSON and picture, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from trailtrack.cli import main


@pytest.fixture
def runner():
    return CliRunner()


def test_help_explains_every_option(runner):
    top = runner.invoke(main, ["--help"])
    assert top.exit_code == 0 and "evaluate" in top.output
    result = runner.invoke(main, ["evaluate", "--help"])
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for phrase in ("--flow", "--offset-units", "in U/L", "in periods T", "default: 0.25",
                   "default: full", "76,500", "--json", "--plot", "--seed"):
        assert phrase in text, phrase


def test_evaluate_writes_the_documented_json(runner, tmp_path):
    out = tmp_path / "result.json"
    picture = tmp_path / "trajectories.png"
    result = runner.invoke(main, [
        "evaluate", "--flow", "traveling-wave", "--sensor", "speed", "--reading", "transverse",
        "--strategy", "inhibitory", "--offset", "-0.25", "--offset-units", "lambda",
        "--omega", "3", "--speed", "0.25", "--trials", "600", "--seed", "0", "--json", str(out),
        "--plot", str(picture), "--plot-trials", "8", "--no-progress",
    ])
    assert result.exit_code == 0, result.output
    assert "success" in result.output and "agent-steps" in result.output
    record = json.loads(out.read_text())
    assert record["n_trials"] == 600
    assert record["success_rate"] > 0.98
    assert record["agent_steps"] > 600 and record["wall_time_s"] > 0
    assert record["parameters"]["command"]["offset_units"] == "lambda"
    assert record["parameters"]["swimmer"]["sensors"][0]["offset"] == -0.25
    assert record["parameters"]["seed"] == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plumes_default_to_odor_and_temporal_difference_to_raw(runner, tmp_path):
    out = tmp_path / "plume.json"
    result = runner.invoke(main, ["evaluate", "--flow", "turbulent-plume", "--strategy",
                                  "temporal-difference", "--trials", "200", "--time-limit", "20",
                                  "--json", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    sensors = json.loads(out.read_text())["parameters"]["swimmer"]["sensors"]
    assert [(s["quantity"], s["reading"]) for s in sensors] == [("odor", "raw")] * 2


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--speed", "-0.25"], "swimming speed V must be > 0"),
        (["--omega", "0"], "turn rate Omega must be > 0"),
        (["--omega", "nan"], "turn rate Omega must be a finite number"),
        (["--flow", "vortex"], "unknown flow 'vortex'; choose one of"),
        (["--sensor", "salinity"], "'salinity' is not one of"),
        (["--dt", "2"], "decision step dt must be at most one period T"),
        (["--flow", "laminar-plume", "--sensor", "speed"], "LaminarPlume has no 'speed'"),
        (["--trials", "many"], "must be 'full' or a whole number"),
        (["--delay", "0.12"], "whole number of decision steps"),
        (["--threshold", "-1"], "threshold s_min must be >= 0"),
        (["--seed", "-1"], "seed must be a whole number >= 0"),
        (["--offset", "nan"], "sensor offset must be a finite number"),
    ],
)
def test_bad_input_gets_a_one_line_error(runner, arguments, message):
    result = runner.invoke(main, ["evaluate", "--trials", "10", "--no-progress", *arguments])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and message in errors[0], result.output


def test_the_console_command_is_installed():
    result = subprocess.run([sys.executable, "-m", "trailtrack.cli", "--version"],
                            capture_output=True, text=True, check=True)
    assert "version" in result.stdout
