"""Kinematics of the pitching foil and its variants (flows.lbm.FoilMotion), without a lattice."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.flows.cfd import FoilMotion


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
