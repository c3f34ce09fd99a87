"""Kinematics of the pitching foil and its variants (flows.cfd.foil.FoilMotion) and the
simulations' shared options (flows.cfd.options.WakeOptions), without a lattice."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.flows.cfd import cylinder, foil
from trailtrack.flows.cfd.foil import FoilMotion
from trailtrack.flows.cfd.options import WakeOptions


def _states(motion: FoilMotion, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * motion.cycle / n
    return t, np.array([motion.state(float(s)) for s in t])


def test_pitch_amplitude_gives_the_trailing_edge_excursion():
    motion = FoilMotion(frequency=1.25, amplitude=0.2)
    _, s = _states(motion)
    edges = np.array([motion.trailing_edge(t) for t in np.linspace(0, 0.8, 2001)])
    assert np.ptp(edges[:, 1]) == pytest.approx(0.2, rel=1e-6)  # A = 1.5 L sin(alpha0)
    assert np.all(s[:, :4] == 0.0)  # the pivot stays at the origin
    # the rate is the derivative of the angle
    h = 1e-6
    for t in (0.1, 0.37, 0.71):
        slope = (motion.state(t + h)[4] - motion.state(t - h)[4]) / (2 * h)
        assert slope == pytest.approx(motion.state(t)[5], rel=1e-6)


def test_burst_and_coast_pitches_for_the_duty_cycle():
    motion = FoilMotion(frequency=1.25, duty=0.6, cycle_periods=5)
    assert motion.cycle == pytest.approx(4.0)
    t, s = _states(motion)
    moving = np.abs(s[:, 5]) > 0
    assert moving.mean() == pytest.approx(0.6, abs=1e-3)
    assert np.all(s[t >= 2.4, 4] == 0.0)  # coasting: held at alpha = 0
    # the angle is continuous where the burst ends (it ends after whole periods)
    assert np.max(np.abs(np.diff(s[:, 4]))) < 2 * motion.alpha0 * 2 * np.pi * 1.25 * 1e-3


def test_turning_course_is_consistent():
    motion = FoilMotion(frequency=1.25, turn=0.5, cycle_periods=8)
    t, s = _states(motion)
    # the pivot's velocity is the derivative of its position (the Fourier-Bessel series)
    dt = t[1] - t[0]
    for k in (0, 1):
        derivative = (np.roll(s[:, k], -1) - np.roll(s[:, k], 1)) / (2 * dt)
        np.testing.assert_allclose(derivative, s[:, k + 2], atol=1e-4)
    # it oscillates about the origin: zero mean position and velocity over a cycle
    np.testing.assert_allclose(s[:, :4].mean(axis=0), 0.0, atol=1e-12)
    # the source swims at U_s through the water: |v_pivot + U e_x| = U_s at every instant
    speed = np.hypot(s[:, 2] + 1.0, s[:, 3])
    np.testing.assert_allclose(speed, motion.source_speed, rtol=1e-12)
    # the foil points along its course, beta = turn sin(2 pi t / cycle), plus the pitch
    beta = 0.5 * np.sin(2 * np.pi * t / motion.cycle)
    course = np.arctan2(s[:, 3], s[:, 2] + 1.0)
    np.testing.assert_allclose(course, beta, atol=1e-12)
    assert np.max(np.abs(s[:, 4] - beta)) == pytest.approx(motion.alpha0, rel=1e-3)


@pytest.mark.parametrize("options", [
    {"amplitude": 1.6}, {"frequency": 0.0}, {"duty": 0.5, "cycle_periods": 5},
    {"duty": 1.2}, {"turn": -0.1}, {"cycle_periods": 2.5},
])
def test_bad_kinematics_are_refused(options):
    with pytest.raises(ParameterError):
        FoilMotion(**options)


def test_wake_options_share_their_defaults_and_each_body_has_its_own():
    assert cylinder.DEFAULT_OPTIONS == WakeOptions(reynolds=200.0, cells_per_length=20)
    assert foil.DEFAULT_OPTIONS == WakeOptions(reynolds=500.0, cells_per_length=50)
    shared = {k: v for k, v in dataclasses.asdict(cylinder.DEFAULT_OPTIONS).items()
              if k not in ("reynolds", "cells_per_length")}
    assert shared == {k: v for k, v in dataclasses.asdict(foil.DEFAULT_OPTIONS).items()
                      if k not in ("reynolds", "cells_per_length")}
    assert shared["box"] == (-24.0, 8.0, -8.0, 8.0) and shared["sponge"] == (1.0, 3.0, 1.5)
    options = WakeOptions(reynolds=400.0, cells_per_length=20, box=[-8, 3, -4, 4])
    assert options.box == (-8, 3, -4, 4)  # stored as a tuple: the options stay hashable
    assert options.odor_peclet == 1000.0
    assert dataclasses.replace(options, schmidt=2.0).odor_peclet == 800.0
    assert options.default_transient(15.0, 1.8) == pytest.approx(15.0 + 1.8 * 8)
    assert dataclasses.replace(options, transient=5.0).default_transient(15.0, 1.8) == 5.0


@pytest.mark.parametrize(("options", "message"), [
    ({"reynolds": 0.0}, "reynolds must be > 0"),
    ({"cells_per_length": 2.5}, "cells_per_length must be a whole number >= 1"),
    ({"mach": -0.1}, "mach must be > 0"),
    ({"schmidt": 0.0}, "schmidt must be > 0"),
    ({"sponge": (1.0, -3.0, 1.5)}, "sponge outflow must be >= 0"),
    ({"transient": 0.0}, "transient must be > 0"),
    ({"cycles": 0}, "cycles must be a whole number >= 1"),
    ({"box": (-8.0, 3.02, -4.0, 4.0)}, "the box's x length (11.02) must be a positive multiple"),
    ({"box": (-8.0, 3.0, 4.0, -4.0)}, "the box's y length (-8) must be a positive multiple"),
    ({"dtype": np.int16}, "dtype must be a floating type"),
])
def test_bad_wake_options_are_refused_in_one_line(options, message):
    with pytest.raises(ParameterError) as error:
        WakeOptions(**{"reynolds": 200.0, "cells_per_length": 20, **options})
    assert message in str(error.value) and "\n" not in str(error.value)


def test_the_catalogue_does_not_import_pylbm():
    # pylbm is an optional extra: the recipes hold their simulate functions without it
    code = ("import sys, trailtrack.flows, trailtrack.flows.catalogue as c; "
            "assert c.CATALOGUE['foil-re500-st0.25'].simulate is c.simulate_foil; "
            "print(sorted({'pylbm', 'sympy'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
