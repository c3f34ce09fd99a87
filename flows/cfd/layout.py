"""What the run, the forces and the frames read of a lattice, whichever solver steps it: the
cells in the mirrored frame, the stored window, and the macroscopic fields of the D2Q9
populations (:class:`LatticeLayout`).

Two solvers step a lattice: pylbm (:class:`flows.cfd.lattice.Lattice`) and XLB
(:class:`flows.cfd.xlb_lattice.XlbLattice`). Both run in the mirrored frame, ``x_lattice =
-x``, with the inflow on the left, in the same units: lengths in ``L``, velocities in ``U``,
the lattice velocity ``lambda = dx / dt = sqrt(3) U / Mach``, and their populations are read as
an array ``(nx + 2 halo, ny + 2 halo, q)`` whose first nine components are the flow's, in the
solver's own velocity order (:attr:`LatticeLayout.cx`, :attr:`LatticeLayout.cy`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from trailtrack.flows.cfd.options import WakeOptions

__all__ = ["LatticeLayout", "vorticity"]


@nb.njit(cache=True)
def _probe(f, i, j, cy):
    rho = 0.0
    qy = 0.0
    for k in range(cy.size):
        rho += f[i, j, k]
        qy += f[i, j, k] * cy[k]
    return qy / rho


def vorticity(u: np.ndarray, v: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Signed vorticity ``dv/dx - du/dy`` by central differences (one-sided at the edges)."""
    return np.gradient(v, x, axis=-1) - np.gradient(u, y, axis=-2)


class LatticeLayout(ABC):
    """The cells of a lattice and the stored window, with the fields read from its
    populations. A solver's lattice sets the scales (:meth:`_scale`), its cells
    (:meth:`_lay_out`) and implements :meth:`step`, :meth:`populations`, :attr:`steps` and
    :meth:`metadata`; after each step the ``hooks`` run on it.

    ``comm`` is the MPI communicator the lattice is split over (``COMM_SELF`` where it is not);
    the whole lattice's values (probe, window, sums) are agreed over it, and the frames are
    gathered to the first process (:attr:`root`).
    """

    comm: Any
    root: bool
    halo: int
    xl: np.ndarray
    yl: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    solid: np.ndarray
    scalar: slice | None = None
    """The populations that carry the odor (None: the lattice has no scalar)."""

    def _scale(self, options: WakeOptions) -> None:
        """The scales: cell size, lattice velocity and step, viscosity and diffusivity, the
        stored box and the padding around it (``options.sponge``, rounded to whole cells)."""
        cells_per_length = options.cells_per_length
        self.dx = dx = 1.0 / cells_per_length
        self.la = math.sqrt(3.0) / options.mach  # sound speed la / sqrt(3) = U / mach
        self.dt = dx / self.la
        self.reynolds, self.mach, self.peclet = options.reynolds, options.mach, options.odor_peclet
        self.nu = 1.0 / self.reynolds
        self.kappa = 1.0 / self.peclet
        self.box = options.box
        self.pad = tuple(round(p * cells_per_length) * dx for p in options.sponge)
        self.hooks: list[Callable[[LatticeLayout], None]] = []
        self.sponge_i = np.zeros(0, np.int64)
        self.sponge_j = np.zeros(0, np.int64)

    def lattice_extent(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The lattice's ``x`` and ``y`` extent in the mirrored frame: the stored box and its
        padding (the inflow at ``x_lattice = -xmax - pad_in``)."""
        xmin, xmax, ymin, ymax = self.box
        p_in, p_out, p_side = self.pad
        return (-xmax - p_in, -xmin + p_out), (ymin - p_side, ymax + p_side)

    def _lay_out(self) -> None:
        """The whole lattice's cells and the stored window (from :attr:`xl`, :attr:`yl`, this
        process's cell centres in the mirrored frame)."""
        xmin, xmax, ymin, ymax = self.box
        self.lattice_xl = np.unique(np.concatenate(self.comm.allgather(self.xl)))
        self.lattice_yl = np.unique(np.concatenate(self.comm.allgather(self.yl)))
        inside_x = (self.xl >= -xmax - 1e-9) & (self.xl <= -xmin + 1e-9)
        inside_y = (self.yl >= ymin - 1e-9) & (self.yl <= ymax + 1e-9)
        self.ix = np.flatnonzero(inside_x)
        self.iy = np.flatnonzero(inside_y)
        # the stored window's coordinates (reference frame, x increasing) over all processes
        self._window = (-self.xl[self.ix][::-1], self.yl[self.iy])
        self.window_x = np.unique(np.concatenate(self.comm.allgather(self._window[0])))
        self.window_y = np.unique(np.concatenate(self.comm.allgather(self._window[1])))

    # --- what a solver implements -------------------------------------------------------------

    @abstractmethod
    def step(self) -> None:
        """One lattice step, then the hooks."""

    @abstractmethod
    def populations(self) -> np.ndarray:
        """This process's populations, ``(nx + 2 halo, ny + 2 halo, q)`` (a view: valid until
        the next step)."""

    @property
    @abstractmethod
    def steps(self) -> int:
        """The lattice steps taken."""

    @abstractmethod
    def metadata(self) -> dict:
        """The lattice's parameters, as the frames' metadata records them."""

    # --- shared -------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.steps * self.dt

    def total(self, value: float) -> float:
        """The sum of ``value`` over the processes (``value`` itself on one)."""
        return self.comm.allreduce(value) if self.comm.size > 1 else value

    def largest(self, value: float) -> float:
        """The largest of ``value`` over the processes (``value`` itself on one)."""
        return max(self.comm.allgather(value)) if self.comm.size > 1 else value

    def cell(self, x: float, y: float) -> tuple[int, int] | None:
        """Array indices (with halo) of the lattice cell nearest the reference-frame point
        ``(x, y)``, or None where another process holds it."""
        xc = self.lattice_xl[np.argmin(np.abs(self.lattice_xl + x))]
        yc = self.lattice_yl[np.argmin(np.abs(self.lattice_yl - y))]
        i, j = np.flatnonzero(self.xl == xc), np.flatnonzero(self.yl == yc)
        if not (i.size and j.size):
            return None
        return int(i[0]) + self.halo, int(j[0]) + self.halo

    def probe_v(self, cell: tuple[int, int] | None) -> float:
        """Transverse velocity (the reference frame) at the array cell ``cell`` that
        :meth:`cell` found, from the process that holds it."""
        value = 0.0 if cell is None else float(_probe(self.populations(), *cell, self.cy))
        return self.total(value)

    def fields(self, stride: int = 1) -> dict[str, np.ndarray] | None:
        """Macroscopic fields on the stored window, reference frame, arrays (ny, nx), x
        increasing, every ``stride``-th cell, the vorticity from the whole window; on
        :attr:`root` (None on the other processes, which send it their blocks). ``odor`` only
        where the lattice carries a scalar."""
        out = self._gathered(self._block_fields() if self.ix.size and self.iy.size else {})
        if out is None:
            return None
        out["vorticity"] = vorticity(out["u"], out["v"], self.window_x, self.window_y)
        return {k: np.ascontiguousarray(a[::stride, ::stride]) for k, a in out.items()}

    def _block_fields(self) -> dict[str, np.ndarray]:
        """u, v, p (and odor) on this process's part of the stored window (reference frame)."""
        h = self.halo
        sub = self.populations()[h + self.ix[0]:h + self.ix[-1] + 1,
                                 h + self.iy[0]:h + self.iy[-1] + 1]
        flow = sub[..., :9]
        rho = flow.sum(axis=-1)
        qx = flow @ self.cx
        qy = flow @ self.cy
        solid = self.solid[self.ix[0]:self.ix[-1] + 1, self.iy[0]:self.iy[-1] + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            ux = np.where(solid, 0.0, qx / rho)
            uy = np.where(solid, 0.0, qy / rho)
        p = (rho - 1.0) * self.la**2 / 3.0
        # mirror back: x = -x_l (flip the x axis), u = -u_l; arrays (ny, nx)
        out = {"u": -ux[::-1].T, "v": uy[::-1].T, "p": p[::-1].T}
        if self.scalar is not None:
            out["odor"] = sub[..., self.scalar].sum(axis=-1)[::-1].T
        return out

    def _gathered(self, block: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """The stored window's arrays assembled on :attr:`root` from every process's block
        (None elsewhere)."""
        if self.comm.size == 1:
            return block
        blocks = self.comm.gather((self._window, block), root=0)
        if not self.root:
            return None
        whole = {}
        for (x, y), arrays in blocks:
            if not arrays:
                continue
            i = np.searchsorted(self.window_x, x[0])
            j = np.searchsorted(self.window_y, y[0])
            for name, a in arrays.items():
                if name not in whole:
                    whole[name] = np.empty((self.window_y.size, self.window_x.size), a.dtype)
                whole[name][j:j + a.shape[0], i:i + a.shape[1]] = a
        return whole

    def grid(self, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
        return self.window_x[::stride].copy(), self.window_y[::stride].copy()

    def stored_solid(self, stride: int = 1) -> np.ndarray | None:
        """The solid cells of the stored window, on :attr:`root` (None elsewhere)."""
        block = {}
        if self.ix.size and self.iy.size:
            s = self.solid[self.ix[0]:self.ix[-1] + 1, self.iy[0]:self.iy[-1] + 1]
            block = {"solid": s[::-1].T}
        whole = self._gathered(block)
        return None if whole is None else np.ascontiguousarray(
            whole["solid"][::stride, ::stride])

    def scales(self) -> dict[str, Any]:
        """The scales and the lattice's extent, as every solver's metadata records them."""
        return {
            "cells_per_length": round(1.0 / self.dx),
            "dx": self.dx,
            "dt": self.dt,
            "lattice_velocity": self.la,
            "mach": self.mach,
            "nu": self.nu,
            "lattice_box_mirrored": [float(self.lattice_xl[0] - self.dx / 2),
                                     float(self.lattice_xl[-1] + self.dx / 2),
                                     float(self.lattice_yl[0] - self.dx / 2),
                                     float(self.lattice_yl[-1] + self.dx / 2)],
            "lattice_cells": [int(self.lattice_xl.size), int(self.lattice_yl.size)],
        }
