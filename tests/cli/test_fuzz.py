"""Fuzzing the command line and the wake format: any input ends in a result that passes its own
schema or in a short error, never a traceback.

The CI profile draws a few hundred examples; ``HYPOTHESIS_PROFILE=long pytest
tests/cli/test_fuzz.py`` draws thousands.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trailtrack.cli import main
from trailtrack.core.validation import ParameterError
from trailtrack.flows.gridded import GriddedWake

settings.register_profile("ci", max_examples=120, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])
settings.register_profile("long", max_examples=3000, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["0", "-0", "1e-300", "1e300", "nan", "inf", "-1", "2e9", "3", "0.05"]),
    st.integers(-2**70, 2**70).map(str),
    st.text(max_size=6),
)
OPTIONS = ("--omega", "--speed", "--dt", "--time-limit", "--delay", "--noise", "--threshold",
           "--offset", "--seed", "--wavelength", "--frequency", "--amplitude", "--tau",
           "--gain", "--trials")


def _short_error(result) -> bool:
    lines = [line for line in result.output.strip().splitlines() if line.strip()]
    error = [line for line in lines if line.startswith("Error:")]
    return result.exit_code == 2 and len(error) == 1 and "Traceback" not in result.output


@given(chosen=st.dictionaries(st.sampled_from(OPTIONS), NUMBERS, max_size=4))
def test_evaluate_on_any_numbers_gives_a_valid_record_or_a_short_error(tmp_path_factory,
                                                                       chosen):
    out = tmp_path_factory.mktemp("fuzz") / "record.json"
    arguments = ["evaluate", "--field", "traveling-wave", "--trials", "2", "--time-limit", "2",
                 "--json", str(out), "--no-progress"]
    for option, value in chosen.items():
        arguments += [option, str(value)]
    if "--strategy" not in arguments and ("--tau" in chosen or "--gain" in chosen):
        arguments += ["--strategy", "temporal-difference" if "--tau" in chosen else
                      "proportional"]
        if "--tau" in chosen and "--gain" in chosen:
            del arguments[arguments.index("--gain"):arguments.index("--gain") + 2]
    result = CliRunner().invoke(main, arguments)
    if result.exit_code == 0:
        record = json.loads(out.read_text())
        trials = int(float(chosen["--trials"])) if "--trials" in chosen else 2  # the last given
        assert record["n_trials"] == trials and 0.0 <= record["success_rate"] <= 1.0
        assert all(math.isfinite(v) for v in (record["success_rate"],
                                              record["timing"]["wall_time_s"]))
    else:
        assert _short_error(result), (arguments, result.output, result.exception)


PATHS = st.one_of(st.sampled_from(["", ".", "/", "a-file/x.json", "x.txt", "x.json",
                                   "folder/x.json", "x.JSON", "/proc/x.json", " "]),
                  st.text(min_size=1, max_size=12).filter(lambda s: "\x00" not in s))


@given(path=PATHS)
def test_any_output_path_is_written_or_refused_before_any_work(tmp_path_factory, path):
    folder = tmp_path_factory.mktemp("paths")
    (folder / "a-file").write_text("")
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        result = CliRunner().invoke(main, ["evaluate", "--field", "traveling-wave", "--trials",
                                           "1", "--time-limit", "1", "--json", path,
                                           "--no-progress"])
    finally:
        os.chdir(cwd)
    if result.exit_code == 0:
        written = folder / path
        assert json.loads(written.read_text())["n_trials"] == 1
    else:
        assert _short_error(result), (path, result.output, result.exception)
        # refused before the trials ran: no result line (the path itself may read "success")
        assert not any(line.startswith("success ") for line in result.output.splitlines())


def _wake_file(path, overrides):
    x, y, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    field = np.zeros((4, 5, 7), np.float32)
    content = {"format": "trailtrack-wake", "version": 1, "x": x, "y": y, "t": t,
               "u": field - 1, "v": field, "vorticity": field,
               "metadata": json.dumps({"period": 1.0, "cycle": 1.0, "wavelength": 1.0,
                                       "trailing_edge": [0.0, 0.0]})}
    content.update(overrides)
    np.savez(path, **{k: v for k, v in content.items() if v is not None})


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False), st.integers(-10, 10),
              st.text(max_size=4)),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=3),
    max_leaves=6)
ARRAYS = st.one_of(
    st.none(),
    st.builds(lambda n, fill: np.full(n, fill), st.integers(0, 9),
              st.floats(allow_nan=True, allow_infinity=True)),
    st.builds(lambda shape: np.zeros(shape, np.float32),
              st.tuples(st.integers(1, 5), st.integers(1, 6), st.integers(1, 8))),
    st.just(np.array("text")), st.just(np.array([1, 2])),
)


@given(field=st.sampled_from(["format", "version", "x", "y", "t", "u", "v", "vorticity",
                              "metadata"]),
       value=ARRAYS,
       metadata=st.dictionaries(st.sampled_from(["period", "cycle", "wavelength",
                                                 "trailing_edge", "U", "name"]),
                                JSON_VALUES, max_size=3))
def test_a_wake_file_with_any_damaged_field_loads_or_is_a_one_line_error(tmp_path_factory,
                                                                        field, value, metadata):
    path = tmp_path_factory.mktemp("wakes") / "wake.npz"
    overrides = {field: value}
    if metadata and field != "metadata":
        overrides["metadata"] = json.dumps({"period": 1.0, "cycle": 1.0, "wavelength": 1.0,
                                            "trailing_edge": [0.0, 0.0], **metadata})
    _wake_file(path, overrides)
    try:
        wake = GriddedWake.load(path)
    except ParameterError as error:
        assert "\n" not in str(error)
    else:
        assert wake.period > 0 and np.all(np.isfinite(wake.fields["u"]))
