"""Import of external CFD results (VTK, VTU, XDMF and the other formats meshio reads).

Each file is one frame of one cycle; the frames are taken as evenly spaced over ``cycle``. Point
data on any mesh are interpolated linearly (on the Delaunay triangulation of the points, built
once and shared by every frame and field) onto a regular grid, then stored as a
:class:`~flows.gridded.GriddedWake`. Data in a frame whose stream runs toward +x can be mirrored
(``flip_x``) into the reference frame, where it runs toward -x.
"""

from __future__ import annotations

import contextlib
import io
import sys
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


def _check_box(box, source: str = "the grid box",
               remedy: str = "") -> tuple[float, float, float, float]:
    """``box`` (xmin, xmax, ymin, ymax) as floats; ``source`` names it in an error, which
    ends with ``remedy``."""
    if len(box) != 4 or not all(np.isfinite(b) for b in box):
        raise ParameterError(f"{source} must be four finite numbers xmin xmax ymin ymax "
                             f"(got {tuple(box)}){remedy}")
    xmin, xmax, ymin, ymax = (float(b) for b in box)
    if not (xmin < xmax and ymin < ymax):
        raise ParameterError(f"{source} must have xmin < xmax and ymin < ymax (got "
                             f"{tuple(box)}){remedy}")
    if not (np.isfinite(xmax - xmin) and np.isfinite(ymax - ymin)):  # Python floats: inf
        raise ParameterError(f"{source} {(xmin, xmax, ymin, ymax)} is wider than a float "
                             f"holds: its width and height must be finite (below 1.8e+308)"
                             f"{remedy}")
    return xmin, xmax, ymin, ymax


def _grid_axes(box, spacing: float, frames: int, fields: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid's x and y over ``box`` at about ``spacing``, refusing, before anything is
    allocated, a grid with fewer than two points across or more than a wake may hold."""
    xmin, xmax, ymin, ymax = box
    width, height = xmax - xmin, ymax - ymin
    bytes_per_point = frames * fields * 4  # float32
    estimate = (width / spacing + 1) * (height / spacing + 1) * bytes_per_point  # inf: too fine
    nx = ny = 0
    if estimate <= 2 * MAX_FILE_BYTES:  # small enough to count exactly
        nx, ny = round(width / spacing) + 1, round(height / spacing) + 1
        if min(nx, ny) < 2:
            raise ParameterError(f"grid spacing {spacing:g} L leaves fewer than two points "
                                 f"across the box {tuple(box)}; choose a spacing below "
                                 f"{min(width, height) / 2:g}")
        estimate = nx * ny * bytes_per_point
    if estimate > MAX_FILE_BYTES:
        most = MAX_FILE_BYTES / bytes_per_point  # the most points the grid may hold
        # the spacing s at which (width / s + 1.5) (height / s + 1.5) = most, a bound on the
        # points rounded: every spacing from s up fits (solved in units of the longer side,
        # whose square may overflow)
        side = max(width, height)
        a, b, c = most - 2.25, 1.5 * (width / side + height / side), width / side * height / side
        finest = side * ((b + np.sqrt(b * b + 4 * a * c)) / (2 * a)) if most >= 4 else None
        across = [f"{n:.3g}" if np.isfinite(n) else "over 1e308"
                  for n in (width / spacing + 1, height / spacing + 1)]
        shape = f"{nx} x {ny}" if nx else f"{across[0]} x {across[1]} (estimated)"
        size = f"{estimate / 1e9:.3g} GB" if np.isfinite(estimate) else "over 1e299 GB"
        if finest is not None:  # rounded up to three digits, so that the one shown fits
            digits = 10.0 ** (np.floor(np.log10(finest)) - 2)
            finest = np.ceil(finest * (1 + 1e-9) / digits) * digits
        advice = (f"choose a spacing of at least {finest:.3g} L or a smaller box"
                  if finest else "import fewer frames")
        raise ParameterError(f"grid spacing {spacing:g} L over the box {tuple(box)} makes a "
                             f"grid of {shape} points over {frames} frame"
                             f"{'s' if frames != 1 else ''} that takes {size}, "
                             f"more than the {MAX_FILE_BYTES / 1e9:g} GB a wake may hold; "
                             f"{advice}")
    return np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny)


def _check_options(files, cycle, spacing, period, wavelength, trailing_edge, velocity,
                   specs) -> None:
    """Every option of :func:`import_meshio`, before any file is read or interpolated."""
    if not files:
        raise ParameterError("no files to import")
    for path in map(Path, files):
        if path.suffix == ".npz":
            raise ParameterError(f"{path} is a wake file already; import reads CFD meshes "
                                 "(VTK, VTU, XDMF, ...); use the .npz as a --field directly")
        if not path.is_file():
            raise ParameterError(f"{path} does not exist or is not a file")
        _formats(path)
    positive("cycle", cycle)
    positive("grid spacing", spacing)
    if period is not None and positive("period", period) > cycle * (1 + 1e-9):
        raise ParameterError(f"period ({period:g}) must be at most the cycle ({cycle:g})")
    if wavelength is not None:
        positive("wavelength", wavelength)
    if len(trailing_edge) != 2 or not all(np.isfinite(e) for e in trailing_edge):
        raise ParameterError(f"the trailing edge must be two finite numbers (got "
                             f"{tuple(trailing_edge)})")
    if len(velocity) != 2 or not all(isinstance(v, str) and v for v in velocity):
        raise ParameterError(f"the velocity needs two point-data names, as name or name:index "
                             f"(such as U:0 and U:1; got {tuple(velocity)})")
    for spec in (*velocity, *specs):
        if spec:
            _check_spec(spec)


def _formats(path: Path) -> list[str]:
    """The meshio formats a file's extension names (as meshio deduces them, compound
    extensions such as ``.vol.gz`` included), refusing a file whose extension names none."""
    import meshio

    suffixes = [s.lower() for s in path.suffixes]
    formats = [f for n in range(len(suffixes), 0, -1)
               for f in meshio.extension_to_filetypes.get("".join(suffixes[-n:]), [])]
    if not formats:
        known = ", ".join(sorted(meshio.extension_to_filetypes))
        if not path.suffix:
            raise ParameterError(f"{path} has no extension, and import tells a file's format "
                                 f"by its extension: name it with one of {known}")
        raise ParameterError(f"{path}: import reads no format with the extension "
                             f"{path.suffix!r}; it reads, by extension: {known}")
    return formats


def _read(path: Path):
    """The mesh in ``path``, read by meshio as each format its extension names in turn; one
    that none reads is a one-line :class:`WakeFileError`. meshio's readers fail in many ways on
    a damaged file (a UnicodeDecodeError, a struct or XML error, sys.exit after printing), so
    every exception, and the exit, is caught here and its first line reported; what meshio
    prints is held back and passed on only with a mesh read."""
    import meshio

    reasons = []
    for fmt in _formats(path):
        said = io.StringIO()
        try:
            with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
                mesh = meshio.read(path, file_format=fmt)
        except (Exception, SystemExit) as error:
            if isinstance(error, SystemExit):  # meshio printed why, if anything, and exited
                lines = [line.strip() for line in said.getvalue().splitlines()]
                lines = [line for line in lines if line and not line.startswith("Error:")]
                text = lines[0] if lines else "meshio cannot parse it"
            else:
                text = f"{type(error).__name__}: {error}".splitlines()[0]
            reasons.append(f"as {fmt}: {text}")
            continue
        if said.getvalue():
            sys.stderr.write(said.getvalue())
        return mesh
    raise WakeFileError(f"{path} cannot be read ({'; '.join(reasons)})")


def _check_same_mesh(mesh, points: np.ndarray, path: Path, first: str | Path) -> None:
    """Refuse a frame whose mesh is not the first frame's ``points``: every frame is
    interpolated on the first one's triangulation, so a moved point would silently misplace
    its values."""
    if mesh.points.shape[0] != points.shape[0]:
        raise WakeFileError(f"{path} has {mesh.points.shape[0]} points, the first frame "
                            f"{points.shape[0]}; all frames must share one mesh")
    here = np.asarray(mesh.points[:, :2], dtype=np.float64)
    moved = np.abs(here - points).max(axis=1)
    tolerance = 1e-9 * float(np.ptp(points, axis=0).max())
    if not np.all(moved <= tolerance):  # NaN too
        i = int(np.argmax(~(moved <= tolerance)))
        raise WakeFileError(f"{path}: its mesh point {i} lies at ({here[i, 0]:g}, "
                            f"{here[i, 1]:g}), in the first frame {first} at "
                            f"({points[i, 0]:g}, {points[i, 1]:g}); all frames must share one "
                            "mesh, point for point (import does not follow a moving mesh)")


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
    from scipy.spatial import QhullError

    _check_options(files, cycle, spacing, period, wavelength, trailing_edge, velocity,
                   (pressure, vorticity, odor))
    stored = 3 + sum(1 for f in (pressure, odor) if f)  # u, v, vorticity and these
    if box is not None:
        box = _check_box(box)
        x, y = _grid_axes(box, spacing, len(files), stored)  # before any file is read
    first = _read(Path(files[0]))
    mesh_points = np.asarray(first.points[:, :2], dtype=np.float64)
    if not np.all(np.isfinite(mesh_points)):
        raise WakeFileError(f"{files[0]}: its mesh has NaN or infinite coordinates")
    sign = -1.0 if flip_x else 1.0
    points = mesh_points * [sign, 1.0]
    if box is None:
        box = _check_box((points[:, 0].min(), points[:, 0].max(), points[:, 1].min(),
                          points[:, 1].max()), f"the bounding box of {files[0]}'s mesh",
                         "; give a box inside the data")
        x, y = _grid_axes(box, spacing, len(files), stored)
    grid = np.stack(np.meshgrid(x, y), axis=-1)
    try:
        triangulation = Delaunay(points)
    except (QhullError, ValueError) as error:
        raise WakeFileError(f"{files[0]}: its {points.shape[0]} mesh points cannot be "
                            "triangulated (fewer than three, all on one line, or spread too "
                            "far for Qhull's precision): "
                            f"{str(error).splitlines()[0]}") from None
    names = {"u": velocity[0], "v": velocity[1], "p": pressure, "vorticity": vorticity,
             "odor": odor}
    names = {k: v for k, v in names.items() if v}
    frames: dict[str, list[np.ndarray]] = {k: [] for k in names}
    for path in tqdm([Path(f) for f in files], desc="import", unit="frame",
                     disable=not progress):
        mesh = first if path == Path(files[0]) else _read(path)
        _check_same_mesh(mesh, mesh_points, path, files[0])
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
