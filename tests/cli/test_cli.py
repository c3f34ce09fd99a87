"""The ``trailtrack`` command: help, the evaluate job's JSON and picture, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import click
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
    for phrase in ("--field", "--offset-units", "in U/L", "in periods T", "default: 0.25",
                   "default: full", "76,500", "--json", "--plot", "--seed"):
        assert phrase in text, phrase


def test_evaluate_writes_the_documented_json(runner, tmp_path):
    out = tmp_path / "result.json"
    picture = tmp_path / "trajectories.png"
    result = runner.invoke(main, [
        "evaluate", "--field", "traveling-wave", "--sensor", "speed", "--reading", "transverse",
        "--strategy", "inhibitory", "--offset", "-0.25", "--offset-units", "lambda",
        "--omega", "3", "--speed", "0.25", "--trials", "600", "--seed", "0", "--json", str(out),
        "--plot", str(picture), "--plot-trials", "8", "--no-progress",
    ])
    assert result.exit_code == 0, result.output
    assert "success" in result.output and "agent-steps" in result.output
    record = json.loads(out.read_text())
    assert record["n_trials"] == 600
    assert record["success_rate"] > 0.98
    assert record["agent_steps"] > 600 and record["timing"]["wall_time_s"] > 0
    assert record["parameters"]["command"]["offset_units"] == "lambda"
    assert record["parameters"]["swimmer"]["sensors"][0]["offset"] == -0.25
    assert record["parameters"]["seed"] == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


TIMINGS = {"wall_time_s", "compile_s", "agent_steps_per_s"}


def _timing_keys(value, where: str = "") -> list[str]:
    """Where in ``value`` (a record) a key names a timing."""
    if isinstance(value, dict):
        return [f"{where}.{k}" for k in value if k in TIMINGS] + [
            found for k, v in value.items() for found in _timing_keys(v, f"{where}.{k}")]
    if isinstance(value, list):
        return [found for i, v in enumerate(value) for found in _timing_keys(v, f"{where}[{i}]")]
    return []


@pytest.mark.parametrize("agent", ["unicycle", "fish"])
def test_an_evaluation_record_keeps_its_timings_in_the_timing_block_and_is_otherwise_the_same(
        runner, tmp_path, agent):
    """Parameters and results are the same bits on every run of the same command; what one
    machine measured (the rollout's and the compilation's wall times) sits apart in
    ``timing``, so a record compares whole once that block is set aside."""
    trials = "40" if agent == "unicycle" else "2"
    records = []
    for run in ("first", "second"):
        out = tmp_path / f"{run}.json"
        result = runner.invoke(main, [
            "evaluate", "--field", "traveling-wave", "--agent", agent, "--trials", trials,
            "--time-limit", "5", "--no-progress", "--json", str(out)])
        assert result.exit_code == 0, result.output
        records.append(json.loads(out.read_text()))
    for record in records:
        timing = record.pop("timing")
        assert set(timing) == TIMINGS and timing["wall_time_s"] > 0
        assert (timing["compile_s"] is None) == (agent == "fish")
        assert _timing_keys(record) == []  # not in parameters, not among the results
    assert records[0] == records[1]


def test_plumes_default_to_odor_and_temporal_difference_to_raw(runner, tmp_path):
    out = tmp_path / "plume.json"
    result = runner.invoke(main, ["evaluate", "--field", "turbulent-plume", "--strategy",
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
        (["--field", "vortex"], "unknown field 'vortex'; choose one of"),
        (["--sensor", "salinity"], "'salinity' is not one of"),
        (["--dt", "2"], "decision step dt must be at most one period T"),
        (["--field", "laminar-plume", "--sensor", "speed"], "LaminarPlume has no 'speed'"),
        (["--trials", "many"], "must be 'full' or a whole number"),
        (["--delay", "0.12"], "whole number of decision steps"),
        (["--threshold", "-1"], "threshold s_min must be >= 0"),
        (["--seed", "-1"], "seed must be a whole number from 0 to 2^63 - 1"),
        (["--offset", "nan"], "sensor offset must be a finite number"),
    ],
)
def test_bad_input_gets_a_one_line_error(runner, arguments, message):
    result = runner.invoke(main, ["evaluate", "--trials", "10", "--no-progress", *arguments])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and message in errors[0], result.output


BAD_OUTPUTS = [
    (["evaluate", "--json", "{file}/result.json"], "is a file, so no folder can be made"),
    (["evaluate", "--json", ""], "empty path"),
    (["evaluate", "--json", "{folder}"], "is a folder; name a file in it"),
    (["evaluate", "--json", "result.txt"], "must end in .json"),
    (["evaluate", "--plot", "paths.txt"], "must end in .png"),
    (["evaluate3d", "--plot", "{file}/paths.png"], "is a file"),
    (["survey", "--json", "{folder}"], "is a folder"),
    (["sweep", "--out", "{file}"], "is a file"),
    (["stats", "--out", ""], "empty path"),
    (["train", "--out", "{file}/run"], "is a file"),
    (["train-report", "{folder}", "--json", "report"], "must end in .json"),
    (["render", "--out", "rollout.avi"], "must end in .mp4 or .gif or .png"),
    (["wake", "pack", "default", "--out", "wake.zip"], "must end in .npz"),
    (["wake", "show", "default", "--out", "{file}/frame.png"], "is a file"),
    (["reproduce", "--out", "{file}"], "is a file"),
]


@pytest.mark.parametrize(("arguments", "message"), BAD_OUTPUTS)
def test_a_bad_output_path_is_refused_before_any_work(runner, tmp_path, arguments, message):
    """The JSON, picture or folder a command writes at its end is checked as it starts, so
    no result is computed and then lost."""
    file = tmp_path / "a-file"
    file.write_text("")
    arguments = [a.format(file=file, folder=tmp_path) for a in arguments]
    result = runner.invoke(main, [*arguments, "--no-progress"] if arguments[0] not in
                           ("wake", "train-report") else arguments)
    assert result.exit_code == 2, result.output
    error = result.output.strip().splitlines()[-1]
    assert error.startswith("Error: Invalid value for '--") and message in error, error
    assert "Traceback" not in result.output


BAD_NUMBERS = [
    (["evaluate", "--omega", "1e12"], "at most 1000 U/L"),  # once looped 1e12 times a step
    (["evaluate", "--omega", "nan"], "finite"),
    (["evaluate", "--omega", "2.2250738585e-313"], "at least 1e-09 U/L"),  # once an inf radius
    (["robustness", "--out", "{folder}", "--omega", "0"], "must be > 0"),
    (["evaluate", "--speed", "-1"], "must be > 0"),
    (["evaluate", "--seed", str(2**64)], "from 0 to 2^63 - 1"),  # once a numba typing error
    (["train", "--seed", "-1", "--out", "{folder}"], "from 0 to 2^63 - 1"),
    (["evaluate", "--dt", "1e-9"], "decisions a trial"),
    (["evaluate", "--time-limit", "1e300"], "decisions a trial"),  # once an OverflowError
    (["evaluate", "--delay", "1e9"], "at most the time limit"),  # once a MemoryError
    (["train", "--time-limit", "0", "--out", "{folder}"], "time limit must be > 0"),
    (["render", "--seconds", "nan", "--out", "{folder}/x.png"], "finite"),
    (["evaluate", "--field", ""], "a field must be named"),  # once silently the default wake
    (["evaluate", "--field", "traveling-wave", "--wavelength", "1e-300"], "must lie in"),
    (["evaluate", "--field", "traveling-wave", "--wavelength", "1e6"], "must lie in"),
    (["evaluate", "--field", "traveling-wave", "--offset", "1e6"], "within the field's length"),
]


IGNORED = [
    (["evaluate", "--agent", "fish", "--omega", "2"], "--omega: not an option of --agent fish"),
    (["evaluate", "--agent", "fish", "--dt", "0.1"], "--dt: not an option of --agent fish"),
    (["evaluate", "--tau", "0.5"], "--tau: not an option of --strategy excitatory"),
    (["evaluate", "--strategy", "temporal-difference", "--gain", "2"],
     "--gain: not an option of --strategy temporal-difference"),
    (["evaluate", "--trust-pickle"], "--trust-pickle: only with --policy; give --policy or "
                                     "leave it out"),
    (["evaluate", "--plot-trials", "10"], "--plot-trials: only with --plot; give --plot or "
                                          "leave it out"),
    (["render", "--policy", "{folder}", "--strategy", "inhibitory", "--out", "{folder}/x.png"],
     "--strategy: no effect with --policy, which senses and acts as it was trained; leave it "
     "out"),
    (["render", "--trust-pickle", "--out", "{folder}/x.png"], "--trust-pickle: only with "
                                                             "--policy; give --policy or leave "
                                                             "it out"),
    (["robustness", "--trust-pickle", "--out", "{folder}"], "--trust-pickle: only with "
                                                           "--policy; give --policy or leave "
                                                           "it out"),
    (["stats", "--tau", "0.5", "--out", "{folder}"], "--tau: not an option of --strategy "
                                                     "excitatory"),
    (["evaluate", "--precision", "float32"], "--precision: not an option of --device cpu"),
    (["sweep", "--device", "cuda", "--workers", "2", "--out", "{folder}"],
     "device cuda runs the cells in one process, one after another on the GPU; leave out "
     "workers (or give 1) and ray"),
    (["sweep", "--device", "cuda", "--ray", "local", "--out", "{folder}"],
     "device cuda runs the cells in one process, one after another on the GPU; leave out "
     "workers (or give 1) and ray"),
    (["survey", "--device", "cuda", "--workers", "2"],
     "device cuda runs the cells in one process, one after another on the GPU; leave out "
     "workers (or give 1) and ray"),
    (["evaluate", "--device", "cuda", "--agent", "fish"], "device cuda runs the unicycle's "
                                                          "compiled rules; evaluate a trained "
                                                          "policy or the fish on device cpu"),
]


@pytest.mark.parametrize(("arguments", "message"), IGNORED)
def test_an_option_the_run_would_ignore_is_refused(runner, tmp_path, arguments, message):
    """Given, an option is used or refused: never silently dropped."""
    arguments = [a.format(folder=tmp_path) for a in arguments]
    result = runner.invoke(main, [*arguments, "--no-progress"])
    assert result.exit_code == 2 and result.output.strip().endswith(message), result.output


def test_device_cuda_without_a_gpu_says_so_before_any_work(runner, tmp_path):
    from numba import cuda

    if cuda.is_available():
        pytest.skip("a GPU is present")
    for command in (["evaluate"], ["survey"], ["sweep", "--out", str(tmp_path)],
                    ["reproduce", "--out", str(tmp_path)]):
        result = runner.invoke(main, [*command, "--device", "cuda", "--no-progress"])
        assert result.exit_code == 2, result.output
        assert result.output.strip().endswith("found no usable NVIDIA GPU (numba.cuda."
                                              "is_available() is false); run where one is, "
                                              "or use device cpu"), result.output
    assert not any(tmp_path.iterdir())  # nothing was written


@pytest.mark.parametrize(("arguments", "message"), BAD_NUMBERS)
def test_a_number_out_of_range_is_refused_before_any_work(runner, tmp_path, arguments, message):
    arguments = [a.format(folder=tmp_path / "out") for a in arguments]
    result = runner.invoke(main, [*arguments, "--no-progress"])
    assert result.exit_code == 2, result.output
    error = result.output.strip().splitlines()[-1]
    assert error.startswith("Error: ") and message in error, error
    assert "Traceback" not in result.output and not (tmp_path / "out").exists()


def test_the_console_command_is_installed():
    result = subprocess.run([sys.executable, "-m", "trailtrack.cli", "--version"],
                            capture_output=True, text=True, check=True)
    assert "version" in result.stdout


def test_a_field_takes_either_spelling_as_the_suite_names_it():
    from trailtrack.flows.named import field_name, suite_spelling
    from trailtrack.tasks.suite import FIELDS

    for task, name in FIELDS.items():  # the suite's task names and the fields they follow
        assert field_name(task) == name and field_name(name) == name
        assert suite_spelling(name) == task
    assert field_name("extruded_default") == "extruded-default"
    assert field_name("runs/my_wake.npz") == "runs/my_wake.npz"


def test_old_option_names_still_run_but_help_shows_the_new(runner, tmp_path):
    new = tmp_path / "new.json"
    old = tmp_path / "old.json"
    common = ["--trials", "50", "--offset-units", "lambda", "--no-progress"]
    assert runner.invoke(main, ["evaluate", "--field", "traveling_wave", "--json", str(new),
                                *common]).exit_code == 0
    assert runner.invoke(main, ["evaluate", "--flow", "traveling-wave", "--json", str(old),
                                *common]).exit_code == 0
    first, second = (json.loads(p.read_text()) for p in (new, old))
    assert first["success_rate"] == second["success_rate"]
    assert first["parameters"]["command"]["flow"] == "traveling-wave"
    for command, hidden in (("evaluate", "--flow"), ("render", "--domain"), ("render", "--task"),
                            ("render", "--controller"), ("survey", "--flow")):
        text = runner.invoke(main, [command, "--help"]).output
        assert hidden not in text and "--field" in text, (command, hidden)
    for command in ("evaluate", "render", "stats", "robustness", "sweep", "evaluate3d"):
        text = " ".join(runner.invoke(main, [command, "--help"]).output.split())
        assert "--offset-units [L|lambda]" in text and "[default: L]" in text, command


def test_without_an_offset_the_rule_senses_at_the_protocols_quarter_wavelength(runner, tmp_path):
    """The default wake's wavelength is 4.53 L: the protocol's sensor sits 1.13 L behind."""
    offsets = {}
    for name, extra in (("default", []), ("units", ["--offset-units", "L"]),
                        ("lambda", ["--offset", "-0.25", "--offset-units", "lambda"])):
        path = tmp_path / f"{name}.json"
        result = runner.invoke(main, ["evaluate", "--trials", "20", "--no-progress", "--json",
                                      str(path), *extra])
        assert result.exit_code == 0, result.output
        record = json.loads(path.read_text())["parameters"]
        offsets[name] = record["swimmer"]["sensors"][0]["offset"], record["command"]
    assert offsets["default"] == offsets["lambda"]
    assert offsets["default"][0] == pytest.approx(-0.25 * 4.534, abs=1e-3)
    assert offsets["units"][0] == -0.25  # --offset-units alone: -0.25 in those units


def test_options_that_exclude_each_other_are_refused_before_any_work(runner, tmp_path):
    for arguments, message in (
            (["--length", "1", "--speed", "1", "--turn-radius", "0.1", "--delay", "0.1",
              "--sensor-offset", "0.1"], "--delay and --sensor-offset exclude each other"),
            (["--length", "1", "--speed", "1"], "give all of --length, --speed and "
                                                "--turn-radius"),
            (["--agent", "fish", "--organisms"], "--organisms: not an option of --agent fish"),
            (["--agent", "fish"], "--agent fish needs --out")):
        result = runner.invoke(main, ["design", *arguments])
        assert result.exit_code == 2 and message in result.output, result.output
    result = runner.invoke(main, ["evaluate", "--field", "turbulent-plume", "--dt", "0",
                                  "--trials", "10"])
    assert result.exit_code == 2 and "decision step dt must be > 0" in result.output


def test_the_render_rule_is_the_controllers_rule():
    import numpy as np

    from trailtrack.swimmer.controllers import rule_actor

    for strategy, sign in (("excitatory", 1), ("inhibitory", -1)):
        act = rule_actor("unicycle", strategy, 3.0)
        for s in (-2.0, -1e-300, 0.0, 1e-12, 5.0):
            expected = np.array([sign * 3.0 * np.sign(s)])  # the rule render once wrote out
            np.testing.assert_array_equal(act(np.array([s, -s]), 0.0, 0.02), expected)


def test_defaults_follow_the_task_suite():
    from trailtrack.swimmer.agent import default_quantity, default_reading

    assert [default_quantity(f) for f in ("laminar-plume", "turbulent-plume", "default")] == \
        ["odor", "odor", "speed"]
    assert default_reading("turbulent-plume") == "raw"
    assert default_reading("traveling-wave") == "transverse"
    assert default_reading("traveling-wave", "temporal-difference-inverse") == "raw"
    # a rule reads what it acts on, whatever the field: a Braitenberg rule steers by a gradient
    assert default_reading("turbulent-plume", "excitatory") == "transverse"
    assert default_reading("turbulent-plume", "temporal-difference") == "raw"


def test_the_study_protocol_runs_the_study_codes_step_and_limit_in_the_shipped_wake(runner,
                                                                                    tmp_path):
    out = tmp_path / "study.json"
    result = runner.invoke(main, ["evaluate", "--protocol", "study", "--trials", "200",
                                  "--json", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    record = json.loads(out.read_text())
    p = record["parameters"]
    period = p["field"]["period"]
    assert p["command"]["protocol"] == "study"
    assert p["dt_periods"] * period == pytest.approx(0.05)
    assert p["time_limit_periods"] * period == pytest.approx(203.5)
    assert p["field"]["bounds"] == pytest.approx([-19.75, 3.25, -6.0, 6.0])
    assert record["agent_steps"] <= 200 * 4070


def test_a_rerun_with_other_parameters_is_refused_before_work_and_restart_starts_over(
        runner, tmp_path):
    sweep = ["sweep", "--field", "traveling-wave", "--strategy", "excitatory", "--offsets",
             "-0.25,0.25", "--radii", "0.1", "--workers", "1", "--no-progress", "--out",
             str(tmp_path)]
    first = runner.invoke(main, [*sweep, "--trials", "40"])
    assert first.exit_code == 0, first.output
    record = (tmp_path / "sweep.json").read_text()
    other = runner.invoke(main, [*sweep, "--trials", "50"])
    assert other.exit_code != 0 and "other parameters (they differ in trials)" in other.output
    assert "Traceback" not in other.output and other.output.count("Error:") == 1
    assert (tmp_path / "sweep.json").read_text() == record  # its cells kept
    restarted = runner.invoke(main, [*sweep, "--trials", "50", "--restart"])
    assert restarted.exit_code == 0, restarted.output
    assert json.loads((tmp_path / "sweep.json").read_text())["parameters"]["trials"] == 50


def test_train_restart_discards_the_earlier_run_and_trains_every_instance_again(
        runner, tmp_path):
    train = ["train", "--field", "traveling-wave", "--instances", "1", "--episodes", "20",
             "--agents", "16", "--time-limit", "20", "--workers", "1", "--no-progress",
             "--out", str(tmp_path)]
    assert runner.invoke(main, train).exit_code == 0
    other = runner.invoke(main, [*train[:6], "30", *train[7:]])
    assert other.exit_code != 0 and "holds a run with other parameters" in other.output
    restarted = runner.invoke(main, [*train[:6], "30", *train[7:], "--restart"])
    assert restarted.exit_code == 0, restarted.output
    state = json.loads((tmp_path / "instance-00" / "state.json").read_text())
    assert state["episodes"] == 30 and state["done"]


def test_evaluate_imports_no_physics_engine_learner_or_gpu_target(run_python):
    """The main job needs numba and the field: not dm_control, MuJoCo, torch, SB3, CUDA or
    Ray (imported only for --ray)."""
    script = ("import sys\nfrom trailtrack.cli import main\n"
              "main(['evaluate', '--field', 'traveling-wave', '--trials', '10', "
              "'--no-progress'], standalone_mode=False)\n"
              "heavy = ('dm_control', 'mujoco', 'torch', 'stable_baselines3', 'numba.cuda', "
              "'ray')\n"
              "print(sorted(m for m in heavy if m in sys.modules))")
    out = run_python(script)
    assert out.strip().splitlines()[-1] == "[]", out


def test_every_option_says_its_default_once():
    """click adds ``[default: ...]`` itself (``show_default``); help text that says it too
    printed it twice."""
    import re

    context = click.Context(main)
    commands = [(name, main.get_command(context, name)) for name in main.list_commands(context)]
    for name, command in list(commands):
        if isinstance(command, click.Group):
            sub = click.Context(command)
            commands += [(f"{name} {s}", command.get_command(sub, s))
                         for s in command.list_commands(sub)]
    for name, command in commands:
        for parameter in command.params:
            if not isinstance(parameter, click.Option):
                continue
            record = parameter.get_help_record(click.Context(command, info_name=name,
                                                              show_default=True))
            if record is not None:
                assert len(re.findall(r"\[default:", record[1])) <= 1, (name, record)
