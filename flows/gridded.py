"""Gridded, time-periodic wakes: a file format and a field that interpolates it.

Format (version 1): a compressed numpy ``.npz`` archive, chosen because numpy reads it with no
other dependency, each array is stored and compressed on its own, and it is a plain zip that any
language can open. It holds

===============  =====================  =====================================================
key              shape, type            meaning
===============  =====================  =====================================================
``format``       str                    ``"trailtrack-wake"``
``version``      int                    1
``x``, ``y``     (nx,), (ny,) float64   cell-centre coordinates, increasing, evenly spaced
``t``            (nt,) float64          frame times, evenly spaced by ``cycle / nt``
``u``, ``v``     (nt, ny, nx) number    velocity (the free stream is ``(-U, 0)``); fields are
                                        float32, float64 or scaled int16 (below)
``p``            (nt, ny, nx) float     pressure (optional)
``vorticity``    (nt, ny, nx) float     signed vorticity ``dv/dx - du/dy``
``odor``         (nt, ny, nx) float     passive scalar concentration (optional)
``<f>_scale``,   float64                for a field ``f`` stored as int16 (see ``save``):
``<f>_offset``                          ``value = offset + scale * stored``
``metadata``     str (JSON)             at least ``period``, ``cycle``, ``wavelength`` and
                                        ``trailing_edge``; generators add the source, Re, St,
                                        Pe, solver parameters and the command that made it
===============  =====================  =====================================================

The frames cover one whole cycle (``cycle``: a whole number of shedding periods ``period``, or a
manoeuvre's whole cycle); the frame after the last is the first again, so time wraps seamlessly.

:class:`GriddedWake` interpolates bilinearly in space and linearly in time. Its gradients are
the exact derivatives of that interpolant, so values and gradients agree. Speed is
``|(u, v)|`` of the interpolated velocity; ``vorticity`` is the interpolated signed vorticity and
``vorticity-magnitude`` its absolute value, with gradients to match. A sensor that reaches past the
grid reads the edge values (held constant outward); a swimmer whose centre leaves the grid has left
the domain.
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import numba as nb
import numpy as np

from trailtrack.core.archives import open_arrays, write_arrays
from trailtrack.core.records import parse_json
from trailtrack.core.validation import ParameterError
from trailtrack.flows.base import Bounds, Field, FieldKernel

FORMAT = "trailtrack-wake"
VERSION = 1
MAX_FILE_BYTES = 4 * 10**9
"""The most a wake (or volume) file may hold once read: 4 GB (a catalogue wake holds 0.1-0.2
GB); a file declaring more is refused before anything inflates."""
FIELDS = ("u", "v", "p", "vorticity", "odor")
_STORED_AS = {"speed": "u", "pressure": "p", "vorticity": "vorticity", "odor": "odor",
              "vorticity-magnitude": "vorticity", "cross-stream-velocity": "v"}
"""Each sensed quantity and the stored field it is computed from."""
REQUIRED_METADATA = ("period", "cycle", "wavelength", "trailing_edge")


class WakeFileError(ParameterError):
    """A wake file is unreadable, incomplete or inconsistent."""


@nb.njit(cache=True, error_model="numpy", inline="always")
def _bilinear(grid, k, j, i, f, wx, wy):
    """Value and derivatives (per cell) of the bilinear interpolant of field ``f`` in frame
    ``k`` of ``grid``, stored ``(ny, nx, nt, fields)``."""
    f00, f01 = grid[j, i, k, f], grid[j, i + 1, k, f]
    f10, f11 = grid[j + 1, i, k, f], grid[j + 1, i + 1, k, f]
    low = f00 + wx * (f01 - f00)
    high = f10 + wx * (f11 - f10)
    return low + wy * (high - low), (f01 - f00) + wy * ((f11 - f10) - (f01 - f00)), high - low


@nb.njit(cache=True, error_model="numpy", inline="always")
def locate_axis(value, origin, inverse_spacing, n):
    """Cell index, fraction and slope factor along one axis, clamped to the grid (the edge
    cells' outer halves and beyond read the edge values, with no slope; so does NaN)."""
    s = (value - origin) * inverse_spacing
    inside = s > 0.0 and s < n - 1
    s = s if s > 0.0 else 0.0  # selections rather than branches or min/max: see _sample
    s = s if s < n - 1 else n - 1.0
    i = np.int64(s)
    i = i if i < n - 2 else n - 2
    return i, s - i, inverse_spacing if inside else 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _cell(params, x, y, t):
    """Where ``(x, y, t)`` falls: cell indices, fractions and the derivative factors.

    ``params`` = (x0, 1/dx, nx, y0, 1/dy, ny, t0, 1/dt, nt); time is periodic over nt frames.
    """
    i, wx, sx = locate_axis(x, params[0], params[1], np.int64(params[2]))
    j, wy, sy = locate_axis(y, params[3], params[4], np.int64(params[5]))
    k, k1, wt = locate_time(t, params[6], params[7], np.int64(params[8]))
    return i, j, k, k1, wx, wy, wt, sx, sy


@nb.njit(cache=True, error_model="numpy", inline="always")
def locate_time(t, origin, inverse_spacing, nt):
    """The frames on either side of ``t`` and the fraction between them, periodic over ``nt``
    frames (the last frame is followed by the first)."""
    s = (t - origin) * inverse_spacing
    s -= nt * np.floor(s / nt)  # a float: no round trip through an integer
    k = np.int64(s)
    rounded_up = k >= nt  # s rounded up to nt: the first frame
    wt = 0.0 if rounded_up else s - k
    k = 0 if rounded_up else k
    return k, (k + 1 if k + 1 < nt else 0), wt


@nb.njit(cache=True, error_model="numpy", inline="always")
def _interpolate(grid, cell, f):
    """Value and spatial gradient of field ``f`` in the ``cell`` found by :func:`_cell`."""
    i, j, k, k1, wx, wy, wt, sx, sy = cell
    a, ax, ay = _bilinear(grid, k, j, i, f, wx, wy)
    b, bx, by = _bilinear(grid, k1, j, i, f, wx, wy)
    return a + wt * (b - a), sx * (ax + wt * (bx - ax)), sy * (ay + wt * (by - ay))


@nb.njit(cache=True, error_model="numpy", inline="always")
def _sample(params, data, x, y, t, q):
    # One array for all fields, indexed by a number: choosing among several arrays would cost
    # reference counting at every sample. params[9 + n] is the slot of FIELDS[n]. Every
    # quantity's value is computed and the one asked for selected, with no branch and no call
    # left once inlined: so the evaluator's loop over lanes vectorises, gathers and all
    # (docs/notes/evaluator.md, "Lanes"); the velocity's second field is read for every
    # quantity.
    grid = data[0]
    cell = _cell(params, x, y, t)
    # the field read first: u (speed), p, vorticity (either sign), odor, v (cross-stream)
    first = np.int64(params[9 if q == 0 else (12 if q == 2 or q == 4 else (
        11 if q == 1 else (10 if q == 5 else 13)))])
    a, ax, ay = _interpolate(grid, cell, first)
    vv, vx, vy = _interpolate(grid, cell, np.int64(params[10]))
    speed = math.sqrt(a * a + vv * vv)  # q == 0: |u|, its gradient 0 where the flow stops
    moving = speed != 0.0
    speed_x = (a * ax + vv * vx) / speed if moving else 0.0
    speed_y = (a * ay + vv * vy) / speed if moving else 0.0
    sign = 1.0 if a >= 0.0 or q != 4 else -1.0  # q == 4: |omega|
    is_speed = q == 0
    return (speed if is_speed else sign * a, speed_x if is_speed else sign * ax,
            speed_y if is_speed else sign * ay)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _velocity(params, data, x, y, t):
    grid = data[0]
    cell = _cell(params, x, y, t)
    return (_interpolate(grid, cell, np.int64(params[9]))[0],
            _interpolate(grid, cell, np.int64(params[10]))[0],
            _interpolate(grid, cell, np.int64(params[12]))[0])


class GriddedWake(Field):
    """A wake stored on a regular grid and a cycle of evenly spaced frames (see module doc)."""

    name = "gridded-wake"
    has_velocity = True

    def __init__(self, x: np.ndarray, y: np.ndarray, t: np.ndarray,
                 fields: dict[str, np.ndarray], metadata: dict[str, Any],
                 origin: str = "arrays") -> None:
        for name, axis in zip("xyt", (x, y, t), strict=True):
            if np.asarray(axis).dtype.kind not in "fiu":
                raise WakeFileError(f"{origin}: {name} must be numbers (got "
                                    f"{np.asarray(axis).dtype})")
        x, y, t = (np.asarray(a, dtype=np.float64) for a in (x, y, t))
        _check_grid(x, y, t, fields, metadata, origin)
        self.x, self.y, self.t = x, y, t
        self.metadata = metadata
        self.name = str(metadata.get("name", GriddedWake.name))
        self.quantities = tuple(q for q, need in _STORED_AS.items() if need in fields)
        # The kernel reads all fields from one array (ny, nx, nt, fields): a grid point's whole
        # cycle is contiguous, and a swimmer stays near a few points for many steps while time
        # runs through the frames, so its samples hit the cache. ``fields`` keeps (nt, ny, nx)
        # views into it.
        names = [k for k in FIELDS if k in fields]
        grid = np.empty((y.size, x.size, t.size, len(names)), dtype=fields["u"].dtype)
        for slot, name in enumerate(names):
            grid[..., slot] = np.moveaxis(fields[name], 0, -1)
        self.fields = {name: np.moveaxis(grid[..., slot], -1, 0)
                       for slot, name in enumerate(names)}
        nt = t.size
        slots = [names.index(k) if k in names else -1 for k in FIELDS]
        params = np.array([x[0], 1.0 / (x[1] - x[0]), x.size, y[0], 1.0 / (y[1] - y[0]),
                           y.size, t[0], nt / metadata["cycle"], nt, *slots], dtype=np.float64)
        bounds = Bounds(float(x[0]), float(x[-1]), float(y[0]), float(y[-1]))
        super().__init__(FieldKernel(_sample, _velocity, params, (grid,)),
                         tuple(metadata["trailing_edge"]), bounds)

    @classmethod
    def from_arrays(cls, x, y, t, u, v, *, p=None, vorticity=None, odor=None, cycle=None,
                    period=None, wavelength=None, trailing_edge=(0.0, 0.0),
                    metadata: dict | None = None) -> GriddedWake:
        """A wake from plain arrays (frames ``(nt, ny, nx)``), e.g. a user's own CFD results.

        ``cycle`` (the time the frames span before they repeat) defaults to ``nt`` times the
        frame spacing and ``period`` to ``cycle``; vorticity, if not given, is computed from
        ``u`` and ``v`` by central differences; ``wavelength`` defaults to the one measured
        from ``v`` along the line through the trailing edge.
        """
        x, y, t = (np.asarray(a, dtype=np.float64) for a in (x, y, t))

        def fail(message: str) -> NoReturn:
            raise WakeFileError(f"arrays: {message}")

        check_axes({"x": x, "y": y, "t": t}, fail)  # before the spacings are used
        fields = {"u": np.asarray(u), "v": np.asarray(v)}
        if vorticity is None and fields["u"].ndim == 3:
            vorticity = (np.gradient(fields["v"], x, axis=2) - np.gradient(fields["u"], y, axis=1))
        for name, value in (("p", p), ("vorticity", vorticity), ("odor", odor)):
            if value is not None:
                fields[name] = np.asarray(value)
        fields = {k: a.astype(np.float32) if a.dtype == np.float16 else a
                  for k, a in fields.items()}
        meta = dict(metadata or {})
        if t.ndim == 1 and t.size > 1:
            meta.setdefault("cycle", float(cycle if cycle is not None else
                                           t.size * float(t[1] - t[0])))
        meta.setdefault("period", float(period if period is not None else meta.get("cycle", 0)))
        meta.setdefault("trailing_edge", [float(trailing_edge[0]), float(trailing_edge[1])])
        if wavelength is None and "wavelength" not in meta:
            _check_grid(x, y, t, fields, {**meta, "wavelength": 1.0}, "arrays")
            wavelength = centreline_wavelength(x, y, fields["v"], meta["cycle"] / t.size,
                                               meta["period"], meta["trailing_edge"][1])
        if wavelength is not None:
            meta["wavelength"] = float(wavelength)
        return cls(x, y, t, fields, meta)

    @classmethod
    def load(cls, path: str | Path) -> GriddedWake:
        """Read a wake file, refusing anything corrupt or inconsistent with a one-line error."""
        path = Path(path)
        archive = open_arrays(path, MAX_FILE_BYTES, "wake", WakeFileError, {"int16": 4})
        with archive:
            try:
                keys = set(archive.files)
                missing = [k for k in ("format", "version", "x", "y", "t", "u", "v",
                                       "vorticity", "metadata") if k not in keys]
                if missing:
                    raise WakeFileError(f"wake file {path} lacks {', '.join(missing)}")
                if str(archive["format"]) != FORMAT:
                    raise WakeFileError(f"{path} is not a trailtrack wake file")
                version = int(archive["version"])
                if version != VERSION:
                    raise WakeFileError(f"wake file {path} has format version {version}; this "
                                        f"trailtrack reads version {VERSION}")
                metadata = parse_json(str(archive["metadata"]))
                fields = {k: _decode(archive, k, path) for k in FIELDS if k in keys}
                x, y, t = archive["x"], archive["y"], archive["t"]
            except (zipfile.BadZipFile, OSError, ValueError, TypeError, EOFError) as error:
                raise WakeFileError(f"wake file {path} is corrupt or truncated ({error})") \
                    from None
        return cls(x, y, t, fields, metadata, origin=str(path))

    def save(self, path: str | Path, precision: str = "float32") -> None:
        """Write the wake in format version 1, atomically.

        ``precision`` ``"int16"`` stores each field as 16-bit integers spanning its range
        (``value = offset + scale * q``, resolution range / 65535), a third of the compressed
        size of float32; ``"float32"`` stores the fields as they are.
        """
        if precision not in ("float32", "int16"):
            raise ParameterError(f"precision must be float32 or int16 (got {precision!r})")
        arrays: dict[str, np.ndarray] = {}
        for name, values in self.fields.items():
            if precision == "float32":
                arrays[name] = values.astype(np.float32)
                continue
            low, high = float(values.min()), float(values.max())
            scale = (high - low) / 65535 or 1.0
            arrays[name] = np.round((values - low) / scale - 32768).astype(np.int16)
            arrays[f"{name}_scale"] = np.float64(scale)
            arrays[f"{name}_offset"] = np.float64(low + 32768 * scale)
        metadata = {**self.metadata, "storage": precision}
        write_arrays(path, {"format": FORMAT, "version": VERSION, "x": self.x, "y": self.y,
                            "t": self.t, "metadata": json.dumps(metadata), **arrays},
                     compress=True)

    def cropped(self, box: tuple[float, float, float, float], stride: int = 1) -> GriddedWake:
        """The wake on the grid points inside ``box`` (xmin, xmax, ymin, ymax), every
        ``stride``-th point along x and y."""
        xmin, xmax, ymin, ymax = box
        tol = 1e-6 * (self.x[1] - self.x[0])  # points on the box's edges are inside
        ix = np.flatnonzero((self.x >= xmin - tol) & (self.x <= xmax + tol))[::stride]
        iy = np.flatnonzero((self.y >= ymin - tol) & (self.y <= ymax + tol))[::stride]
        if ix.size < 2 or iy.size < 2:
            raise ParameterError(f"the box {box} holds fewer than 2 x 2 grid points")
        fields = {k: a[:, iy][:, :, ix] for k, a in self.fields.items()}
        return GriddedWake(self.x[ix], self.y[iy], self.t, fields, dict(self.metadata))

    def refined(self, factor: int) -> GriddedWake:
        """The wake on a grid ``factor`` times finer along x and y, its fields the bilinear
        interpolant of these (so every sample of the velocity, pressure and vorticity is the
        same on either grid)."""
        if int(factor) != factor or factor < 1:
            raise ParameterError(f"refinement factor must be a positive whole number "
                                 f"(got {factor})")
        x = np.linspace(self.x[0], self.x[-1], (self.x.size - 1) * factor + 1)
        y = np.linspace(self.y[0], self.y[-1], (self.y.size - 1) * factor + 1)

        def along(a: np.ndarray, old: np.ndarray, new: np.ndarray, axis: int) -> np.ndarray:
            i = np.minimum(np.searchsorted(old, new, side="right") - 1, old.size - 2)
            w = (new - old[i]) / (old[i + 1] - old[i])
            shape = [1] * a.ndim
            shape[axis] = new.size
            w = w.reshape(shape)
            return np.take(a, i, axis=axis) * (1 - w) + np.take(a, i + 1, axis=axis) * w

        fields = {k: along(along(a, self.x, x, 2), self.y, y, 1).astype(a.dtype)
                  for k, a in self.fields.items()}
        return GriddedWake(x, y, self.t, fields, dict(self.metadata))

    @property
    def wavelength(self) -> float:
        return float(self.metadata["wavelength"])

    @property
    def period(self) -> float:
        return float(self.metadata["period"])

    @property
    def free_stream(self) -> float:
        """The stream speed U (toward -x) in which the wake was computed."""
        return float(self.metadata.get("U", 1.0))

    @property
    def cycle(self) -> float:
        """Time the frames span before they repeat."""
        return float(self.metadata["cycle"])

    @property
    def repeat_time(self) -> float:
        return self.cycle

    def parameters(self) -> dict[str, Any]:
        grid = {"nx": self.x.size, "ny": self.y.size, "nt": self.t.size,
                "dx": float(self.x[1] - self.x[0]), "dy": float(self.y[1] - self.y[0]),
                "dtype": str(self.fields["u"].dtype)}
        return {**self.metadata, "grid": grid}


def _decode(archive, name: str, path: Path) -> np.ndarray:
    """A stored field as float32, whether stored as floats or as scaled 16-bit integers."""
    values = archive[name]
    if values.dtype != np.int16:
        return values
    try:
        scale, offset = float(archive[f"{name}_scale"]), float(archive[f"{name}_offset"])
    except KeyError:
        raise WakeFileError(f"wake file {path}: int16 field {name!r} lacks {name}_scale or "
                            f"{name}_offset") from None
    decoded = np.empty(values.shape, np.float32)
    for k, frame in enumerate(values):  # a frame at a time: a field's float64 never whole
        decoded[k] = offset + scale * frame.astype(np.float64)
    return decoded


def check_frames(axes: dict[str, np.ndarray], fields: dict[str, np.ndarray],
                 known: tuple[str, ...], metadata: dict, required: tuple[str, ...],
                 fail: Callable[[str], NoReturn]) -> None:
    """The checks every gridded, time-periodic format shares (the 2D wake, the 3D volume):
    evenly spaced ``axes`` (``x``, ``y``[, ``z``], ``t``, in that order), fields among ``known``
    of shape ``(nt, [nz,] ny, nx)``, float32 or float64, finite and of one dtype, and the
    ``required`` metadata, with a cycle of ``nt`` frame spacings and a positive period and
    wavelength. ``fail(message)`` raises the format's own error."""
    if not isinstance(metadata, dict):
        fail(f"metadata must be a JSON object of named values (got {type(metadata).__name__})")
    check_axes(axes, fail)
    t = axes["t"]
    space = [k for k in axes if k != "t"][::-1]
    shape = (t.size, *(axes[k].size for k in space))
    layout = ", ".join(["nt", *(f"n{k}" for k in space)])
    for name, array in fields.items():
        if name not in known:
            fail(f"unknown field {name!r}; fields are {', '.join(known)}")
        if array.shape != shape:
            fail(f"field {name!r} has shape {array.shape}, expected ({layout}) = {shape}")
        if array.dtype not in (np.float32, np.float64):
            fail(f"field {name!r} must be float32 or float64 (got {array.dtype})")
        bad = int(np.count_nonzero(~np.isfinite(array)))
        if bad:
            fail(f"field {name!r} has {bad} NaN or infinite values")
    if len({a.dtype for a in fields.values()}) > 1:
        fail("all fields must share one dtype")
    missing = [k for k in required if k not in metadata]
    if missing:
        fail(f"metadata lacks {', '.join(missing)}")
    cycle = metadata["cycle"]
    spacing = float(t[1] - t[0])
    if not math.isfinite(t.size * spacing):
        fail(f"t holds {t.size} frames {spacing:g} apart: the cycle they span, nt times the "
             "spacing, must be a finite float (below 1.8e+308)")
    if not (isinstance(cycle, (int, float)) and abs(cycle - t.size * spacing) <= 1e-6 * cycle):
        fail(f"metadata cycle ({cycle}) must equal nt times the frame spacing "
             f"({t.size} x {spacing:g} = {t.size * spacing:g})")
    for key in ("period", "wavelength", *(["U"] if "U" in metadata else [])):
        value = metadata[key]
        if isinstance(value, bool) or not (isinstance(value, (int, float))
                                           and math.isfinite(value) and value > 0):
            fail(f"metadata {key} must be a positive number (got {value!r})")
    if metadata["period"] > cycle * (1 + 1e-6):
        fail(f"metadata period ({metadata['period']:g}) must be at most the stored cycle "
             f"({cycle:g}): the frames hold at least one period")
    extent = axes["x"][-1] - axes["x"][0]
    if metadata["wavelength"] > extent:
        fail(f"metadata wavelength ({metadata['wavelength']:g}) must be at most the grid's "
             f"streamwise extent ({extent:g}): a wake shows at least one wavelength")


def check_axes(axes: dict[str, np.ndarray], fail: Callable[[str], NoReturn]) -> None:
    """Each of ``axes`` a 1-D array of at least 2 finite, strictly increasing, evenly spaced
    values whose extent and spacing, and the spacing's inverse (the kernels locate a point by
    multiplying by it), are finite floats; ``fail(message)`` raises the format's own error."""
    for name, axis in axes.items():
        if axis.ndim != 1 or axis.size < 2:
            fail(f"{name} must be a 1-D array of at least 2 values (got shape {axis.shape})")
        if not np.all(np.isfinite(axis)):
            fail(f"{name} contains NaN or infinity")
        extent = float(axis[-1]) - float(axis[0])  # Python floats: inf, not a warning
        if not math.isfinite(extent):
            fail(f"{name} spans {axis[0]:g} to {axis[-1]:g}: its extent {name}[-1] - {name}[0] "
                 "must be a finite float (below 1.8e+308)")
        step = np.diff(axis)
        if not np.all(step > 0):
            fail(f"{name} must be strictly increasing")
        if not math.isfinite(1.0 / float(step.min())):
            fail(f"{name}'s spacing {step.min():g} is too fine for its inverse to be a float; "
                 f"spacings must be at least {1 / sys.float_info.max:.4g}")
        if np.ptp(step) > 1e-6 * abs(step.mean()) * max(1, axis.size):
            fail(f"{name} must be evenly spaced (steps range from {step.min():g} to "
                 f"{step.max():g})")


def _check_grid(x, y, t, fields, metadata, origin) -> None:
    """Refuse inconsistent grids, frames and metadata with a one-line message."""

    def fail(message: str) -> NoReturn:
        raise WakeFileError(f"{origin}: {message}")

    for name in ("u", "v", "vorticity"):
        if name not in fields:
            fail(f"the field {name!r} is missing")
    check_frames({"x": x, "y": y, "t": t}, fields, FIELDS, metadata, REQUIRED_METADATA, fail)
    edge = metadata["trailing_edge"]
    if not (isinstance(edge, (list, tuple)) and len(edge) == 2
            and all(isinstance(e, (int, float)) and math.isfinite(e) for e in edge)):
        fail(f"metadata trailing_edge must be [x, y] (got {edge!r})")
    if not (x[0] <= edge[0] <= x[-1] and y[0] <= edge[1] <= y[-1]):
        fail(f"the trailing edge {edge} lies outside the grid")


def centreline_wavelength(x: np.ndarray, y: np.ndarray, signal: np.ndarray, frame_dt: float,
                          period: float, y_line: float = 0.0, harmonic: int = 1,
                          x_range: tuple[float, float] | None = None) -> float:
    """Wavelength of a wake signal from its phase along a line ``y = y_line`` downstream.

    Takes the temporal Fourier component at ``harmonic`` times the shedding frequency
    ``1 / period`` at every x of the line and fits its unwrapped phase linearly in x where the
    component is strong; the wavelength is ``2 pi / |slope|``. For a street moving as a whole, a
    signal at the second harmonic (as speed and vorticity magnitude are on the centreline) has
    half the street's wavelength.
    """
    j = int(np.argmin(np.abs(y - y_line)))
    line = signal[:, j, :].astype(np.float64)
    times = np.arange(line.shape[0]) * frame_dt
    mode = np.exp(-2j * np.pi * harmonic * times / period) @ (line - line.mean(axis=0))
    amplitude = np.abs(mode)
    select = np.ones(x.size, dtype=bool)
    if x_range is not None:
        select &= (x >= x_range[0]) & (x <= x_range[1])
    select &= amplitude > 0.2 * amplitude[select].max()
    if select.sum() < 3:
        raise ParameterError("the signal is too weak along the centreline to measure a "
                             "wavelength; give it explicitly")
    phase = np.unwrap(np.angle(mode[select]))
    slope = np.polyfit(x[select], phase, 1)[0]
    return float(2.0 * np.pi / abs(slope))
