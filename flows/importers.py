"""Import of external CFD results (VTK, VTU, XDMF and the other formats meshio reads).

Each file is one frame of one cycle; the frames are taken as evenly spaced over ``cycle``. Point
data on any mesh are interpolated linearly (on the Delaunay triangulation of the points, built
once and shared by every frame and field) onto a regular grid, then stored as a
:class:`~flows.gridded.GriddedWake`. Data in a frame whose stream runs toward +x can be mirrored
(``flip_x``) into the reference frame, where it runs toward -x.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.interpolate import LinearNDInterpolator
from scipy.spatial import Delaunay
from tqdm.auto import tqdm

from trailtrack.core.validation import ParameterError, positive
from trailtrack.flows.gridded import MAX_FILE_BYTES, GriddedWake, WakeFileError


def _component(point_data: dict, spec: str, path: Path) -> np.ndarray:
    """A scalar from ``point_data``: a name, or ``name:index`` for a vector's component."""
    name, _, index = spec.partition(":")
    if name not in point_data:
        raise WakeFileError(f"{path} has no point data {name!r}; it has: "
                            f"{', '.join(sorted(point_data)) or 'none'}")
    values = np.asarray(point_data[name], dtype=np.float64)
    if index:
        if values.ndim != 2 or int(index) >= values.shape[1]:
            raise WakeFileError(f"{path}: {name!r} has no component {index}")
        return values[:, int(index)]
    if values.ndim != 1:
        raise WakeFileError(f"{path}: {name!r} is a vector; name a component as {name}:0")
    return values


def _check_spec(spec: str) -> None:
    """A point-data name, or ``name:index`` with a whole index >= 0 (``U:-1`` would read the
    last component, z, as a velocity)."""
    name, colon, index = spec.partition(":")
    if not name or (colon and not index.isdigit()):
        raise ParameterError(f"point data must be named as name or name:index with a whole "
                             f"index >= 0 (got {spec!r})")


def _check_box(box) -> tuple[float, float, float, float]:
    if len(box) != 4 or not all(np.isfinite(b) for b in box):
        raise ParameterError(f"the grid box must be four finite numbers xmin xmax ymin ymax "
                             f"(got {tuple(box)})")
    xmin, xmax, ymin, ymax = (float(b) for b in box)
    if not (xmin < xmax and ymin < ymax):
        raise ParameterError(f"the grid box must have xmin < xmax and ymin < ymax (got "
                             f"{tuple(box)})")
    return xmin, xmax, ymin, ymax


def _check_options(files, cycle, spacing, period, wavelength, trailing_edge, specs) -> None:
    """Every option of :func:`import_meshio`, before any file is read or interpolated."""
    if not files:
        raise ParameterError("no files to import")
    for path in map(Path, files):
        if path.suffix == ".npz":
            raise ParameterError(f"{path} is a wake file already; import reads CFD meshes "
                                 "(VTK, VTU, XDMF, ...); use the .npz as a --field directly")
        if not path.is_file():
            raise ParameterError(f"{path} does not exist or is not a file")
    positive("cycle", cycle)
    positive("grid spacing", spacing)
    if period is not None and positive("period", period) > cycle * (1 + 1e-9):
        raise ParameterError(f"period ({period:g}) must be at most the cycle ({cycle:g})")
    if wavelength is not None:
        positive("wavelength", wavelength)
    if len(trailing_edge) != 2 or not all(np.isfinite(e) for e in trailing_edge):
        raise ParameterError(f"the trailing edge must be two finite numbers (got "
                             f"{tuple(trailing_edge)})")
    for spec in specs:
        if spec:
            _check_spec(spec)


def import_meshio(
    files: Sequence[str | Path],
    cycle: float,
    *,
    spacing: float = 0.1,
    box: tuple[float, float, float, float] | None = None,
    velocity: tuple[str, str] = ("U:0", "U:1"),
    pressure: str | None = "p",
    vorticity: str | None = None,
    odor: str | None = None,
    flip_x: bool = False,
    period: float | None = None,
    wavelength: float | None = None,
    trailing_edge: tuple[float, float] = (0.0, 0.0),
    progress: bool = True,
) -> GriddedWake:
    """Read one cycle of frames with meshio and interpolate them onto a regular grid.

    Args:
        files: one file per frame, in time order, spanning one cycle evenly.
        cycle: time the frames span before they repeat (frames at ``k cycle / n``).
        spacing: grid spacing of the regular grid (adjusted slightly to fit the box exactly).
        box: ``(xmin, xmax, ymin, ymax)`` of the grid, in the reference frame (docs/science.md
        section 1.1); default: the data's
            bounding box.
        velocity, pressure, vorticity, odor: point-data names (``name:i`` for a component);
            ``None`` for absent fields (vorticity is then computed from the velocity).
        flip_x: mirror ``x -> -x`` (and ``u -> -u``, vorticity sign) into the reference frame.
        period, wavelength, trailing_edge: as for :meth:`GriddedWake.from_arrays`.
    """
    import meshio
    from scipy.spatial import QhullError

    _check_options(files, cycle, spacing, period, wavelength, trailing_edge,
                   (*velocity, pressure, vorticity, odor))
    if box is not None:
        box = _check_box(box)
    first = meshio.read(files[0])
    points = np.asarray(first.points[:, :2], dtype=np.float64)
    if not np.all(np.isfinite(points)):
        raise WakeFileError(f"{files[0]}: its mesh has NaN or infinite coordinates")
    sign = -1.0 if flip_x else 1.0
    points[:, 0] *= sign
    if box is None:
        box = (points[:, 0].min(), points[:, 0].max(), points[:, 1].min(), points[:, 1].max())
    xmin, xmax, ymin, ymax = _check_box(box)
    nx, ny = round((xmax - xmin) / spacing) + 1, round((ymax - ymin) / spacing) + 1
    if min(nx, ny) < 2:
        raise ParameterError(f"grid spacing {spacing:g} L leaves fewer than two points across "
                             f"the box {tuple(box)}; choose a spacing below "
                             f"{min(xmax - xmin, ymax - ymin) / 2:g}")
    size = nx * ny * len(files) * (2 + sum(1 for f in (pressure, odor) if f) + 1) * 4
    if size > MAX_FILE_BYTES:
        raise ParameterError(f"a grid of {nx} x {ny} points over {len(files)} frames takes "
                             f"{size / 1e9:.3g} GB, more than the {MAX_FILE_BYTES / 1e9:g} GB "
                             "a wake may hold; choose a larger spacing or a smaller box")
    x = np.linspace(xmin, xmax, nx)
    y = np.linspace(ymin, ymax, ny)
    grid = np.stack(np.meshgrid(x, y), axis=-1)
    try:
        triangulation = Delaunay(points)
    except (QhullError, ValueError) as error:
        raise WakeFileError(f"{files[0]}: its {points.shape[0]} mesh points cannot be "
                            "triangulated (fewer than three, or all on one line): "
                            f"{str(error).splitlines()[0]}") from None
    names = {"u": velocity[0], "v": velocity[1], "p": pressure, "vorticity": vorticity,
             "odor": odor}
    names = {k: v for k, v in names.items() if v}
    frames: dict[str, list[np.ndarray]] = {k: [] for k in names}
    for path in tqdm([Path(f) for f in files], desc="import", unit="frame",
                     disable=not progress):
        mesh = first if path == Path(files[0]) else meshio.read(path)
        if mesh.points.shape[0] != points.shape[0]:
            raise WakeFileError(f"{path} has {mesh.points.shape[0]} points, the first frame "
                                f"{points.shape[0]}; all frames must share one mesh")
        for key, spec in names.items():
            values = _component(mesh.point_data, spec, path)
            if key in ("u", "vorticity"):
                values = sign * values
            gridded = LinearNDInterpolator(triangulation, values)(grid)
            if not np.all(np.isfinite(gridded)):
                raise WakeFileError(f"{path}: the grid box {tuple(box)} reaches outside the "
                                    f"data (or {spec!r} has NaN); choose a smaller box")
            frames[key].append(gridded.astype(np.float32))
    arrays = {k: np.stack(v) for k, v in frames.items()}
    n = len(files)
    return GriddedWake.from_arrays(
        x, y, np.arange(n) * cycle / n, arrays.pop("u"), arrays.pop("v"), cycle=cycle,
        period=period, wavelength=wavelength, trailing_edge=trailing_edge,
        metadata={"source": {"kind": "imported", "files": [str(f) for f in files]},
                  "flip_x": flip_x},
        **arrays,
    )
