"""Hostile command lines that a sweep of inputs found accepted silently, ending in a traceback, or
asking for more memory than the machine has: each is now a one-line usage error (exit status 2)
before any work (issue 30)."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from trailtrack.cli import main

LONG = "a" * 300
"""A file name longer than any file system takes (255 bytes on Linux's)."""

SILENT = [
    (["evaluate", "--field", "traveling-wave", "--frequency", "1e300"],
     "decisions to swim one body length, more than 1e+07"),  # once: every trial timed out
    (["evaluate", "--speed", "1e-300"], "decisions to swim one body length"),
    (["evaluate", "--amplitude", "2"],
     "--amplitude: not an option of --field default, the traveling wave's alone; leave it out"),
    (["evaluate", "--field", "cylinder-re200", "--wavelength", "2", "--frequency", "3"],
     "--wavelength, --frequency: not options of --field cylinder-re200, the traveling wave's "
     "alone; leave them out"),
    (["survey", "--restart"], "--restart: only with --json; give --json or leave it out"),
]

TRACEBACKS = [
    (["evaluate", "--json", f"{{folder}}/{LONG}.json"],
     f"the name '{LONG[:37]}...' is 305 bytes long; names there take at most 233 bytes (255 "
     "less the 22 its temporary file adds); choose a shorter name"),
    (["evaluate", "--plot", f"{{folder}}/{LONG[:240]}.png"], "names there take at most 233"),
    (["survey", "--json", f"{{folder}}/new/{LONG}/survey.json"],
     "is 300 bytes long; names there take at most 255 bytes"),  # a folder still to be made
    (["sweep", "--out", f"{{folder}}/{LONG}"], "is 300 bytes long"),
    (["stats", "--out", "{folder}/" + "/".join(["b" * 200] * 21)],
     "bytes long with what is written there; paths there take at most 4095 bytes"),
    (["robustness", "--thresholds", "nan", "--out", "{folder}/out"],
     "expected finite numbers (got 'nan'); leave out nan and inf"),  # once a JSON ValueError
    (["robustness", "--dts", "0.05,inf", "--out", "{folder}/out"], "expected finite numbers"),
    (["train", "--ppo", "log_std_init=1e308", "--out", "{folder}/out"],
     "log_std_init must be in [-20, 5], an action deviation exp(log_std_init)"),  # once NaNs
    (["train", "--ppo", "learning_rate=1e308", "--out", "{folder}/out"],
     "learning_rate must be in [0, 1]"),
    (["train", "--ppo", "ent_coef=1e308", "--out", "{folder}/out"],
     "ent_coef must be in [0, 1000]"),
]

MEMORY = [  # on a machine with 16 GiB available
    (["sweep", "--offsets", "0:1:100000000", "--out", "{folder}/out"],
     "100,000,000 values (a cell of the study each, at least) would need about 95.4 GiB of "
     "memory, more than the 16 GiB this machine has available; lower the count"),
    (["sweep", "--offsets", "0:1:10000", "--radii", "0.1:0.5:10000", "--out", "{folder}/out"],
     "a sweep of 100,000,000 cells would need about 95.4 GiB of memory, more than the 16 GiB "
     "this machine has available; lower the number of offsets or radii (--offsets, --radii)"),
    (["stability", "--starts", "1000000000", "--out", "{folder}/out"],
     "a basin map of 1,000,000,000 starts a cell on"),
    (["stability", "--starts", "1000000000", "--workers", "1", "--out", "{folder}/out"],
     "a basin map of 1,000,000,000 starts a cell on 1 process at once would need about 1.64 "
     "TiB of memory, more than the 16 GiB this machine has available; lower the starts "
     "(--starts) or the workers (--workers)"),
    (["wake", "odor", "default", "--peclet", "100", "--refine", "100000", "--out",
      "{folder}/out/odor.npz"],
     "the odor of cylinder-re200 on a grid 100000 times finer would need about 513 PiB of "
     "memory, more than the 16 GiB this machine has available; lower the refinement "
     "(--refine)"),  # once asked for 340 GiB at its first array
]


@pytest.fixture
def sixteen_gib(monkeypatch):
    """This machine, as the memory rule sees it, with 16 GiB available."""
    from trailtrack.core import memory

    monkeypatch.setattr(memory, "available_memory", lambda: 16 * 2**30)


def _refused(tmp_path, arguments, message):
    arguments = [a.format(folder=tmp_path) for a in arguments]
    extra = [] if arguments[0] == "wake" else ["--no-progress"]
    result = CliRunner().invoke(main, [*arguments, *extra])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and message in errors[0], result.output
    assert "Traceback" not in result.output
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert not written, written  # refused before any work: nothing written


@pytest.mark.parametrize(("arguments", "message"), SILENT)
def test_an_option_that_did_nothing_is_refused_before_any_work(tmp_path, arguments, message):
    _refused(tmp_path, arguments, message)


@pytest.mark.parametrize(("arguments", "message"), TRACEBACKS)
def test_an_input_that_ended_in_a_traceback_is_refused_in_one_line(tmp_path, arguments,
                                                                    message):
    _refused(tmp_path, arguments, message)


@pytest.mark.parametrize(("arguments", "message"), MEMORY)
def test_a_job_beyond_the_machines_memory_is_refused_saying_what_it_needs(
        sixteen_gib, tmp_path, arguments, message):
    _refused(tmp_path, arguments, message)


def test_a_plot_into_a_missing_folder_makes_the_folder_as_json_does(tmp_path):
    picture, record = tmp_path / "new" / "plots" / "paths.png", tmp_path / "new" / "r.json"
    result = CliRunner().invoke(main, [
        "evaluate", "--field", "traveling-wave", "--trials", "2", "--time-limit", "1",
        "--plot", str(picture), "--plot-trials", "2", "--json", str(record), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and record.exists()


LIBRARY = [
    ("trailtrack.analysis.evaluate", "evaluate_named", ("default",), {"amplitude": 2.0},
     "amplitude, wavelength and frequency shape the traveling wave alone, not default"),
    ("trailtrack.analysis.robustness", "robustness", ("default",),
     {"thresholds": (float("nan"),)}, "thresholds must be finite and >= 0"),
    ("trailtrack.train.ppo", "PPOSettings", (), {"log_std_init": 1e308},
     "log_std_init must be in [-20, 5]"),
]


@pytest.mark.parametrize(("module", "name", "args", "kwargs", "message"), LIBRARY,
                         ids=[entry[1] for entry in LIBRARY])
def test_the_library_refuses_what_the_command_line_refuses(module, name, args, kwargs,
                                                           message):
    import importlib

    from trailtrack.core.validation import ParameterError

    with pytest.raises(ParameterError, match=re.escape(message)):
        getattr(importlib.import_module(module), name)(*args, **kwargs)


def test_the_memory_rule_reads_what_this_machine_has_available():
    from trailtrack.core.memory import available_memory, check_memory, size_text

    available = available_memory()
    assert available is None or available > 0
    check_memory("a job of one byte", 1, "nothing")  # fits anywhere
    assert size_text(340 * 2**30) == "340 GiB" and size_text(512) == "512 bytes"
