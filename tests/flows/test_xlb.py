"""The second solver (flows/cfd/xlb_lattice.py) against what must hold: the momentum balance of
its lattice (the penalized foil's force is the momentum its blend gives the fluid) and a coarse
cylinder that sheds and drags as pylbm's does on the same cells."""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest

if importlib.util.find_spec("xlb") is None or importlib.util.find_spec("pylbm") is None:
    pytest.skip("needs XLB and pylbm (the xlb extra)", allow_module_level=True)

from trailtrack.flows.cfd.cylinder import simulate_cylinder
from trailtrack.flows.cfd.foil import FoilMotion, _PenalizedFoil
from trailtrack.flows.cfd.forces import ForceRecorder
from trailtrack.flows.cfd.options import WakeOptions
from trailtrack.flows.cfd.xlb_lattice import XlbLattice

COARSE = WakeOptions(reynolds=200.0, cells_per_length=10, box=(-8.0, 3.0, -5.0, 5.0), mach=0.1,
                     transient=30.0, frames_per_period=4)


def test_xlbs_penalized_foil_feels_the_momentum_its_blend_gives_the_fluid():
    options = WakeOptions(reynolds=500.0, cells_per_length=20, box=(-4.0, 2.0, -2.0, 2.0),
                          mach=0.1, sponge=(0.5, 1.0, 0.5), solver="xlb")
    lat = XlbLattice(options, solid=lambda x, y: np.zeros(x.shape, bool),
                     init=lambda x, y: (np.ones(x.shape), np.ones(x.shape), np.zeros(x.shape)))
    body = _PenalizedFoil(lat, FoilMotion(frequency=1.25, amplitude=0.2), 0.12, 0.0)
    lat.hooks.append(body)
    body(lat)
    recorder = ForceRecorder(lat, body.force_box)
    lat.hooks.append(recorder)
    given = body.momentum_given.copy()
    for _ in range(30 * recorder.every):
        lat.step()
    series = recorder.series(lat)
    impulse_on_body = series[:, 1:].sum(axis=0) * recorder.every * lat.dt
    blend = body.momentum_given - given  # given to the fluid, lattice frame
    # the collision conserves momentum to single-precision rounding
    np.testing.assert_allclose(impulse_on_body, -blend, rtol=1e-4,
                               atol=1e-4 * np.abs(blend).max())
    assert np.abs(blend).max() > 1e-3  # a real exchange, not two zeros


def test_xlb_and_pylbm_shed_alike_from_a_coarse_cylinder():
    """Re 200, 10 cells per diameter, the same box, Mach number and start: the Strouhal
    numbers within 10 % and the mean drags within 20 % (measured: 0.194 and 0.207, 1.71 and
    1.52; XLB's staircase cylinder is coarser than pylbm's interpolated circle at 10 cells)."""
    xlb = simulate_cylinder(replace(COARSE, solver="xlb"), progress=False)
    pylbm = simulate_cylinder(COARSE, progress=False)
    assert xlb.metadata["solver"] == "xlb" and xlb.odor is None
    assert "odor_source" not in xlb.metadata
    fx, fp = xlb.metadata["forces"], pylbm.metadata["forces"]
    assert fx["strouhal_lift"] == pytest.approx(xlb.metadata["strouhal"], rel=0.01)
    assert fx["strouhal_lift"] == pytest.approx(fp["strouhal_lift"], rel=0.10)
    assert fx["drag_coefficient_mean"] == pytest.approx(fp["drag_coefficient_mean"], rel=0.20)
    assert abs(fx["lift_coefficient_mean"]) < 0.05 * fx["lift_coefficient_amplitude"]
    # the same cells: the frames lie on the same grid
    np.testing.assert_array_equal(xlb.x, pylbm.x)
    np.testing.assert_array_equal(xlb.y, pylbm.y)
