"""Three-dimensional signal fields for the 3D agent (docs/science.md section 3): an interface, the
traveling wave in a box, and a gridded, time-periodic volume with its file format.

A volume field is the 3D sibling of :class:`flows.base.Field` (both are
:class:`flows.base.SignalField`): it is backed by a compiled scalar function
``sample(params, data, x, y, z, t, q) -> (g, dg/dx, dg/dy, dg/dz)`` that the Python method
:meth:`VolumeField.sample` and the 3D evaluator (:mod:`dynamics.evaluation3d`) both
call, so they cannot disagree about the physics.

Volume file format (version 1): a compressed numpy ``.npz`` archive, like the 2D wake files
(:mod:`flows.gridded`), holding

===============  =========================  ================================================
key              shape, type                meaning
===============  =========================  ================================================
``format``       str                        ``"trailtrack-volume"``
``version``      int                        1
``x, y, z``      (nx,), (ny,), (nz,) f8     grid coordinates, increasing, evenly spaced
``t``            (nt,) float64              frame times, evenly spaced by ``cycle / nt``
``speed``,       (nt, nz, ny, nx) float32   one or more scalar fields, each named by the
``pressure``,    or float64                 quantity it is (:data:`flows.base.QUANTITIES`);
``vorticity``,                              all share one dtype (``vorticity`` signed;
``odor``,                                   ``vorticity-magnitude`` its size, stored as
``vorticity-magnitude``                     such: a volume derives nothing)
``metadata``     str (JSON)                 at least ``period``, ``cycle``, ``wavelength``
                                            and ``source`` (``[x, y, z]``, inside the grid)
===============  =========================  ================================================

The frames cover one whole cycle; the frame after the last is the first again.
:class:`GriddedVolume` interpolates trilinearly in space and linearly in time, and its gradients
are the exact derivatives of that interpolant. A sensor that reaches past the grid reads the edge
values (held constant outward); an agent whose centre leaves the grid has left the domain.

The 3D CFD wake is the undulating fish's (:mod:`flows.cfd.fish3d`, catalogued as
``fish3d-re2400-st0.42``, which :func:`flows.named.open_volume` opens by name);
:meth:`GriddedVolume.extruded` builds a volume from a 2D wake by a Gaussian envelope across z,
a constructed field for demonstrating the 3D agent, not a 3D wake.
"""

from __future__ import annotations

import functools
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from trailtrack.core.archives import open_arrays, write_arrays
from trailtrack.core.records import parse_json
from trailtrack.core.validation import ParameterError, finite, finite_array, positive
from trailtrack.flows.base import EMPTY_DATA, PARALLEL_POINTS, QUANTITIES, SignalField
from trailtrack.flows.gridded import (
    MAX_FILE_BYTES,
    GriddedWake,
    check_frames,
    locate_axis,
    locate_time,
)

FORMAT = "trailtrack-volume"
VERSION = 1
REQUIRED_METADATA = ("period", "cycle", "wavelength", "source")

VOLUME_FIELDS = ("wave3d", "extruded-default")
"""Volume fields by name (besides volume files): the analytic wave and the field extruded from
the shipped 2D wake (:func:`flows.named.open_volume`)."""
EXTRUDED_Z = np.linspace(-4.0, 4.0, 33)
"""The z grid of ``extruded-default`` (0.25 L apart). A node sits on the plane z = 0, so the
envelope's peak is sampled exactly; the interpolant has a kink there rather than a flat top, so
an agent on the plane still reads a vertical gradient (an even number of nodes would instead give
it a dead zone one cell wide, and change the success rates: a choice of the construction, not
physics)."""
EXTRUDED_WIDTH = 1.0
"""The Gaussian width across z of ``extruded-default``, in L."""


class VolumeFileError(ParameterError):
    """A volume file is unreadable, incomplete or inconsistent."""


@dataclass(frozen=True)
class VolumeBounds:
    """An axis-aligned box ``[xmin, xmax] x [ymin, ymax] x [zmin, zmax]`` (the domain)."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    zmin: float
    zmax: float

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax"):
            finite(f"bounds.{name}", getattr(self, name))
        if not (self.xmin < self.xmax and self.ymin < self.ymax and self.zmin < self.zmax):
            raise ParameterError(f"bounds must satisfy min < max along x, y and z "
                                 f"(got {self.as_tuple()})")

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax, self.zmin, self.zmax)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points (N x 3) inside the box."""
        low = np.array([self.xmin, self.ymin, self.zmin])
        high = np.array([self.xmax, self.ymax, self.zmax])
        return np.all((points >= low) & (points <= high), axis=1)


class VolumeSample(NamedTuple):
    """A quantity at N points: ``value`` (N,) and spatial ``gradient`` (N, 3)."""

    value: np.ndarray
    gradient: np.ndarray


class VolumeKernel(NamedTuple):
    """What compiled code needs to evaluate a volume field: ``sample(params, data, x, y, z, t,
    q) -> (g, gx, gy, gz)``, numba-compiled with ``inline="always"``, and its ``params``
    (float64 array) and ``data`` (tuple of arrays), passed back unchanged."""

    sample: Any
    params: np.ndarray
    data: tuple


class VolumeField(SignalField[VolumeKernel, VolumeBounds]):
    """A 3D signal field: values and spatial gradients of its quantities, sampled in batches.

    Subclasses set ``quantities``, pass their compiled kernel, source ``(x, y, z)`` and domain
    to ``__init__`` (the domain defaults to the reference CFD box around the source, with
    ``[-8, 8]`` across z too), and give their wavelength, period and parameters.
    """

    name: str = "volume"

    @staticmethod
    def _domain_around(source: tuple[float, ...]) -> VolumeBounds:
        return default_bounds_3d(source)

    def sample(self, quantity: str, points: np.ndarray, t: float | np.ndarray) -> VolumeSample:
        """Value and spatial gradient of ``quantity`` at ``points`` (N x 3) and time(s) ``t``."""
        q = self.quantity_id(quantity)
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ParameterError(f"points must be an N x 3 array of (x, y, z) "
                                 f"(got shape {points.shape})")
        points = finite_array("points", points)
        times = np.asarray(t, dtype=np.float64)
        if times.ndim == 0:
            times = np.full(points.shape[0], float(times))
        elif times.shape != (points.shape[0],):
            raise ParameterError(f"t must be a scalar or one time per point, shape "
                                 f"({points.shape[0]},) (got shape {times.shape})")
        times = finite_array("t", times)
        k = self.kernel
        sample_points = volume_sampler(k.sample, points.shape[0] >= PARALLEL_POINTS)
        x, y, z = (np.ascontiguousarray(points[:, axis]) for axis in range(3))
        value, gradient = sample_points(k.params, k.data, x, y, z, times, q)
        return VolumeSample(value, gradient)


@functools.cache
def volume_sampler(sample, parallel: bool = True):
    """The batched sampler of one volume field's compiled ``sample``, on all cores or on one
    (:mod:`flows.volume_kernels` bound to it, cached on disk; see
    :func:`flows.base.point_samplers`)."""
    from trailtrack.core.compiled import bound_module

    kernels = bound_module("trailtrack.flows.volume_kernels", sample=sample)
    return kernels.sample_points if parallel else kernels.sample_points_serial


def default_bounds_3d(source: tuple[float, float, float]) -> VolumeBounds:
    """The reference CFD domain ``[-24, 8] x [-8, 8]`` (docs/science.md section 1) with ``[-8, 8]``
    across z, placed at ``source``."""
    sx, sy, sz = source
    return VolumeBounds(sx - 24.0, sx + 8.0, sy - 8.0, sy + 8.0, sz - 8.0, sz + 8.0)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _wave_sample(params, data, x, y, z, t, q):
    amplitude, k, phase_speed = params[0], params[1], params[2]
    phase = k * (x + phase_speed * t)
    return amplitude * math.cos(phase), -amplitude * k * math.sin(phase), 0.0, 0.0


class TravelingWave3D(VolumeField):
    """``g = A cos(2 pi (x + lambda f t) / lambda)``, uniform in y and z, moving toward -x.

    The 3D twin of :class:`flows.traveling_wave.TravelingWave`: every quantity name maps to the
    same signal, the virtual source sits at ``source`` and the domain is the reference box.
    """

    name = "traveling-wave-3d"
    quantities = QUANTITIES

    def __init__(self, amplitude: float = 1.0, wavelength: float = 1.0, frequency: float = 1.0,
                 source: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 bounds: VolumeBounds | None = None) -> None:
        self.amplitude = positive("amplitude A", amplitude)
        self._wavelength = positive("wavelength lambda", wavelength)
        self.frequency = positive("frequency f", frequency)
        # amplitude, wavenumber 2 pi / lambda, phase speed lambda f
        params = np.array([self.amplitude, 2.0 * math.pi / self._wavelength,
                           self._wavelength * self.frequency])
        super().__init__(VolumeKernel(_wave_sample, params, EMPTY_DATA), source, bounds)

    @property
    def wavelength(self) -> float:
        return self._wavelength

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def parameters(self) -> dict[str, Any]:
        return {"amplitude": self.amplitude, "wavelength": self._wavelength,
                "frequency": self.frequency}


@nb.njit(cache=True, error_model="numpy")
def _trilinear(grid, k, m, j, i, f, wx, wy, wz):
    """Value and derivatives (per cell) of the trilinear interpolant of field ``f`` in frame
    ``k`` of ``grid``, stored ``(nz, ny, nx, nt, fields)``; ``m, j, i`` index z, y, x."""
    c000, c001 = grid[m, j, i, k, f], grid[m, j, i + 1, k, f]
    c010, c011 = grid[m, j + 1, i, k, f], grid[m, j + 1, i + 1, k, f]
    c100, c101 = grid[m + 1, j, i, k, f], grid[m + 1, j, i + 1, k, f]
    c110, c111 = grid[m + 1, j + 1, i, k, f], grid[m + 1, j + 1, i + 1, k, f]
    d00, d01, d10, d11 = c001 - c000, c011 - c010, c101 - c100, c111 - c110  # along x
    a00, a01 = c000 + wx * d00, c010 + wx * d01
    a10, a11 = c100 + wx * d10, c110 + wx * d11
    low, high = a00 + wy * (a01 - a00), a10 + wy * (a11 - a10)  # the two z faces
    low_x, high_x = d00 + wy * (d01 - d00), d10 + wy * (d11 - d10)
    low_y, high_y = a01 - a00, a11 - a10
    return (low + wz * (high - low), low_x + wz * (high_x - low_x),
            low_y + wz * (high_y - low_y), high - low)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _volume_sample(params, data, x, y, z, t, q):
    # params = (x0, 1/dx, nx, y0, 1/dy, ny, z0, 1/dz, nz, t0, nt/cycle, nt, slot of each
    # quantity in QUANTITIES order or -1); data = (grid,), grid (nz, ny, nx, nt, fields)
    grid = data[0]
    i, wx, sx = locate_axis(x, params[0], params[1], int(params[2]))
    j, wy, sy = locate_axis(y, params[3], params[4], int(params[5]))
    m, wz, sz = locate_axis(z, params[6], params[7], int(params[8]))
    k, k1, wt = locate_time(t, params[9], params[10], int(params[11]))
    f = int(params[12 + q])
    a, ax, ay, az = _trilinear(grid, k, m, j, i, f, wx, wy, wz)
    b, bx, by, bz = _trilinear(grid, k1, m, j, i, f, wx, wy, wz)
    return (a + wt * (b - a), sx * (ax + wt * (bx - ax)), sy * (ay + wt * (by - ay)),
            sz * (az + wt * (bz - az)))


class GriddedVolume(VolumeField):
    """A time-periodic field stored on a regular 3D grid and a cycle of evenly spaced frames
    (see the module doc for the format and the interpolation)."""

    name = "gridded-volume"

    def __init__(self, x: np.ndarray, y: np.ndarray, z: np.ndarray, t: np.ndarray,
                 fields: dict[str, np.ndarray], metadata: dict[str, Any],
                 origin: str = "arrays") -> None:
        x, y, z, t = (np.asarray(a, dtype=np.float64) for a in (x, y, z, t))
        _check_volume(x, y, z, t, fields, metadata, origin)
        self.x, self.y, self.z, self.t = x, y, z, t
        self.metadata = metadata
        self.name = str(metadata.get("name", GriddedVolume.name))
        self.quantities = tuple(q for q in QUANTITIES if q in fields)
        # One array (nz, ny, nx, nt, fields), a grid point's cycle contiguous, as in 2D;
        # ``fields`` keeps (nt, nz, ny, nx) views into it.
        dtype = next(iter(fields.values())).dtype
        grid = np.empty((z.size, y.size, x.size, t.size, len(self.quantities)), dtype=dtype)
        for slot, name in enumerate(self.quantities):
            grid[..., slot] = np.moveaxis(fields[name], 0, -1)
        self.fields = {name: np.moveaxis(grid[..., slot], -1, 0)
                       for slot, name in enumerate(self.quantities)}
        slots = [self.quantities.index(q) if q in self.quantities else -1 for q in QUANTITIES]
        params = np.array([x[0], 1.0 / (x[1] - x[0]), x.size, y[0], 1.0 / (y[1] - y[0]), y.size,
                           z[0], 1.0 / (z[1] - z[0]), z.size, t[0], t.size / metadata["cycle"],
                           t.size, *slots], dtype=np.float64)
        bounds = VolumeBounds(float(x[0]), float(x[-1]), float(y[0]), float(y[-1]),
                              float(z[0]), float(z[-1]))
        super().__init__(VolumeKernel(_volume_sample, params, (grid,)),
                         tuple(metadata["source"]), bounds)

    @classmethod
    def from_field(cls, field: VolumeField, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                   t: np.ndarray, quantities: tuple[str, ...] | None = None,
                   cycle: float | None = None, dtype: type = np.float64) -> GriddedVolume:
        """``field`` sampled at the nodes of the grid ``x, y, z`` and the frames ``t`` (all its
        quantities, or ``quantities``). ``cycle``, the time the frames span before they repeat,
        defaults to ``nt`` times the frame spacing."""
        x, y, z, t = (np.asarray(a, dtype=np.float64) for a in (x, y, z, t))
        quantities = tuple(quantities or field.quantities)
        for q in quantities:
            field.quantity_id(q)
        Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
        nodes = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
        fields = {q: np.stack([field.sample(q, nodes, time).value.reshape(X.shape)
                               for time in t]).astype(dtype) for q in quantities}
        metadata = {
            "name": f"{field.name}-gridded", "period": field.period,
            "cycle": float(cycle if cycle is not None else t.size * (t[1] - t[0])),
            "wavelength": field.wavelength, "source": list(field.source),
            "sampled_from": field.describe(),
        }
        return cls(x, y, z, t, fields, metadata)

    @classmethod
    def extruded(cls, wake: GriddedWake, z: np.ndarray, width: float,
                 quantity: str = "speed") -> GriddedVolume:
        """A constructed 3D field from a 2D wake: ``g(x, y, z, t) = g2(x, y, t) exp(-z^2 /
        (2 width^2))`` for one ``quantity``, on the wake's grid and frames across ``z``.

        For demonstrating the 3D agent only: this is not a 3D wake (the fish's is,
        :mod:`flows.cfd.fish3d`). ``g2`` is taken at the wake's nodes, so between them the
        field is the trilinear interpolant of those values (for speed and vorticity magnitude
        this differs slightly from the 2D field, which takes the magnitude of interpolated
        components). The source
        sits at z = 0, the plane of the 2D wake.
        """
        width = positive("extrusion width", width)
        wake.quantity_id(quantity)
        z = np.asarray(z, dtype=np.float64)
        Y, X = np.meshgrid(wake.y, wake.x, indexing="ij")
        nodes = np.column_stack([X.ravel(), Y.ravel()])
        plane = np.stack([wake.sample(quantity, nodes, time).value.reshape(X.shape)
                          for time in wake.t])
        envelope = np.exp(-0.5 * (z / width) ** 2)
        dtype = wake.fields["u"].dtype
        values = (plane[:, None] * envelope[None, :, None, None]).astype(dtype)
        metadata = {
            "name": f"{wake.name}-extruded", "period": wake.period, "cycle": wake.cycle,
            "wavelength": wake.wavelength, "source": [*wake.source, 0.0],
            "construction": {"kind": "extruded 2D wake with a Gaussian envelope across z",
                             "wake": wake.name, "quantity": quantity, "width": width,
                             "note": "constructed for demonstration; not a 3D wake"},
        }
        return cls(wake.x, wake.y, z, wake.t, {quantity: values}, metadata)

    @classmethod
    def load(cls, path: str | Path) -> GriddedVolume:
        """Read a volume file, refusing anything corrupt or inconsistent with a one-line error."""
        path = Path(path)
        archive = open_arrays(path, MAX_FILE_BYTES, "volume", VolumeFileError)
        with archive:
            try:
                keys = set(archive.files)
                missing = [k for k in ("format", "version", "x", "y", "z", "t", "metadata")
                           if k not in keys]
                if missing:
                    raise VolumeFileError(f"volume file {path} lacks {', '.join(missing)}")
                if str(archive["format"]) != FORMAT:
                    raise VolumeFileError(f"{path} is not a trailtrack volume file")
                version = int(archive["version"])
                if version != VERSION:
                    raise VolumeFileError(f"volume file {path} has format version {version}; "
                                          f"this trailtrack reads version {VERSION}")
                metadata = parse_json(str(archive["metadata"]))
                unknown = keys - {"format", "version", "x", "y", "z", "t", "metadata",
                                  *QUANTITIES}
                if unknown:
                    raise VolumeFileError(f"volume file {path} holds unknown arrays "
                                          f"{', '.join(sorted(unknown))}; fields are named by "
                                          f"quantity: {', '.join(QUANTITIES)}")
                fields = {q: archive[q] for q in QUANTITIES if q in keys}
                x, y, z, t = archive["x"], archive["y"], archive["z"], archive["t"]
            except (zipfile.BadZipFile, OSError, ValueError, TypeError, EOFError) as error:
                raise VolumeFileError(f"volume file {path} is corrupt or truncated ({error})") \
                    from None
        return cls(x, y, z, t, fields, metadata, origin=str(path))

    def save(self, path: str | Path) -> None:
        """Write the volume in format version 1, atomically; fields keep their dtype, so
        :meth:`load` gives back exactly this field."""
        write_arrays(path, {"format": FORMAT, "version": VERSION, "x": self.x, "y": self.y,
                            "z": self.z, "t": self.t, "metadata": json.dumps(self.metadata),
                            **self.fields}, compress=True)

    @property
    def wavelength(self) -> float:
        return float(self.metadata["wavelength"])

    @property
    def period(self) -> float:
        return float(self.metadata["period"])

    @property
    def cycle(self) -> float:
        """Time the frames span before they repeat."""
        return float(self.metadata["cycle"])

    def parameters(self) -> dict[str, Any]:
        grid = {"nx": self.x.size, "ny": self.y.size, "nz": self.z.size, "nt": self.t.size,
                "dx": float(self.x[1] - self.x[0]), "dy": float(self.y[1] - self.y[0]),
                "dz": float(self.z[1] - self.z[0]),
                "dtype": str(next(iter(self.fields.values())).dtype)}
        return {**self.metadata, "grid": grid}


def _check_volume(x, y, z, t, fields, metadata, origin) -> None:
    """Refuse inconsistent grids, fields and metadata with a one-line message."""

    def fail(message: str):
        raise VolumeFileError(f"{origin}: {message}")

    if not fields:
        fail(f"there is no field; name at least one by its quantity: {', '.join(QUANTITIES)}")
    check_frames({"x": x, "y": y, "z": z, "t": t}, fields, QUANTITIES, metadata,
                 REQUIRED_METADATA, fail)
    source = metadata["source"]
    if not (isinstance(source, (list, tuple)) and len(source) == 3
            and all(isinstance(s, (int, float)) and math.isfinite(s) for s in source)):
        fail(f"metadata source must be [x, y, z] (got {source!r})")
    if not all(a[0] <= s <= a[-1] for a, s in zip((x, y, z), source, strict=True)):
        fail(f"the source {source} lies outside the grid")
