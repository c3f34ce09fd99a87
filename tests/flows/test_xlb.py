"""The second solver (flows/cfd/xlb_lattice.py) against what must hold: the momentum balance of
its lattice (the same force in any control volume around the body) and a coarse cylinder that
sheds and drags as pylbm's does on the same cells."""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest

if importlib.util.find_spec("xlb") is None or importlib.util.find_spec("pylbm") is None:
    pytest.skip("needs XLB and pylbm (the xlb extra)", allow_module_level=True)

from trailtrack.flows.cfd.cylinder import _xlb_lattice, simulate_cylinder
from trailtrack.flows.cfd.forces import ForceRecorder
from trailtrack.flows.cfd.options import WakeOptions

COARSE = WakeOptions(reynolds=200.0, cells_per_length=10, box=(-8.0, 3.0, -5.0, 5.0), mach=0.1,
                     transient=30.0, frames_per_period=4)


def test_xlbs_cylinder_feels_the_same_force_in_any_control_volume_around_it():
    options = WakeOptions(reynolds=100.0, cells_per_length=10, box=(-4.0, 2.0, -2.0, 2.0),
                          mach=0.1, sponge=(0.5, 1.0, 0.5), solver="xlb")
    lat = _xlb_lattice(options, kick=0.0)
    tight = ForceRecorder(lat, (-0.2, 1.2, -0.7, 0.7))
    wide = ForceRecorder(lat, (-3.0, 1.8, -1.8, 1.8))
    lat.hooks += [tight, wide]
    for _ in range(40 * tight.every):
        lat.step()
    a, b = tight.series(lat), wide.series(lat)
    assert a.shape == (40, 3)
    # the start from the potential flow: a drag that settles, no lift without circulation
    assert a[-1, 1] > 0.0 and np.abs(a[:, 2]).max() < 1e-3 * np.abs(a[:, 1]).max()
    # the collision conserves momentum and the body's bounce-back is the only source: the
    # same force in both boxes, to single-precision rounding
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-3 * np.abs(a[:, 1:]).max())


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
