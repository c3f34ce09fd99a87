"""The three-dimensional lattice: a pylbm D3Q19 multiple-relaxation-time flow with sponge
layers, on one process, and the compiled helpers that work on its distributions (stored
``(nx + 2, ny + 2, nz + 2, 19)`` in C order, a halo of one cell).

The scheme relaxes Hermite moments: the density and momentum are conserved; the five
deviatoric second moments relax at the shear rate of ``nu = 1 / Re``; the trace of the second
moments at ``BULK_RATE`` and the six third-order and three fourth-order moments at
``GHOST_RATE``, both 1, which damps the acoustic and non-hydrodynamic modes and keeps the
scheme stable at the small viscosities of a coarse grid (the ghost rates do not enter the
Navier-Stokes limit; the bulk viscosity acts on compression only, which a flow at Mach 0.1
hardly has: Dellar 2001, Phys Rev E 64). With the 2D lattice's bulk rate (a bulk viscosity of
``10 nu``, :mod:`flows.cfd.lattice`) the fish at Re 2400, 16 cells per L, diverged 1.5 L
behind its tail within 2 L/U; with 1 it ran 8 L/U steadily (docs/notes/cfd.md). The
equilibrium is the second-order polynomial of the incompressible form (``q = rho u`` in place
of ``u``, no ``1 / rho``), the moments computed from it exactly with sympy. Pressure ``p =
(rho - 1) lambda^2 / 3``.

Like the 2D lattice it runs in the mirrored frame ``x_lattice = -x`` with the inflow on its
left: a velocity inflow and side walls moving at ``U`` (BFL bounce-back), a Neumann outflow,
and sponges inside them that relax the distributions toward the free stream
(:func:`flows.cfd.boundaries.sponge_layers`' profile, across y and z alike). The stored box
is the 2D ``options.box`` with z spanning what y spans.
"""

from __future__ import annotations

import functools
import math
import time

import numba as nb
import numpy as np

from trailtrack.flows.cfd.boundaries import _no_copy_classes
from trailtrack.flows.cfd.lattice import (
    _kept_builds,
    _native_build,
    _own_arguments,
    require_pylbm,
)
from trailtrack.flows.cfd.options import WakeOptions

__all__ = ["BULK_RATE", "GHOST_RATE", "Lattice3D", "feq19", "relax_cells",
           "smagorinsky_relax"]

GHOST_RATE = 1.0
"""The relaxation rate of the third- and fourth-order moments: each reaches its equilibrium
in one step (as a regularized scheme does)."""
BULK_RATE = 1.0
"""The relaxation rate of the trace of the second moments (the bulk viscosity's)."""

Q = 19


@nb.njit(cache=True)
def relax_cells(f, cells, rate, feq):
    """``f[c] += rate[n] (feq - f[c])`` at the listed cells ``c = cells[n]`` of the
    distributions flattened to ``(cells, 19)``."""
    for n in range(cells.size):
        c, r = cells[n], rate[n]
        for k in range(feq.size):
            f[c, k] += r * (feq[k] - f[c, k])


@nb.njit(cache=True, parallel=True)
def smagorinsky_relax(f, e, c, coef, s0, c2):
    """The Smagorinsky sub-grid viscosity (Hou et al. 1996) on the pre-collision distributions
    ``f`` (halo of one cell): each cell's shear relaxes at ``1 / tau`` with ``tau = (tau0 +
    sqrt(tau0^2 + 18 sqrt(2) C^2 Q / rho)) / 2``, ``Q`` the size of its non-equilibrium second
    moments (lattice units, velocities ``e``), ``tau0 = 1 / s0`` the scheme's; done here by
    damping the non-equilibrium part by ``eps``, which the collision at ``s0`` then completes
    (``(1 - s0)(1 - eps) = 1 - 1 / tau``). ``c2`` is ``C^2``."""
    nx, ny, nz, nq = f.shape
    tau0 = 1.0 / s0
    for i in nb.prange(1, nx - 1):
        feq = np.empty(nq)
        for j in range(1, ny - 1):
            for k in range(1, nz - 1):
                cell = f[i, j, k]
                rho = qx = qy = qz = 0.0
                for q in range(nq):
                    rho += cell[q]
                    qx += cell[q] * c[q, 0]
                    qy += cell[q] * c[q, 1]
                    qz += cell[q] * c[q, 2]
                feq19(coef, rho, qx, qy, qz, feq)
                pxx = pyy = pzz = pxy = pyz = pxz = 0.0
                for q in range(nq):
                    n = cell[q] - feq[q]
                    ex, ey, ez = e[q, 0], e[q, 1], e[q, 2]
                    pxx += ex * ex * n
                    pyy += ey * ey * n
                    pzz += ez * ez * n
                    pxy += ex * ey * n
                    pyz += ey * ez * n
                    pxz += ex * ez * n
                size = math.sqrt(pxx * pxx + pyy * pyy + pzz * pzz
                                 + 2.0 * (pxy * pxy + pyz * pyz + pxz * pxz))
                tau = 0.5 * (tau0 + math.sqrt(tau0 * tau0 + 18.0 * math.sqrt(2.0) * c2
                                              * size / rho))
                eps = 1.0 - (1.0 - 1.0 / tau) / (1.0 - s0)
                if eps > 0.0:
                    for q in range(nq):
                        cell[q] -= eps * (cell[q] - feq[q])


@nb.njit(cache=True)
def feq19(coef, rho, qx, qy, qz, out):
    """The D3Q19 equilibrium, a polynomial in ``rho, qx, qy, qz, qx^2, qy^2, qz^2, qx qy,
    qy qz, qx qz`` with the coefficients ``coef`` (10, 19)."""
    for k in range(out.size):
        out[k] = (coef[0, k] * rho + coef[1, k] * qx + coef[2, k] * qy + coef[3, k] * qz
                  + coef[4, k] * qx * qx + coef[5, k] * qy * qy + coef[6, k] * qz * qz
                  + coef[7, k] * qx * qy + coef[8, k] * qy * qz + coef[9, k] * qx * qz)


@functools.cache
def _symbols():
    _, sp = require_pylbm()
    return (*sp.symbols("X, Y, Z"), *sp.symbols("rho, qx, qy, qz"),
            sp.symbols("lambda", constants=True))


def _velocities() -> np.ndarray:
    """pylbm's D3Q19 velocities (19, 3), in its order."""
    pylbm, _ = require_pylbm()
    stencil = pylbm.Stencil({"dim": 3, "schemes": [{"velocities": list(range(Q))}]})
    return np.asarray(stencil.get_all_velocities(), dtype=np.int64)


def _weights(e: np.ndarray) -> np.ndarray:
    """The D3Q19 weights: 1/3 at rest, 1/18 along the axes, 1/36 along the face diagonals."""
    return np.select([(e**2).sum(1) == 0, (e**2).sum(1) == 1], [1 / 3, 1 / 18], 1 / 36)


def scheme(nu: float, la: float, dx: float) -> tuple[dict, dict[str, float]]:
    """pylbm's D3Q19 scheme for the viscosity ``nu`` (lattice velocity ``la``, cell ``dx``)
    and its relaxation rates."""
    _, sp = require_pylbm()
    X, Y, Z, RHO, QX, QY, QZ, LA = _symbols()
    cs2 = LA**2 / 3
    polynomials = [1, X, Y, Z,
                   X**2 + Y**2 + Z**2, 2 * X**2 - Y**2 - Z**2, Y**2 - Z**2, X * Y, Y * Z, X * Z,
                   (X**2 - cs2) * Y, (X**2 - cs2) * Z, (Y**2 - cs2) * X, (Y**2 - cs2) * Z,
                   (Z**2 - cs2) * X, (Z**2 - cs2) * Y,
                   (X**2 - cs2) * (Y**2 - cs2), (X**2 - cs2) * (Z**2 - cs2),
                   (Y**2 - cs2) * (Z**2 - cs2)]
    e = _velocities()
    w = _weights(e)
    equilibrium = []
    for poly in polynomials:
        total = 0
        for (ex, ey, ez), wk in zip(e.tolist(), w, strict=True):
            cq = (ex * QX + ey * QY + ez * QZ) * LA
            feq = sp.Rational(wk).limit_denominator(36) * (
                RHO + 3 * cq / LA**2 + sp.Rational(9, 2) * cq**2 / LA**4
                - sp.Rational(3, 2) * (QX**2 + QY**2 + QZ**2) / LA**2)
            total += sp.sympify(poly).subs({X: ex * LA, Y: ey * LA, Z: ez * LA}) * feq
        equilibrium.append(sp.expand(total))
    sigma = 3.0 * nu / (la * dx)
    rates = {"shear": 1.0 / (0.5 + sigma), "bulk": BULK_RATE, "ghost": GHOST_RATE}
    relaxation = ([0.0] * 4 + [rates["bulk"]] + [rates["shear"]] * 5
                  + [rates["ghost"]] * 9)
    return {"velocities": list(range(Q)), "conserved_moments": [RHO, QX, QY, QZ],
            "polynomials": polynomials, "equilibrium": equilibrium,
            "relaxation_parameters": relaxation}, rates


class Lattice3D:
    """A pylbm D3Q19 simulation of the flow in the mirrored frame, with sponge layers (see the
    module's docstring). ``options.box`` is the stored region ``(xmin, xmax, ymin, ymax)``
    (reference frame), z spanning ``[ymin, ymax]``; ``options.sponge`` the sponges'
    thickness ``(inflow, outflow, sides)``. After each step the ``hooks`` run on the lattice.
    """

    def __init__(self, options: WakeOptions, smagorinsky: float = 0.0):
        pylbm, _ = require_pylbm()
        _, _, _, RHO, QX, QY, QZ, LA = _symbols()
        n = options.cells_per_length
        self.dx = dx = 1.0 / n
        self.la = np.sqrt(3.0) / options.mach
        self.dt = dx / self.la
        self.mach, self.reynolds = options.mach, options.reynolds
        self.nu = 1.0 / options.reynolds
        self.box = options.box
        self.pad = tuple(round(p * n) * dx for p in options.sponge)
        xmin, xmax, ymin, ymax = self.box
        p_in, p_out, p_side = self.pad
        lx = [-xmax - p_in, -xmin + p_out]
        ly = [ymin - p_side, ymax + p_side]
        config_scheme, self.rates = scheme(self.nu, self.la, dx)
        bounce, _ = _no_copy_classes(pylbm)

        def free(f, m, x, y, z):
            m[RHO], m[QX], m[QY], m[QZ] = 1.0, 1.0, 0.0, 0.0

        config = {
            "box": {"x": lx, "y": ly, "z": ly, "label": [0, 1, 3, 3, 3, 3]},
            "space_step": dx,
            "scheme_velocity": LA,
            "schemes": [config_scheme],
            "init": {RHO: 1.0, QX: 1.0, QY: 0.0, QZ: 0.0},
            "parameters": {LA: self.la},
            "boundary_conditions": {
                0: {"method": {0: bounce}, "value": free},
                1: {"method": {0: pylbm.bc.NeumannX}},
                3: {"method": {0: bounce}, "value": free},
            },
            "generator": "cython",
        }
        t0 = time.perf_counter()
        with _native_build(), _own_arguments(), _kept_builds():
            self.sim = pylbm.Simulation(config)
        self.build_s = time.perf_counter() - t0
        dom = self.sim.domain
        self.xl, self.yl, self.zl = (np.asarray(a, dtype=np.float64) for a in (dom.x, dom.y, dom.z))
        e = np.asarray(self.sim.scheme.stencil.get_all_velocities(), dtype=np.float64)
        self.c = e * self.la
        """The velocities (19, 3), lattice frame, in units of U."""
        self.feq_coef = self._coefficients()
        self.feq_free = np.empty(Q)
        feq19(self.feq_coef, 1.0, 1.0, 0.0, 0.0, self.feq_free)
        self.hooks: list = []
        self.smagorinsky = float(smagorinsky)
        self._e = np.round(e).astype(np.float64)
        self._sponges(options.sponge_rate)
        self.window = (np.flatnonzero((self.xl >= -xmax - 1e-9) & (self.xl <= -xmin + 1e-9)),
                       np.flatnonzero((self.yl >= ymin - 1e-9) & (self.yl <= ymax + 1e-9)),
                       np.flatnonzero((self.zl >= ymin - 1e-9) & (self.zl <= ymax + 1e-9)))
        """The stored box's cells (interior indices along x, y, z; x mirrored)."""

    def _coefficients(self) -> np.ndarray:
        """The equilibrium's polynomial coefficients (:func:`feq19`), from the scheme's own
        moment matrix, checked on random states."""
        _, sp = require_pylbm()
        _, _, _, RHO, QX, QY, QZ, LA = _symbols()
        inv_m = np.array(self.sim.scheme.invM.subs(LA, self.la), dtype=np.float64)
        moments = sp.lambdify((RHO, QX, QY, QZ), sp.Matrix(self.sim.scheme.EQ).subs(LA, self.la),
                              "numpy")

        def feq(*state):
            return inv_m @ np.asarray(moments(*state), dtype=np.float64).ravel()

        coef = np.empty((10, Q))
        coef[0] = feq(1.0, 0.0, 0.0, 0.0)
        for a in range(3):
            unit = np.eye(3)[a]
            plus, minus = feq(0.0, *unit), feq(0.0, *-unit)
            coef[1 + a] = (plus - minus) / 2
            coef[4 + a] = (plus + minus) / 2
        for slot, (a, b) in zip((7, 8, 9), ((0, 1), (1, 2), (0, 2)), strict=True):
            both = np.eye(3)[a] + np.eye(3)[b]
            coef[slot] = feq(0.0, *both) - coef[1 + a] - coef[1 + b] - coef[4 + a] - coef[4 + b]
        rng = np.random.default_rng(0)
        out = np.empty(Q)
        for state in rng.normal(0.5, 0.3, size=(4, 4)):
            feq19(coef, *state, out)
            if not np.allclose(out, feq(*state), rtol=1e-10, atol=1e-12):
                raise RuntimeError("the D3Q19 equilibrium is not quadratic in (rho, q)")
        return coef

    def _sponges(self, sponge_rate: float) -> None:
        """The sponge's cells (flat indices into the distributions with halo) and rates:
        ``sponge_rate dt depth^2``, ``depth`` rising from 0 at the stored box to 1 at the
        lattice's edge."""
        xmin, xmax, ymin, ymax = self.box
        p_in, p_out, p_side = self.pad
        dx = self.dx
        depth_x = np.maximum.reduce([np.zeros_like(self.xl), (-xmax - self.xl) / max(p_in, dx),
                                     (self.xl + xmin) / max(p_out, dx)])

        def across(a):
            return np.maximum.reduce([np.zeros_like(a), (ymin - a) / max(p_side, dx),
                                      (a - ymax) / max(p_side, dx)])

        depth = np.maximum(np.maximum(depth_x[:, None, None], across(self.yl)[None, :, None]),
                           across(self.zl)[None, None, :])
        rate = sponge_rate * self.dt * np.clip(depth, 0.0, 1.0) ** 2
        ii, jj, kk = np.nonzero(rate > 0)
        shape = self.populations().shape[:3]
        self.sponge_cells = np.ravel_multi_index((ii + 1, jj + 1, kk + 1), shape).astype(np.int64)
        self.sponge_rate = rate[ii, jj, kk].astype(np.float64)

    @property
    def t(self) -> float:
        return float(self.sim.t)

    @property
    def steps(self) -> int:
        return int(self.sim.nt)

    @property
    def cells(self) -> int:
        return int(self.xl.size * self.yl.size * self.zl.size)

    def populations(self) -> np.ndarray:
        return self.sim.container.F.array  # buffers swap every step: fetch it again

    def step(self) -> None:
        self.sim.one_time_step()
        f = self.populations()
        relax_cells(f.reshape(-1, Q), self.sponge_cells, self.sponge_rate, self.feq_free)
        if self.smagorinsky:
            smagorinsky_relax(f, self._e, self.c, self.feq_coef, self.rates["shear"],
                              self.smagorinsky**2)
        for hook in self.hooks:
            hook(self)

    def velocity(self, i: int, j: int, k: int) -> np.ndarray:
        """The velocity ``(u, v, w)`` (reference frame) at the interior cell ``(i, j, k)``."""
        f = self.populations()[i + 1, j + 1, k + 1]
        q = f @ self.c
        return np.array([-q[0], q[1], q[2]]) / f.sum()

    def fields(self, stride: int = 1) -> dict[str, np.ndarray]:
        """``u, v, w`` and ``p`` on the stored box, reference frame, arrays ``(nz, ny, nx)``
        with x increasing, every ``stride``-th cell."""
        ix, iy, iz = self.window
        f = self.populations()[ix[0] + 1:ix[-1] + 2, iy[0] + 1:iy[-1] + 2, iz[0] + 1:iz[-1] + 2]
        rho = f.sum(axis=-1)
        q = f @ self.c
        out = {"u": -q[..., 0] / rho, "v": q[..., 1] / rho, "w": q[..., 2] / rho,
               "p": (rho - 1.0) * self.la**2 / 3.0}
        # (x mirrored, y, z) -> (z, y, x increasing)
        return {k: np.ascontiguousarray(a[::-1].transpose(2, 1, 0)[::stride, ::stride, ::stride])
                for k, a in out.items()}

    def grid(self, stride: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stored box's cell centres (reference frame, increasing), every ``stride``-th."""
        ix, iy, iz = self.window
        return (-self.xl[ix][::-1][::stride].copy(), self.yl[iy][::stride].copy(),
                self.zl[iz][::stride].copy())

    def metadata(self) -> dict:
        return {
            "solver": "pylbm",
            "solver_version": require_pylbm()[0].__version__,
            "flow_scheme": f"D3Q19 MRT (Hermite moments; the trace at {BULK_RATE:g}, third and "
                           f"fourth order at {GHOST_RATE:g})",
            "cells_per_length": round(1.0 / self.dx), "dx": self.dx, "dt": self.dt,
            "lattice_velocity": self.la, "mach": self.mach, "nu": self.nu,
            "lattice_cells": [self.xl.size, self.yl.size, self.zl.size],
            "relaxation_rates": self.rates,
            "smagorinsky_constant": self.smagorinsky,
            "sponge": {"thickness_in_out_side": list(self.pad),
                       "max_rate_per_step": float(self.sponge_rate.max(initial=0.0))},
            "build_time_s": self.build_s,
            "pressure": "(rho - 1) lambda^2 / 3 minus its upstream mean (p_reference)",
        }
