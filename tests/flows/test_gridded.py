"""Gridded wakes: exact interpolation where it must be exact, gradients that are the derivatives
of the interpolated values, seamless time wrapping, agreement with an analytic field, and a file
format that refuses anything corrupt."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.gridded import GriddedWake, WakeFileError, centreline_wavelength
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor

K = 2 * np.pi  # wavenumber of the test wave (lambda = 1)


def _wave_arrays(dx=0.05, nt=40, box=(-24.0, 8.0, -8.0, 8.0)):
    """The traveling wave g = cos(2 pi (x + t)) as pressure and odor, with a swirling velocity."""
    x = np.arange(box[0], box[1] + dx / 2, dx)
    y = np.arange(box[2], box[3] + dx / 2, dx)
    t = np.arange(nt) / nt
    T, Y, X = np.meshgrid(t, y, x, indexing="ij")
    g = np.cos(K * (X + T))
    u = -1.0 + 0.3 * np.sin(K * (X + T)) * np.cos(Y)
    v = 0.2 * np.cos(K * (X + T)) * np.sin(0.5 * Y)
    return x, y, t, g, u, v


@pytest.fixture(scope="module")
def wave_wake():
    x, y, t, g, u, v = _wave_arrays()
    return GriddedWake.from_arrays(x, y, t, u.astype(np.float32), v.astype(np.float32),
                                   p=g.astype(np.float32), odor=g.astype(np.float32),
                                   wavelength=1.0, trailing_edge=(0.0, 0.0))


def test_a_bilinear_field_is_reproduced_exactly():
    x, y, t = np.linspace(-2, 2, 9), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    _, Y, X = np.meshgrid(t, y, x, indexing="ij")
    p = 1.5 + 2.0 * X - 3.0 * Y + 0.5 * X * Y
    wake = GriddedWake.from_arrays(x, y, t, -np.ones_like(p), np.zeros_like(p), p=p,
                                   wavelength=1.0)
    points = np.random.default_rng(0).uniform([-2, -1], [2, 1], (200, 2))
    sample = wake.sample("pressure", points, 0.3)
    px, py = points.T
    np.testing.assert_allclose(sample.value, 1.5 + 2 * px - 3 * py + 0.5 * px * py, atol=1e-12)
    np.testing.assert_allclose(sample.gradient[:, 0], 2.0 + 0.5 * py, atol=1e-12)
    np.testing.assert_allclose(sample.gradient[:, 1], -3.0 + 0.5 * px, atol=1e-12)
    velocity, vorticity = wake.velocity(points, 0.1)
    np.testing.assert_allclose(velocity, np.tile([-1.0, 0.0], (200, 1)), atol=1e-15)
    np.testing.assert_allclose(vorticity, 0.0, atol=1e-12)


def test_the_cross_stream_velocity_is_the_velocitys_y_component_and_its_gradient():
    x, y, t = np.linspace(-2, 2, 9), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    _, Y, X = np.meshgrid(t, y, x, indexing="ij")
    v = 0.25 - 0.5 * X + 0.75 * Y + 0.1 * X * Y  # bilinear: reproduced exactly
    wake = GriddedWake.from_arrays(x, y, t, -np.ones_like(v), v, wavelength=1.0)
    points = np.random.default_rng(1).uniform([-2, -1], [2, 1], (200, 2))
    sample = wake.sample("cross-stream-velocity", points, 0.6)
    px, py = points.T
    np.testing.assert_allclose(sample.value, wake.velocity(points, 0.6)[0][:, 1], atol=1e-12)
    np.testing.assert_allclose(sample.value, 0.25 - 0.5 * px + 0.75 * py + 0.1 * px * py,
                               atol=1e-12)
    np.testing.assert_allclose(sample.gradient[:, 0], -0.5 + 0.1 * py, atol=1e-12)
    np.testing.assert_allclose(sample.gradient[:, 1], 0.75 + 0.1 * px, atol=1e-12)


@pytest.mark.parametrize("quantity", ["speed", "pressure", "vorticity", "odor",
                                      "vorticity-magnitude", "cross-stream-velocity"])
def test_gradients_are_the_derivatives_of_the_interpolated_values(wave_wake, quantity):
    rng = np.random.default_rng(1)
    points = rng.uniform([-10, -3], [0, 3], (300, 2))
    t = rng.uniform(0, 5, 300)
    h = 1e-6
    sample = wave_wake.sample(quantity, points, t)
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        up = wave_wake.sample(quantity, points + step, t).value
        down = wave_wake.sample(quantity, points - step, t).value
        numeric = (up - down) / (2 * h)
        # Away from cell edges (where the bilinear interpolant's derivative jumps) they agree.
        cell = (points[:, axis] - (-24.0 if axis == 0 else -8.0)) / 0.05
        interior = np.abs(cell - np.round(cell)) > 1e-3
        np.testing.assert_allclose(sample.gradient[interior, axis], numeric[interior],
                                   rtol=1e-4, atol=1e-6)


def test_interpolation_converges_to_the_analytic_field(wave_wake):
    rng = np.random.default_rng(2)
    points = rng.uniform([-10, -3], [0, 3], (2000, 2))
    t = rng.uniform(0, 3, 2000)
    exact = TravelingWave().sample("pressure", points, t)
    sample = wave_wake.sample("pressure", points, t)
    # Bilinear in space (h = 0.05) and linear in time (1/40 of a period): the value's error is
    # at most h^2 |g''| / 8 plus (w dt)^2 / 8 |g|; the gradient's, which is piecewise linear, at
    # most h |g''| / 2 (a first-order bound) plus the time error of the gradient.
    h, w_dt = 0.05, 2 * np.pi / 40
    np.testing.assert_allclose(sample.value, exact.value, atol=K**2 * h**2 / 8 + w_dt**2 / 8)
    np.testing.assert_allclose(sample.gradient[:, 0], exact.gradient[:, 0],
                               atol=K**2 * h / 2 + K * w_dt**2 / 8)


def test_time_wraps_seamlessly_and_frames_are_hit_exactly(wave_wake):
    points = np.array([[-3.21, 0.43], [-7.5, -1.1]])
    a = wave_wake.sample("odor", points, 0.37)
    b = wave_wake.sample("odor", points, 0.37 + 3 * wave_wake.cycle)
    np.testing.assert_allclose(a.value, b.value, atol=1e-12)
    on_grid = np.array([[wave_wake.x[100], wave_wake.y[50]]])
    for k in (0, 17, 39):
        value = wave_wake.sample("odor", on_grid, wave_wake.t[k]).value[0]
        assert value == pytest.approx(wave_wake.fields["odor"][k, 50, 100], abs=1e-6)
    # between the last frame and the wrap to the first, linear in time
    late = wave_wake.sample("odor", on_grid, wave_wake.cycle - 0.5 / 40).value[0]
    ends = wave_wake.fields["odor"][[39, 0], 50, 100]
    assert late == pytest.approx(ends.mean(), abs=1e-6)


def test_sensors_past_the_grid_read_the_edge(wave_wake):
    inside = wave_wake.sample("pressure", np.array([[-24.0, 8.0]]), 0.2)
    beyond = wave_wake.sample("pressure", np.array([[-30.0, 12.0]]), 0.2)
    assert beyond.value[0] == pytest.approx(inside.value[0])
    np.testing.assert_array_equal(beyond.gradient, 0.0)


def test_still_water_reads_zero_speed_with_a_zero_gradient_not_nan():
    """Where the flow stops the speed |u| has no gradient; the sampler selects 0 for it rather
    than the 0 / 0 it computes beside (every quantity is computed, one selected)."""
    x, y, t = np.linspace(-1.0, 1.0, 5), np.linspace(-1.0, 1.0, 5), np.arange(4) / 4
    still = np.zeros((t.size, y.size, x.size), np.float32)
    ramp = np.broadcast_to(x.astype(np.float32), still.shape).copy()  # |u| = |x|: 0 at x = 0
    wake = GriddedWake.from_arrays(x, y, t, ramp, still, wavelength=1.0,
                                   trailing_edge=(0.0, 0.0))
    sample = wake.sample("speed", np.array([[0.0, 0.3], [0.25, 0.3], [-0.25, 0.3]]), 0.1)
    np.testing.assert_array_equal(sample.value, [0.0, 0.25, 0.25])
    np.testing.assert_array_equal(sample.gradient, [[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])


def test_the_evaluator_agrees_with_the_analytic_wave(wave_wake):
    """The same wave, analytic or gridded, gives nearly the same success rates."""
    trials = protocol_trials(TravelingWave()).subset(2000, 3)
    for offset, strategy in ((-0.25, "inhibitory"), (0.0, "excitatory"), (0.25, "excitatory")):
        swimmer = make_swimmer(strategy, Sensor("pressure", "transverse", offset))
        exact = evaluate(TravelingWave(), swimmer, trials, time_limit=60, progress=False)
        gridded = evaluate(wave_wake, swimmer, trials, time_limit=60, progress=False)
        assert gridded.success_rate == pytest.approx(exact.success_rate, abs=0.03)
    stepwise = evaluate(wave_wake, swimmer, trials, time_limit=60, compiled=False,
                        progress=False)
    np.testing.assert_array_equal(stepwise.outcome, gridded.outcome)
    assert np.isfinite(gridded.thrust[gridded.success]).all()


@pytest.mark.parametrize("quantity", ["speed", "pressure", "vorticity"])
def test_a_refined_grid_samples_the_same_interpolant(wave_wake, quantity):
    wake = wave_wake.cropped((-2.0, 2.0, -1.0, 1.0))
    fine = wake.refined(3)
    assert fine.x.size == 3 * (wake.x.size - 1) + 1
    rng = np.random.default_rng(1)
    b = wake.bounds
    points = np.column_stack([rng.uniform(b.xmin, b.xmax, 500), rng.uniform(b.ymin, b.ymax, 500)])
    times = rng.uniform(0.0, wake.cycle, 500)
    coarse, refined = wake.sample(quantity, points, times), fine.sample(quantity, points, times)
    # the same to the float32 rounding of the finer grid's stored values
    np.testing.assert_allclose(refined.value, coarse.value, atol=1e-6)
    np.testing.assert_allclose(refined.gradient, coarse.gradient, atol=1e-4)


def test_centreline_wavelength_of_a_travelling_pattern():
    x = np.linspace(-12, 0, 241)
    y = np.linspace(-2, 2, 41)
    t = np.arange(40) / 40 * 2.0  # period 2
    T, Y, X = np.meshgrid(t, y, x, indexing="ij")
    street = np.sin(2 * np.pi * (X / 4.2 + T / 2.0)) * np.exp(-(Y**2))
    assert centreline_wavelength(x, y, street, 2.0 / 40, 2.0) == pytest.approx(4.2, rel=1e-3)
    squared = street**2  # a magnitude oscillates at twice the frequency, half the wavelength
    assert centreline_wavelength(x, y, squared, 2.0 / 40, 2.0, harmonic=2) == pytest.approx(
        2.1, rel=1e-3)


def test_save_and_load_round_trip(wave_wake, tmp_path):
    path = tmp_path / "wake.npz"
    wave_wake.save(path)
    loaded = GriddedWake.load(path)
    points = np.array([[-4.3, 0.7]])
    for quantity in ("speed", "pressure", "vorticity", "odor"):
        a, b = wave_wake.sample(quantity, points, 0.4), loaded.sample(quantity, points, 0.4)
        np.testing.assert_array_equal(a.value, b.value)
    assert loaded.metadata == {**wave_wake.metadata, "storage": "float32"}
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def test_int16_storage_and_cropping(wave_wake, tmp_path):
    path = tmp_path / "packed.npz"
    small = wave_wake.cropped((-12.0, 2.0, -3.0, 3.0), stride=2)
    xmin, xmax, ymin, ymax = small.bounds.as_tuple()
    assert xmin == pytest.approx(-12.0) and ymin == pytest.approx(-3.0)
    assert 1.85 < xmax < 2.0 + 1e-9 and 2.85 < ymax < 3.0 + 1e-9
    assert small.x[1] - small.x[0] == pytest.approx(0.1)
    small.save(path, precision="int16")
    packed = GriddedWake.load(path)
    assert packed.metadata["storage"] == "int16"
    for name, original in small.fields.items():
        resolution = np.ptp(original) / 65535
        assert np.abs(packed.fields[name] - original).max() <= 0.6 * resolution + 1e-7, name
    with pytest.raises(ValueError, match="precision must be float32 or int16"):
        small.save(path, precision="float8")


_METADATA = {"period": 1.0, "cycle": 1.0, "wavelength": 1.0, "trailing_edge": [0.0, 0.0]}


def _write(path, **overrides):
    x, y, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.arange(4) * 0.25
    field = np.zeros((4, 5, 7), np.float32)
    content = dict(format="trailtrack-wake", version=1, x=x, y=y, t=t, u=field - 1, v=field,
                   vorticity=field, metadata=json.dumps(_METADATA))
    content.update(overrides)
    np.savez_compressed(path, **{k: v for k, v in content.items() if v is not None})
    return path


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"version": 2}, "format version 2; this trailtrack reads version 1"),
        ({"u": None}, "lacks u"),
        ({"v": np.zeros((4, 5, 6), np.float32)}, r"field 'v' has shape \(4, 5, 6\)"),
        ({"vorticity": np.full((4, 5, 7), np.nan, np.float32)}, "'vorticity' has 140 NaN"),
        ({"t": np.array([0.0, 0.5, 0.25, 0.75])}, "t must be strictly increasing"),
        ({"x": np.array([-2, -1.5, -1, 0, 0.2, 0.5, 1.0])}, "x must be evenly spaced"),
        ({"metadata": json.dumps({"period": 1.0})}, "metadata lacks cycle"),
        ({"metadata": json.dumps({"period": 1.0, "cycle": 2.0, "wavelength": 1.0,
                                  "trailing_edge": [0, 0]})}, "cycle .* must equal nt"),
        ({"format": "something-else"}, "is not a trailtrack wake file"),
        ({"version": np.array([1, 1])}, "corrupt"),
        ({"metadata": "3"}, "metadata must be a JSON object"),
        ({"metadata": json.dumps({**_METADATA, "U": -1})}, "metadata U must be a positive"),
        ({"metadata": json.dumps({**_METADATA, "U": "fast"})}, "metadata U must be a positive"),
        ({"metadata": json.dumps({**_METADATA, "wavelength": 1e300})},
         "at most the grid's streamwise extent"),
        ({"metadata": json.dumps({**_METADATA, "period": 2.0})}, "at most the stored cycle"),
    ],
)
def test_inconsistent_files_are_refused(tmp_path, overrides, message):
    path = _write(tmp_path / "bad.npz", **overrides)
    with pytest.raises(WakeFileError, match=message):
        GriddedWake.load(path)


def test_corrupt_and_missing_files_are_refused(tmp_path):
    good = _write(tmp_path / "good.npz")
    GriddedWake.load(good)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(WakeFileError, match=r"truncated\.npz"):
        GriddedWake.load(truncated)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip at all")
    with pytest.raises(WakeFileError, match=r"not a readable \.npz"):
        GriddedWake.load(garbage)
    with pytest.raises(WakeFileError, match="does not exist"):
        GriddedWake.load(tmp_path / "absent.npz")
    assert zipfile.is_zipfile(good)


def _with_member(source, target, name, content: bytes) -> None:
    """``source`` with its member ``name`` replaced by ``content``."""
    with zipfile.ZipFile(source) as archive:
        members = {i.filename: archive.read(i) for i in archive.infolist()}
    members[name] = content
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            archive.writestr(member, data)


def test_a_file_declaring_more_than_a_wake_holds_is_refused_before_it_inflates(tmp_path,
                                                                               monkeypatch):
    import io

    from trailtrack.flows import gridded

    good = _write(tmp_path / "good.npz")
    # a header declaring 68 GB over a few bytes: numpy would allocate it all before reading
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                                  "shape": (8_500_000_000,)})
    huge = tmp_path / "huge.npz"
    _with_member(good, huge, "u.npy", header.getvalue() + b"\0" * 64)
    with pytest.raises(WakeFileError, match="declares 68 GB of arrays"):
        GriddedWake.load(huge)
    # a zip bomb: a member that deflates from kilobytes to more than the limit (lowered here
    # to 10 MB, so the test need not write gigabytes)
    monkeypatch.setattr(gridded, "MAX_FILE_BYTES", 10**7)
    bomb = tmp_path / "bomb.npz"
    zeros = io.BytesIO()
    np.save(zeros, np.zeros(2 * 10**6))  # 16 MB of zeros
    _with_member(good, bomb, "u.npy", zeros.getvalue())
    assert bomb.stat().st_size < 10**6
    with pytest.raises(WakeFileError, match=r"more than the 0\.01 GB a wake may hold"):
        GriddedWake.load(bomb)


def test_an_npy_file_named_npz_is_refused_in_one_line(tmp_path):
    renamed = tmp_path / "renamed.npz"
    with renamed.open("wb") as handle:
        np.save(handle, np.zeros(10))
    with pytest.raises(WakeFileError, match=r"not a readable \.npz archive") as error:
        GriddedWake.load(renamed)
    assert "\n" not in str(error.value)
