"""Import of external CFD frames through meshio onto a regular grid."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from trailtrack.flows.gridded import WakeFileError
from trailtrack.flows.importers import import_meshio


def _velocity(x, y, t):
    """A smooth travelling pattern, streaming toward +x (as many solvers set it up)."""
    phase = 2 * np.pi * (x / 3.0 - t)
    u = 1.0 + 0.2 * np.cos(phase) * np.exp(-(y**2))
    v = 0.3 * np.sin(phase) * np.exp(-(y**2))
    return u, v, 0.5 * np.cos(phase)


def _write_frames(folder, n=8):
    rng = np.random.default_rng(0)
    inner = rng.uniform([0, -2], [6, 2], (3000, 2))
    corners = np.array([[0, -2], [6, -2], [0, 2], [6, 2]], dtype=float)
    edges = np.concatenate([np.column_stack([np.linspace(0, 6, 40), np.full(40, s)])
                            for s in (-2.0, 2.0)] +
                           [np.column_stack([np.full(40, s), np.linspace(-2, 2, 40)])
                            for s in (0.0, 6.0)])
    xy = np.concatenate([inner, corners, edges])
    points = np.column_stack([xy, np.zeros(len(xy))])
    files = []
    for k in range(n):
        u, v, p = _velocity(xy[:, 0], xy[:, 1], k / n)
        mesh = meshio.Mesh(points, [("vertex", np.arange(len(xy))[:, None])],
                           point_data={"U": np.column_stack([u, v, np.zeros_like(u)]), "p": p})
        path = folder / f"frame{k:03d}.vtu"
        mesh.write(path)
        files.append(path)
    return files


def test_imported_frames_match_the_source_field(tmp_path):
    files = _write_frames(tmp_path)
    wake = import_meshio(files, cycle=1.0, spacing=0.1, box=(-6.0, 0.0, -2.0, 2.0),
                         flip_x=True, wavelength=3.0, trailing_edge=(0.0, 0.0),
                         progress=False)
    assert wake.fields["u"].shape == (8, 41, 61)
    k = 3
    X, Y = np.meshgrid(wake.x, wake.y)
    u, v, p = _velocity(-X, Y, k / 8)  # the reference frame mirrors x
    np.testing.assert_allclose(wake.fields["u"][k], -u, atol=0.02)
    np.testing.assert_allclose(wake.fields["v"][k], v, atol=0.03)
    np.testing.assert_allclose(wake.fields["p"][k], p, atol=0.05)
    assert wake.metadata["cycle"] == 1.0 and wake.wavelength == 3.0
    assert set(wake.quantities) == {"speed", "pressure", "vorticity", "vorticity-magnitude",
                                    "cross-stream-velocity"}


def test_import_errors_are_clear(tmp_path):
    files = _write_frames(tmp_path, n=2)
    with pytest.raises(WakeFileError, match="has no point data 'velocity'; it has: U, p"):
        import_meshio(files, cycle=1.0, velocity=("velocity:0", "velocity:1"), progress=False)
    with pytest.raises(WakeFileError, match="reaches outside the data"):
        import_meshio(files, cycle=1.0, box=(-1.0, 8.0, -2.0, 2.0), progress=False)


def _mesh_file(path, xy):
    points = np.column_stack([xy, np.zeros(len(xy))])
    meshio.Mesh(points, [("vertex", np.arange(len(xy))[:, None])],
                point_data={"U": np.ones((len(xy), 3)), "p": np.zeros(len(xy))}).write(path)
    return path


@pytest.mark.parametrize(("options", "message"), [
    ({"box": (2.0, 1.0, -1.0, 1.0)}, "xmin < xmax"),
    ({"box": (0.0, float("nan"), -1.0, 1.0)}, "four finite numbers"),
    ({"spacing": 100.0}, "fewer than two points across"),  # once an IndexError
    ({"spacing": 1e-7}, "more than the 4 GB"),  # petabytes
    ({"period": -1.0}, "period must be > 0"),  # once found after interpolating every frame
    ({"period": 2.0}, "at most the cycle"),
    ({"velocity": ("U:-1", "U:0")}, "whole index >= 0"),  # -1 read z as u
    ({"wavelength": 0.0}, "wavelength must be > 0"),
])
def test_bad_import_options_are_refused_before_any_interpolation(tmp_path, options, message):
    from trailtrack.core.validation import ParameterError

    files = _write_frames(tmp_path, n=2)
    with pytest.raises(ParameterError, match=message) as error:
        import_meshio(files, cycle=1.0, progress=False, **options)
    assert "\n" not in str(error.value)


def test_degenerate_meshes_and_wrong_inputs_are_one_line_errors(tmp_path):
    from trailtrack.core.validation import ParameterError

    line = _mesh_file(tmp_path / "line.vtu", np.column_stack([np.linspace(0, 1, 10),
                                                              np.zeros(10)]))
    single = _mesh_file(tmp_path / "single.vtu", np.array([[0.0, 0.0]]))
    for path in (line, single):
        with pytest.raises(WakeFileError, match="cannot be triangulated") as error:
            import_meshio([path], cycle=1.0, box=(0.0, 1.0, -1.0, 1.0), progress=False)
        assert "\n" not in str(error.value)
    xy = np.random.default_rng(0).uniform(0, 1, (50, 2))
    xy[3] = np.nan
    with pytest.raises(WakeFileError, match="NaN or infinite coordinates"):
        import_meshio([_mesh_file(tmp_path / "nan.vtu", xy)], cycle=1.0, progress=False)
    wake = tmp_path / "wake.npz"
    wake.write_bytes(b"")
    with pytest.raises(ParameterError, match="is a wake file already"):
        import_meshio([wake], cycle=1.0, progress=False)
