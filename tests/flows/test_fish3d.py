"""The 3D fish's wake generator (flows/cfd/fish3d.py, flows/cfd/lattice3d.py): its kinematics,
its penalized body against the geometry it stands for, the D3Q19 lattice's equilibrium against
the textbook's and its viscosity against an exact decaying flow, and the catalogue's handling
of a 3D recipe. The wake itself is validated in docs/validation.md (a run of half an hour)."""

from __future__ import annotations

import importlib.util
import math
from dataclasses import replace

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.flows.cfd.fish3d import (
    DEFAULT_OPTIONS,
    HEAD,
    CarangiformMotion,
    FishBody,
    _blend_fish,
    _street_wavelength,
    _thickness,
)
from trailtrack.flows.cfd.options import WakeOptions

needs_pylbm = pytest.mark.skipif(importlib.util.find_spec("pylbm") is None,
                                 reason="needs pylbm (the cfd extra)")

LA = math.sqrt(3.0) / 0.1  # the lattice velocity at Mach 0.1


def _d3q19() -> np.ndarray:
    """The D3Q19 velocities, written out independently of pylbm's order."""
    e = [(0, 0, 0)]
    e += [tuple(int(a == i) * s for a in range(3)) for i in range(3) for s in (1, -1)]
    e += [(a, b, 0) for a in (1, -1) for b in (1, -1)]
    e += [(a, 0, b) for a in (1, -1) for b in (1, -1)]
    e += [(0, a, b) for a in (1, -1) for b in (1, -1)]
    return np.array(e, dtype=np.float64)


def _textbook_coefficients(e: np.ndarray) -> np.ndarray:
    """``w (rho + 3 c.q / la^2 + 4.5 (c.q)^2 / la^4 - 1.5 q^2 / la^2)`` as the polynomial
    coefficients of ``fish3d._blend_fish``'s equilibrium (``c = la e``)."""
    w = np.select([(e**2).sum(1) == 0, (e**2).sum(1) == 1], [1 / 3, 1 / 18], 1 / 36)
    ex, ey, ez = (e[:, a] / LA for a in range(3))
    return np.array([w, 3 * w * ex, 3 * w * ey, 3 * w * ez,
                     w * (4.5 * ex**2 - 1.5 / LA**2), w * (4.5 * ey**2 - 1.5 / LA**2),
                     w * (4.5 * ez**2 - 1.5 / LA**2), 9 * w * ex * ey, 9 * w * ey * ez,
                     9 * w * ex * ez])


def test_the_tail_beats_at_the_studys_strouhal_number_and_the_wave_runs_to_the_tail():
    motion = CarangiformMotion()
    assert motion.strouhal == pytest.approx(0.42)
    s = np.linspace(0.0, 1.0, 201)
    times = np.linspace(0.0, motion.period, 400, endpoint=False)
    y = np.array([motion.centreline(s, t)[0] for t in times])
    # the tail's peak-to-peak excursion is the amplitude; the snout moves 5x less
    assert np.ptp(y[:, -1]) == pytest.approx(motion.amplitude, rel=1e-3)
    assert np.ptp(y[:, 0]) == pytest.approx(motion.amplitude * 0.02 / 0.1, rel=1e-3)
    # the lateral velocity is the time derivative of the position
    t, h = 0.123, 1e-6
    v = motion.centreline(s, t)[1]
    fd = (motion.centreline(s, t + h)[0] - motion.centreline(s, t - h)[0]) / (2 * h)
    np.testing.assert_allclose(v, fd, atol=1e-6)
    # a crest moves toward the tail at wavelength x frequency
    c0, c1, c2 = motion.coefficients()
    envelope = c0 + c1 * s + c2 * s * s
    crest = [s[np.argmax(motion.centreline(s, t)[0] / envelope)] for t in (0.0, 0.05)]
    assert (crest[1] - crest[0]) / 0.05 == pytest.approx(motion.wavelength * motion.frequency,
                                                         rel=0.05)


def test_kinematics_out_of_range_are_refused_in_one_line():
    with pytest.raises(ParameterError, match="frequency must be positive"):
        CarangiformMotion(frequency=0.0)
    with pytest.raises(ParameterError, match="three coefficients"):
        CarangiformMotion(envelope=(0.0, 0.0, 0.0))


def _blend_on_grid(motion: CarangiformMotion, body: FishBody, dx: float, t: float,
                   stream: float = 0.0):
    """The body penalized once on a grid of cell size ``dx`` (mirrored x), on distributions
    at the equilibrium of a uniform ``stream`` (lattice frame, along x): the solid volume and
    the velocity the cells are left with."""
    xl = np.arange(-HEAD - 0.2, 1.0 - HEAD + 0.2, dx) + dx / 2
    yl = np.arange(-0.4, 0.4, dx) + dx / 2
    zl = np.arange(-0.3, 0.3, dx) + dx / 2
    e = _d3q19()
    coef = _textbook_coefficients(e)
    f = np.empty((xl.size + 2, yl.size + 2, zl.size + 2, 19))
    f[...] = coef[0] + stream * coef[1] + stream**2 * coef[4]  # rho = 1, u = (stream, 0, 0)
    params = np.array([*motion.coefficients(), 2 * math.pi / motion.wavelength,
                       2 * math.pi * motion.frequency])
    shape = np.array([body.width, body.height, body.trunk, body.fin_start, body.fin_span,
                      0.5 * dx])
    volume, *_ = _blend_fish(f, xl, yl, zl, 0, xl.size, 0, yl.size, 0, zl.size, t, coef,
                             e * LA, dx, params, shape)
    inner = f[1:-1, 1:-1, 1:-1]
    velocity = (inner @ (e * LA)) / inner.sum(-1)[..., None]
    return volume * dx**3, xl, yl, zl, velocity


def test_the_penalized_body_fills_the_volume_of_its_elliptical_sections():
    body = FishBody(fin_span=0.0, fin_start=1.0)  # the trunk alone: sections pi b h
    s = np.linspace(0.0, 1.0, 20001)
    t = np.array([_thickness(x) for x in s / body.trunk])
    exact = np.trapezoid(math.pi * body.width * body.height * t**2, s)
    motion = CarangiformMotion()
    for cells in (32, 64):
        volume, *_ = _blend_on_grid(motion, body, 1.0 / cells, 0.0)
        assert volume == pytest.approx(exact, rel=0.06 if cells == 32 else 0.02), cells


def test_cells_inside_the_body_move_with_it():
    motion, body, dx = CarangiformMotion(), FishBody(), 1.0 / 48
    t = 0.2
    _, xl, yl, zl, velocity = _blend_on_grid(motion, body, dx, t)
    i = int(np.argmin(np.abs(xl - (0.3 - HEAD))))  # 0.3 L behind the snout, x mirrored
    s = HEAD + xl[i]
    yc, vy = motion.centreline(np.array([s]), t)
    j, k = int(np.argmin(np.abs(yl - yc[0]))), int(np.argmin(np.abs(zl)))
    assert velocity[i, j, k, 1] == pytest.approx(vy[0], abs=1e-12)
    assert velocity[i, j, k, 0] == pytest.approx(0.0, abs=1e-12)
    assert np.abs(velocity[i, -1, k]).max() < 1e-12  # the water away from it is untouched


def test_the_streets_wavelength_is_read_from_a_wave_travelling_downstream():
    x = np.linspace(-12.0, 1.5, 109)
    y = np.linspace(-2.5, 2.5, 41)
    period, nt = 0.48, 20
    t = np.arange(nt) * period / nt
    for wavelength in (0.45, 0.8):
        # v travels toward -x at wavelength / period, decaying downstream
        v = (np.exp(0.1 * x) * np.sin(2 * np.pi * (x / wavelength + t[:, None] / period)))
        frames = np.repeat(v[:, None, :], y.size, axis=1)
        measured = _street_wavelength(x, y, frames, period, period / nt)
        assert measured == pytest.approx(wavelength, rel=0.01)
    # an oscillation in phase everywhere (a sloshing box, no street) has none
    standing = np.repeat(np.sin(2 * np.pi * t / period)[:, None, None] * np.ones(x.size),
                         y.size, axis=1)
    assert math.isnan(_street_wavelength(x, y, standing, period, period / nt))


def test_the_fin_thinner_than_a_cell_turns_the_water_across_it_but_not_along_it():
    motion, body, dx = CarangiformMotion(), FishBody(), 1.0 / 16
    t = 0.1
    _, xl, yl, zl, velocity = _blend_on_grid(motion, body, dx, t, stream=1.0)
    i = int(np.argmin(np.abs(xl - (0.95 - HEAD))))  # in the fin, 0.05 L before the tail tip
    _, vy = motion.centreline(np.array([HEAD + xl[i]]), t)
    k = int(np.argmin(np.abs(zl)))
    moved = np.flatnonzero(np.abs(velocity[i, :, k, 1]) > 1e-9)
    assert moved.size  # the cells beside the fin's plane took some of its lateral velocity
    for j in moved:
        # toward the fin's lateral velocity, never past it; the stream along it untouched
        assert 0.0 < velocity[i, j, k, 1] / vy[0] <= 1.0 + 1e-12
        assert velocity[i, j, k, 0] == pytest.approx(1.0, abs=1e-12)
        assert velocity[i, j, k, 2] == pytest.approx(0.0, abs=1e-12)
    # the trunk, two cells wide and more, holds the water still along it too
    i = int(np.argmin(np.abs(xl - (0.3 - HEAD))))
    j = int(np.argmin(np.abs(yl - motion.centreline(np.array([HEAD + xl[i]]), t)[0][0])))
    assert velocity[i, j, k, 0] == pytest.approx(0.0, abs=1e-12)


LATTICE_OPTIONS = WakeOptions(reynolds=40.0, cells_per_length=16, box=(-4.0, 0.0, -0.5, 0.5),
                              mach=0.1, sponge=(0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def lattice():
    """One small D3Q19 lattice for the file (pylbm's build of it takes seconds)."""
    from trailtrack.flows.cfd.lattice3d import Lattice3D

    return Lattice3D(LATTICE_OPTIONS)


@needs_pylbm
def test_the_d3q19_equilibrium_is_the_textbooks(lattice):
    from trailtrack.flows.cfd.lattice3d import feq19

    lat = lattice
    ours, theirs = np.empty(19), np.empty(19)
    e = np.round(lat.c / lat.la).astype(int)
    order = [next(n for n, row in enumerate(_d3q19()) if tuple(row) == tuple(v)) for v in e]
    book = _textbook_coefficients(_d3q19())[:, order]
    for state in np.random.default_rng(1).normal(0.3, 0.2, size=(5, 4)):
        feq19(lat.feq_coef, *state, ours)
        feq19(book, *state, theirs)
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-14)


@needs_pylbm
def test_a_streamwise_shear_mode_decays_at_the_viscous_rate(lattice):
    """``u = U + A sin(2 pi y) cos(pi z)`` between walls moving at ``U`` solves the
    Navier-Stokes equations exactly (no x-dependence: no advection, no pressure; no net flux
    to adjust) and decays as ``exp(-5 pi^2 nu t)``; the inflow's unperturbed water reaches the
    middle of the box only after the times measured. Measured: 3.1 % faster at 16 cells per
    L, 2.3 % at 32, 2.8 % at 16 and half the Mach number."""
    from trailtrack.flows.cfd.lattice3d import feq19

    lat = lattice
    f = lat.populations()
    amplitude = 0.05
    mode = np.sin(2 * np.pi * lat.yl)[:, None] * np.cos(np.pi * lat.zl)[None, :]
    cell = np.empty(19)
    for j in range(lat.yl.size):
        for k in range(lat.zl.size):
            feq19(lat.feq_coef, 1.0, 1.0 + amplitude * mode[j, k], 0.0, 0.0, cell)
            f[1:-1, j + 1, k + 1] = cell
    mid = int(np.argmin(np.abs(lat.xl - 2.0)))

    def amplitude_now() -> float:
        u = -lat.fields()["u"]  # the lattice frame's streamwise velocity, (z, y, x)
        column = u[:, :, u.shape[2] - 1 - mid] - 1.0
        return float((column * mode.T).sum() / (mode**2).sum())

    times, amplitudes = [], []
    for _ in range(round(1.2 / lat.dt)):
        lat.step()
        if lat.steps % 20 == 0:
            times.append(lat.t)
            amplitudes.append(amplitude_now())
    times, amplitudes = np.array(times), np.array(amplitudes)
    keep = times > lat.t - 1.0
    rate = -np.polyfit(times[keep], np.log(amplitudes[keep]), 1)[0]
    assert rate == pytest.approx(5 * np.pi**2 / LATTICE_OPTIONS.reynolds, rel=0.05)


def test_the_catalogue_keeps_the_3d_wake_apart_from_the_2d_ones(tmp_path, monkeypatch):
    from trailtrack.flows.catalogue import (
        CATALOGUE,
        WakeNotGeneratedError,
        open_volume_wake,
        open_wake,
    )
    from trailtrack.flows.gridded import WakeFileError

    monkeypatch.setenv("TRAILTRACK_CACHE", str(tmp_path))
    recipe = CATALOGUE["fish3d-re2400-st0.42"]
    assert recipe.dimensions == 3 and recipe.options == DEFAULT_OPTIONS
    assert recipe.command() == "trailtrack wake generate fish3d-re2400-st0.42"
    with pytest.raises(WakeFileError, match=r"3D wake .* evaluate3d --field fish3d"):
        open_wake("fish3d-re2400-st0.42")
    with pytest.raises(WakeNotGeneratedError, match="trailtrack wake generate fish3d"):
        open_volume_wake("fish3d-re2400-st0.42", generate=False)
    with pytest.raises(WakeFileError, match="is a 2D wake"):
        open_volume_wake("cylinder-re200", generate=False)
    with pytest.raises(ParameterError, match="runs on one process"):
        recipe.generate(processes=2)
    from click.testing import CliRunner

    from trailtrack.cli import main

    refused = CliRunner().invoke(main, ["wake", "validate", "fish3d-re2400-st0.42"])
    assert refused.exit_code == 2 and "is a 3D wake" in refused.output
    recipe_info = CliRunner().invoke(main, ["wake", "info", "fish3d-re2400-st0.42", "--json"])
    assert recipe_info.exit_code == 0 and '"generated": false' in recipe_info.output
    with pytest.raises(ParameterError, match="pylbm only"):
        from trailtrack.flows.cfd.fish3d import simulate_fish3d

        simulate_fish3d(replace(DEFAULT_OPTIONS, solver="xlb"))


def test_the_subgrid_viscosity_relaxes_the_shear_as_hou_et_al_give_it():
    """A cell with a shear stress out of equilibrium: the Smagorinsky hook damps its
    non-equilibrium part by ``eps`` so that the collision at ``s0`` ends at ``1 / tau``, ``tau
    = (tau0 + sqrt(tau0^2 + 18 sqrt(2) C^2 Q / rho)) / 2``; a cell at equilibrium is left as it
    is."""
    from trailtrack.flows.cfd.lattice3d import smagorinsky_relax

    e = _d3q19()
    coef = _textbook_coefficients(e)
    f = np.empty((3, 3, 3, 19))
    f[...] = coef[0] + 0.3 * coef[1] + 0.09 * coef[4]  # rho = 1, q = (0.3, 0, 0): equilibrium
    shear = 1e-3 * e[:, 0] * e[:, 1] * np.where((e**2).sum(1) == 2, 1.0, 0.0)  # a pure xy part
    f[1, 1, 1] += shear
    before = f.copy()
    s0, c = 1.99, 0.17
    smagorinsky_relax(f, e, e * LA, coef, s0, c**2)
    np.testing.assert_array_equal(f[0], before[0])  # the halo untouched
    q = np.sqrt(2.0) * abs((shear * e[:, 0] * e[:, 1]).sum())  # the xy and yx entries
    rho = before[1, 1, 1].sum()
    tau = 0.5 * (1 / s0 + np.sqrt(1 / s0**2 + 18 * np.sqrt(2) * c**2 * q / rho))
    eps = 1 - (1 - 1 / tau) / (1 - s0)
    np.testing.assert_allclose(f[1, 1, 1] - before[1, 1, 1], -eps * shear, rtol=1e-9,
                               atol=1e-15)
    assert eps > 0
