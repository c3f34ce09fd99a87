"""Wakes and imports that must be refused in one line (issue 30): grids whose spacing or extent
overflows a float, frames on different meshes, grids larger than a wake may hold, malformed
velocity names and files meshio cannot read; and ``wake info`` printing nothing but JSON."""

from __future__ import annotations

import json
import math
import re
import tempfile
import warnings
from pathlib import Path
from unittest import mock

import meshio
import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import example, given, settings
from hypothesis import strategies as st

from trailtrack.cli import main
from trailtrack.core.validation import ParameterError
from trailtrack.flows import importers
from trailtrack.flows.gridded import GriddedWake, WakeFileError
from trailtrack.flows.importers import import_meshio

_METADATA = {"period": 1.0, "cycle": 1.0, "wavelength": 1.0, "trailing_edge": [0.0, 0.0]}


def _strict_json(text: str):
    """``text`` as JSON, refusing the NaN and Infinity that Python's json writes by default."""

    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")

    return json.loads(text, parse_constant=refuse)


def _one_error_line(output: str) -> str:
    errors = [line for line in output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "Traceback" not in output, output
    return errors[0]


def _axes(axis: str, values: np.ndarray):
    x, y, t = np.linspace(-2.0, 1.0, 7), np.linspace(-1.0, 1.0, 5), np.arange(4) * 0.25
    return {"x": (values, y, t), "y": (x, values, t), "t": (x, y, values)}[axis]


@settings(max_examples=80, deadline=None)
@given(axis=st.sampled_from("xyt"), exponent=st.floats(-323.0, 308.25), n=st.integers(2, 6))
@example(axis="x", exponent=308.0, n=3)  # the grid of the issue: +-1e308, dx = 1e308
@example(axis="x", exponent=308.23, n=2)  # dx = 3.4e308 = inf
@example(axis="y", exponent=-320.0, n=4)  # dy = 7e-321, 1/dy = inf
def test_a_grid_is_accepted_only_where_its_spacings_extents_and_their_inverses_are_floats(
        axis, exponent, n):
    values = 10.0**exponent * np.linspace(-1.0, 1.0, n)
    x, y, t = _axes(axis, values)
    fields = np.zeros((t.size, y.size, x.size), np.float32)
    extent = float(values[-1]) - float(values[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow on the way to the verdict
        try:
            wake = GriddedWake.from_arrays(
                x, y, t, fields - 1, fields, vorticity=fields, wavelength=min(
                    float(x[-1]) - float(x[0]), 1e300), trailing_edge=(float(x[0]), float(y[0])))
        except WakeFileError as error:
            assert "\n" not in str(error) and str(error).startswith(f"arrays: {axis}")
            if not math.isfinite(extent):
                assert "its extent" in str(error) and "must be a finite float" in str(error)
            return
    assert math.isfinite(extent) and math.isfinite(1.0 / np.diff(values).min())
    assert np.all(np.isfinite(wake.kernel.params))
    json.dumps(wake.parameters(), allow_nan=False)  # dx, dy and the rest are numbers


@pytest.mark.parametrize(("overrides", "message"), [
    ({"x": np.array([-1e308, -5e307, 0.0, 5e307, 1e308])},
     r"x spans -1e\+308 to 1e\+308: its extent x\[-1\] - x\[0\] must be a finite float"),
    ({"x": np.array([-1.7e308, 1.7e308])}, "x spans .* must be a finite float"),
    ({"y": np.arange(5) * 1e-320}, r"y's spacing 9.99989e-321 is too fine .* at least 5.563e-309"),
    ({"t": np.arange(4) * 1e-315}, "t's spacing .* is too fine for its inverse"),
])
def test_wake_files_whose_grid_overflows_are_refused_and_wake_info_says_so(tmp_path, overrides,
                                                                          message):
    x, y, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    content = {"x": x, "y": y, "t": t, **overrides}
    field = np.zeros((content["t"].size, content["y"].size, content["x"].size), np.float32)
    path = tmp_path / "overflowing.npz"
    np.savez_compressed(path, format="trailtrack-wake", version=1, u=field - 1, v=field,
                        vorticity=field, metadata=json.dumps(_METADATA), **content)
    with pytest.raises(WakeFileError, match=message) as error:
        GriddedWake.load(path)
    assert "\n" not in str(error.value)
    result = CliRunner().invoke(main, ["wake", "info", str(path), "--json"])
    assert result.exit_code == 2 and re.search(message, _one_error_line(result.output))


_JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.text(max_size=5)
    | st.floats(allow_nan=True, allow_infinity=True),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                max_size=3),
    max_leaves=8)


@pytest.fixture(scope="module")
def small_wake():
    x, y, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    field = np.zeros((4, 5, 7), np.float32)
    return GriddedWake(x, y, t, {"u": field - 1, "v": field, "vorticity": field},
                       dict(_METADATA))


@settings(max_examples=30, deadline=None)
@given(notes=_JSON_VALUES)
@example(notes={"phase_speed": math.nan, "period_transient_probe": math.inf})
def test_wake_info_prints_json_even_for_metadata_with_nan_or_infinity(small_wake, notes):
    """A generator records NaN where it measured nothing (a weak signal's phase speed); the
    file holds Python's NaN token, but ``wake info`` prints JSON, with null there."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "noted.npz"
        GriddedWake(small_wake.x, small_wake.y, small_wake.t, small_wake.fields,
                    {**small_wake.metadata, "notes": notes}).save(path)
        as_json = CliRunner().invoke(main, ["wake", "info", str(path), "--json"])
        as_lines = CliRunner().invoke(main, ["wake", "info", str(path)])
    assert as_json.exit_code == 0 and as_lines.exit_code == 0, as_json.output + as_lines.output
    info = _strict_json(as_json.output)
    assert info["grid"]["dx"] == 0.5 and info["wavelength"] == 1.0
    for line in as_lines.output.splitlines():
        _strict_json(line[17:])  # each value printed after its key is JSON too

    def nulled(value):
        if isinstance(value, dict):
            return {k: nulled(v) for k, v in value.items()}
        if isinstance(value, list):
            return [nulled(v) for v in value]
        return None if isinstance(value, float) and not math.isfinite(value) else value

    assert info["notes"] == nulled(notes)


# ---- import (flows/importers.py and `trailtrack wake import`) ----

_RNG_POINTS = np.random.default_rng(0).uniform(0.0, 1.0, (60, 2))
_CORNERS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
_XY = np.concatenate([_CORNERS, _RNG_POINTS])
_IMPORT = {"cycle": 1.0, "spacing": 0.25, "box": (0.0, 1.0, 0.0, 1.0), "wavelength": 0.5,
           "trailing_edge": (0.5, 0.5), "progress": False}
_CLI = ["--cycle", "1", "--spacing", "0.25", "--box", "0", "1", "0", "1", "--wavelength", "0.5",
        "--trailing-edge", "0.5", "0.5"]


def _frame(path: Path, xy: np.ndarray, phase: float = 0.0) -> Path:
    """One frame: a smooth velocity and pressure at the points ``xy`` (held constant beyond
    the unit square)."""
    x = np.clip(xy[:, 0], 0.0, 1.0)
    u = 1.0 + 0.1 * np.cos(2 * np.pi * (x - phase))
    v = 0.1 * np.sin(2 * np.pi * (x - phase))
    meshio.Mesh(np.column_stack([xy, np.zeros(len(xy))]),
                [("vertex", np.arange(len(xy))[:, None])],
                point_data={"U": np.column_stack([u, v, np.zeros_like(u)]),
                            "p": 0.5 * u}).write(path)
    return path


@settings(max_examples=20, deadline=None)
@given(frames=st.integers(2, 4), data=st.data())
def test_frames_whose_points_moved_are_refused_naming_the_first_that_differs(frames, data):
    """Same point count, other coordinates: once interpolated on the first frame's
    triangulation as if the mesh had not moved."""
    moved = data.draw(st.integers(1, frames - 1), label="first moved frame")
    point = data.draw(st.integers(0, len(_XY) - 1), label="point")
    shift = data.draw(st.floats(1e-6, 0.5) | st.just(math.nan), label="shift")
    with tempfile.TemporaryDirectory() as folder:
        files = []
        for k in range(frames):
            xy = _XY.copy()
            if k >= moved:  # this frame and every later one moved
                xy[point] += shift
            files.append(_frame(Path(folder) / f"frame{k}.vtu", xy, k / frames))
        with pytest.raises(WakeFileError, match=f"frame{moved}.vtu: its mesh point {point} ") \
                as error:
            import_meshio(files, **_IMPORT)
    assert "\n" not in str(error.value) and "all frames must share one mesh" in str(error.value)


def test_frames_on_one_mesh_listed_in_another_order_are_refused(tmp_path):
    files = [_frame(tmp_path / "a.vtu", _XY), _frame(tmp_path / "b.vtu", _XY[::-1].copy())]
    with pytest.raises(WakeFileError, match=r"b\.vtu: its mesh point 0 lies at"):
        import_meshio(files, **_IMPORT)
    wake = import_meshio([files[0], _frame(tmp_path / "c.vtu", _XY, 0.5)], **_IMPORT)
    assert wake.t.size == 2


@pytest.mark.parametrize(("far", "box", "message"), [
    ([[-1e308, -1e308], [1e308, 1e308]], None,
     r"the bounding box of .*far\.vtu's mesh \(-1e\+308, 1e\+308, -1e\+308, 1e\+308\) is wider "
     r"than a float holds: its width and height must be finite \(below 1\.8e\+308\); give a box"),
    ([[0.0, 0.0], [0.5, 1e308]], None, "more than the 4 GB a wake may hold; choose a spacing"),
    ([[0.0, 0.0], [1.0, 1.0]], (-1e308, 1e308, 0.0, 1.0), "the grid box .* is wider than a float"),
])
def test_coordinates_near_the_float_limit_are_refused_with_what_is_allowed(tmp_path, far, box,
                                                                           message):
    xy = np.concatenate([_XY, far])
    options = {**_IMPORT, "box": box}
    with pytest.raises(ParameterError, match=message) as error:  # once an OverflowError
        import_meshio([_frame(tmp_path / "far.vtu", xy)], **options)
    assert "\n" not in str(error.value)


@settings(max_examples=25, deadline=None)
@given(exponent=st.floats(-300.0, -1.0), width=st.floats(0.5, 1.0), height=st.floats(0.5, 1.0))
@example(exponent=-300.0, width=1.0, height=1.0)  # --spacing 1e-300: once an OverflowError
def test_a_grid_too_large_is_refused_before_it_is_allocated_with_a_spacing_that_fits(
        exponent, width, height):
    """The refusal's advice holds: the spacing it names fits (the limit lowered to 100 kB, a
    few thousand points, so that the advised import runs here)."""
    spacing = 10.0**exponent
    options = {**_IMPORT, "box": (0.0, width, 0.0, height), "spacing": spacing}
    with tempfile.TemporaryDirectory() as folder, \
            mock.patch.object(importers, "MAX_FILE_BYTES", 10**5):
        files = [_frame(Path(folder) / f"frame{k}.vtu", _XY, k / 2) for k in range(2)]
        try:
            wake = import_meshio(files, **options)
        except ParameterError as error:
            text = str(error)
            assert "\n" not in text and "more than the 0.0001 GB a wake may hold" in text, text
            advised = float(re.search(r"a spacing of at least (\S+) L", text).group(1))
            assert advised > spacing
            wake = import_meshio(files, **{**options, "spacing": advised})
    # two frames of u, v, p and vorticity in float32
    assert wake.x.size * wake.y.size * 2 * 4 * 4 <= 10**5


@settings(max_examples=40, deadline=None)
@given(velocity=st.text(alphabet="U:01, -", max_size=9))
@example(velocity="U:0,")
@example(velocity=",U:1")
@example(velocity="U:0,U:1,")
def test_any_velocity_option_imports_or_is_a_one_line_usage_error(tmp_path_factory, velocity):
    folder = tmp_path_factory.mktemp("velocity")
    frame = _frame(folder / "frame.vtu", _XY)
    result = CliRunner().invoke(main, ["wake", "import", str(frame), "--out",
                                       str(folder / "wake.npz"), "--velocity", velocity, *_CLI])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    if result.exit_code == 0:
        return
    line = _one_error_line(result.output)
    assert result.exit_code == 2
    parts = [p.strip() for p in velocity.split(",")]
    if len(parts) != 2 or not all(parts):
        assert "--velocity must be two point-data names, each NAME or NAME:COMPONENT, joined " \
               "by one comma, such as U:0,U:1" in line


def test_a_velocity_naming_one_component_is_refused_by_the_library_too(tmp_path):
    frame = _frame(tmp_path / "frame.vtu", _XY)
    for velocity in (("U:0", ""), ("", "U:1"), ("U:0",)):
        with pytest.raises(ParameterError, match="the velocity needs two point-data names"):
            import_meshio([frame], **_IMPORT, velocity=velocity)  # once a KeyError


@settings(max_examples=30, deadline=None)
@given(content=st.binary(max_size=2000), suffix=st.sampled_from([".vtk", ".vtu", ".xdmf"]))
@example(content=bytes(range(256)) * 4, suffix=".vtk")  # once a UnicodeDecodeError
@example(content=b"\x00" * 100, suffix=".vtu")  # once meshio's sys.exit
def test_bytes_that_are_no_mesh_are_a_one_line_error_naming_the_format(tmp_path_factory,
                                                                       content, suffix):
    folder = tmp_path_factory.mktemp("bytes")
    path = folder / f"random{suffix}"
    path.write_bytes(content)
    result = CliRunner().invoke(main, ["wake", "import", str(path), "--out",
                                       str(folder / "wake.npz"), *_CLI])
    assert result.exit_code == 2, result.output
    line = _one_error_line(result.output)
    assert f"random{suffix} cannot be read (as {suffix[1:]}: " in line
    assert "Couldn't read" not in result.output  # meshio's own printing held back


@pytest.mark.parametrize(("name", "message"), [
    ("frame", r"frame has no extension, and import tells a file's format by its extension: "
              r"name it with one of .*\.vtk, \.vtu, \.wkt, \.xdmf"),
    ("frame.foo", r"frame\.foo: import reads no format with the extension '\.foo'; it reads, "
                  r"by extension: .*\.vtu"),
])
def test_a_file_with_no_or_an_unknown_extension_is_refused_naming_the_formats(tmp_path, name,
                                                                              message):
    path = tmp_path / name
    path.write_bytes(_frame(tmp_path / "frame.vtu", _XY).read_bytes())
    with pytest.raises(ParameterError, match=message):  # once meshio's ReadError
        import_meshio([path], **_IMPORT)
    result = CliRunner().invoke(main, ["wake", "import", str(path), "--out",
                                       str(tmp_path / "wake.npz"), *_CLI])
    assert result.exit_code == 2 and re.search(message, _one_error_line(result.output))
