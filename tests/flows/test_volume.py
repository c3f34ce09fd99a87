"""Gridded volumes for the 3D agent: they interpolate consistently, wrap in time, round-trip
exactly and refuse corrupt files; the extruded wake."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trailtrack.flows.catalogue import open_wake
from trailtrack.flows.volume import GriddedVolume, TravelingWave3D, VolumeFileError

K = 2 * np.pi  # wavenumber of the test wave (lambda = 1)


def _random_volume(seed=0, dtype=np.float64):
    rng = np.random.default_rng(seed)
    x, y, z, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.linspace(0, 1.5, 4), \
        np.arange(6) * 0.5
    fields = {q: rng.normal(size=(6, 4, 5, 7)).astype(dtype) for q in ("pressure", "odor")}
    metadata = {"period": 3.0, "cycle": 3.0, "wavelength": 2.0, "source": [0.0, 0.0, 0.5]}
    return GriddedVolume(x, y, z, t, fields, metadata)


def test_a_trilinear_field_is_reproduced_exactly():
    x, y, z, t = np.linspace(-2, 2, 9), np.linspace(-1, 1, 5), np.linspace(0, 3, 4), \
        np.arange(4) * 0.25
    T, Z, Y, X = np.meshgrid(t, z, y, x, indexing="ij")
    g = 1.5 + 2 * X - 3 * Y + 0.5 * Z + 0.5 * X * Y - Y * Z + 0.25 * X * Y * Z + 0.8 * T
    volume = GriddedVolume(x, y, z, t, {"pressure": g},
                           {"period": 1.0, "cycle": 1.0, "wavelength": 1.0, "source": [0, 0, 0]})
    points = np.random.default_rng(0).uniform([-2, -1, 0], [2, 1, 3], (300, 3))
    sample = volume.sample("pressure", points, 0.6)  # between frames 2 and 3: linear in time
    px, py, pz = points.T
    np.testing.assert_allclose(sample.value, 1.5 + 2 * px - 3 * py + 0.5 * pz + 0.5 * px * py
                               - py * pz + 0.25 * px * py * pz + 0.8 * 0.6, atol=1e-12)
    np.testing.assert_allclose(sample.gradient, np.column_stack([
        2 + 0.5 * py + 0.25 * py * pz, -3 + 0.5 * px - pz + 0.25 * px * pz,
        0.5 - py + 0.25 * px * py]), atol=1e-12)
    with pytest.raises(ValueError, match="has no 'speed' signal"):
        volume.sample("speed", points, 0.0)


def test_gradients_are_the_derivatives_of_the_interpolated_values():
    volume = _random_volume()
    rng = np.random.default_rng(1)
    points = rng.uniform([-2, -1, 0], [1, 1, 1.5], (400, 3))
    t = rng.uniform(0, 7, 400)
    h = 1e-6
    gradient = volume.sample("odor", points, t).gradient
    origin, spacing = np.array([-2.0, -1.0, 0.0]), np.array([0.5, 0.5, 0.5])
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        numeric = (volume.sample("odor", points + step, t).value
                   - volume.sample("odor", points - step, t).value) / (2 * h)
        # away from cell faces, where the piecewise-trilinear interpolant's derivative jumps
        cell = (points[:, axis] - origin[axis]) / spacing[axis]
        interior = np.abs(cell - np.round(cell)) > 1e-3
        np.testing.assert_allclose(gradient[interior, axis], numeric[interior], rtol=1e-5,
                                   atol=1e-6)


def test_the_gridded_wave_matches_the_analytic_wave(gridded_wave):
    rng = np.random.default_rng(2)
    points = rng.uniform([-20, -7, -7], [6, 7, 7], (3000, 3))
    t = rng.uniform(0, 4, 3000)
    exact = TravelingWave3D().sample("speed", points, t)
    sample = gridded_wave.sample("speed", points, t)
    # Linear in x (h = 0.05) and in time (1/40 of a period): the value's error is at most
    # h^2 |g''| / 8 plus (w dt)^2 / 8 |g|, the gradient's (first order) h |g''| / 2 plus the
    # time error of the gradient; across y and z the wave is constant, so exactly reproduced.
    h, w_dt = 0.05, K / 40
    np.testing.assert_allclose(sample.value, exact.value, atol=K**2 * h**2 / 8 + w_dt**2 / 8)
    np.testing.assert_allclose(sample.gradient[:, 0], exact.gradient[:, 0],
                               atol=K**2 * h / 2 + K * w_dt**2 / 8)
    np.testing.assert_array_equal(sample.gradient[:, 1:], 0.0)


def test_time_wraps_seamlessly_and_sensors_past_the_grid_read_the_edge():
    volume = _random_volume()
    points = np.array([[-1.3, 0.2, 0.7], [0.4, -0.9, 1.1]])
    a = volume.sample("pressure", points, 1.37)
    b = volume.sample("pressure", points, 1.37 + 4 * volume.cycle)
    np.testing.assert_allclose(a.value, b.value, atol=1e-12)
    node = np.array([[volume.x[3], volume.y[2], volume.z[1]]])
    late = volume.sample("pressure", node, volume.cycle - 0.25).value[0]  # last frame to first
    assert late == pytest.approx(volume.fields["pressure"][[5, 0], 1, 2, 3].mean(), abs=1e-12)
    corner = volume.sample("pressure", np.array([[1.0, 1.0, 1.5]]), 0.5)
    beyond = volume.sample("pressure", np.array([[4.0, 3.0, 9.0]]), 0.5)
    assert beyond.value[0] == pytest.approx(corner.value[0])
    np.testing.assert_array_equal(beyond.gradient, 0.0)
    assert volume.bounds.as_tuple() == (-2.0, 1.0, -1.0, 1.0, 0.0, 1.5)
    with pytest.raises(ValueError, match="N x 3 array"):
        volume.sample("pressure", points[:, :2], 0.0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_save_and_load_round_trip_exactly(tmp_path, dtype):
    volume = _random_volume(3, dtype)
    path = tmp_path / "volume.npz"
    volume.save(path)
    loaded = GriddedVolume.load(path)
    for name in ("x", "y", "z", "t"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(volume, name))
    assert loaded.fields.keys() == volume.fields.keys()
    for name, values in volume.fields.items():
        assert loaded.fields[name].dtype == dtype
        np.testing.assert_array_equal(loaded.fields[name], values)
    assert loaded.metadata == volume.metadata
    points = np.random.default_rng(4).uniform([-2, -1, 0], [1, 1, 1.5], (50, 3))
    a, b = volume.sample("odor", points, 0.8), loaded.sample("odor", points, 0.8)
    np.testing.assert_array_equal(a.value, b.value)
    np.testing.assert_array_equal(a.gradient, b.gradient)
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def _write(path, **overrides):
    x, y, z, t = np.linspace(-2, 1, 7), np.linspace(-1, 1, 5), np.linspace(-1, 1, 3), \
        np.arange(4) * 0.25
    content = dict(format="trailtrack-volume", version=1, x=x, y=y, z=z, t=t,
                   speed=np.ones((4, 3, 5, 7)),
                   metadata=json.dumps({"period": 1.0, "cycle": 1.0, "wavelength": 1.0,
                                        "source": [0.0, 0.0, 0.0]}))
    content.update(overrides)
    np.savez_compressed(path, **{k: v for k, v in content.items() if v is not None})
    return path


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"version": 2}, "format version 2; this trailtrack reads version 1"),
        ({"z": None}, "lacks z"),
        ({"speed": np.ones((4, 3, 5, 6))}, r"field 'speed' has shape \(4, 3, 5, 6\), "
                                           r"expected \(nt, nz, ny, nx\) = \(4, 3, 5, 7\)"),
        ({"speed": np.full((4, 3, 5, 7), np.nan)}, "'speed' has 420 NaN"),
        ({"x": np.array([-2, -1.5, -1, 0, 0.2, 0.5, 1.0])}, "x must be evenly spaced"),
        ({"t": np.array([0.0, 0.5, 0.25, 0.75])}, "t must be strictly increasing"),
        ({"speed": None}, "there is no field"),
        ({"u": np.ones((4, 3, 5, 7))}, "unknown arrays u"),
        ({"metadata": json.dumps({"period": 1.0, "cycle": 1.0, "wavelength": 1.0})},
         "metadata lacks source"),
        ({"metadata": json.dumps({"period": 1.0, "cycle": 1.0, "wavelength": 1.0,
                                  "source": [5.0, 0.0, 0.0]})}, "source .* outside the grid"),
        ({"format": "trailtrack-wake"}, "is not a trailtrack volume file"),
    ],
)
def test_inconsistent_files_are_refused(tmp_path, overrides, message):
    path = _write(tmp_path / "bad.npz", **overrides)
    with pytest.raises(VolumeFileError, match=message):
        GriddedVolume.load(path)


def test_unreadable_files_are_refused(tmp_path):
    with pytest.raises(VolumeFileError, match="does not exist"):
        GriddedVolume.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip archive")
    with pytest.raises(VolumeFileError, match=r"not a readable \.npz archive"):
        GriddedVolume.load(junk)


def test_extruded_field_is_the_wake_under_a_gaussian_envelope():
    wake = open_wake("default").cropped((-6.0, 1.0, -2.0, 2.0), stride=4)
    z = np.linspace(-2.0, 2.0, 9)
    volume = GriddedVolume.extruded(wake, z, width=1.0)
    assert volume.quantities == ("speed",) and volume.source == (0.0, 0.0, 0.0)
    assert volume.bounds.as_tuple()[4:] == (-2.0, 2.0)
    assert "not a 3D wake" in volume.metadata["construction"]["note"]
    Y, X = np.meshgrid(wake.y, wake.x, indexing="ij")
    plane = np.column_stack([X.ravel(), Y.ravel()])
    for k in (0, 13):
        g2 = wake.sample("speed", plane, wake.t[k]).value
        for height in (0.0, 1.0, -1.5):  # grid nodes in z
            nodes = np.column_stack([plane, np.full(len(plane), height)])
            g = volume.sample("speed", nodes, wake.t[k]).value
            np.testing.assert_allclose(g, g2 * np.exp(-0.5 * height**2), rtol=1e-6,
                                       atol=1e-6)  # float32 storage
    # between nodes across z, the z-gradient is the envelope's, to the chord's accuracy
    mid = np.column_stack([plane, np.full(len(plane), 0.75)])
    sample = volume.sample("speed", mid, wake.t[5])
    chord_slope = (np.exp(-0.5) - np.exp(-0.5 * 0.25)) / 0.5
    g2 = wake.sample("speed", plane, wake.t[5]).value
    np.testing.assert_allclose(sample.gradient[:, 2], g2 * chord_slope, rtol=1e-5, atol=1e-6)
