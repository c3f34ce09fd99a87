"""The 3D agent: an exact step with the rates held, level agents that are the 2D agents, the
stability of a trailing sensor carried over to 3D, and isotropic random starts."""

from __future__ import annotations

import numpy as np
import pytest

from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.evaluation3d import (
    PATH_TRIALS,
    Trials3D,
    evaluate_3d,
    random_starts_3d,
    turn_constants,
    turn_move,
)
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.dynamics.rules import LEFT_DOMAIN, SUCCESS
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.volume import TravelingWave3D, VolumeBounds
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor


@pytest.mark.parametrize("pitch_sign", [-1.0, 0.0, 1.0])
@pytest.mark.parametrize("yaw_sign", [-1.0, 0.0, 1.0])
def test_a_step_with_the_rates_held_is_exact(pitch_sign, yaw_sign):
    omega, speed, dt = 3.0, 0.25, 0.05
    theta, psi = 0.7, -2.2
    cos_half, sin_half, chords = turn_constants(omega, speed, dt)
    x, y, z, ct, st, cp, sp = turn_move(0.1, -0.2, 0.3, np.cos(theta), np.sin(theta),
                                        np.cos(psi), np.sin(psi), pitch_sign, yaw_sign,
                                        cos_half, sin_half, chords)
    # the midpoint rule on a fine grid of the same held rates
    s = (np.arange(20_000) + 0.5) * dt / 20_000
    th, ps = theta + pitch_sign * omega * s, psi + yaw_sign * omega * s
    tangent = np.stack([np.cos(ps) * np.cos(th), np.sin(ps) * np.cos(th), -np.sin(th)])
    moved = np.array([0.1, -0.2, 0.3]) + speed * tangent.mean(axis=1) * dt
    np.testing.assert_allclose([x, y, z], moved, atol=1e-12)
    end_theta, end_psi = theta + pitch_sign * omega * dt, psi + yaw_sign * omega * dt
    np.testing.assert_allclose([ct, st, cp, sp], [np.cos(end_theta), np.sin(end_theta),
                                                  np.cos(end_psi), np.sin(end_psi)],
                               atol=1e-15)


def test_level_agents_stay_level_and_are_the_2d_agents():
    """Started level (theta = 0) in the wave, which is uniform in z, an agent reads
    b . grad g = 0, never pitches, and swims the 2D agent's very trajectory (the same
    floating-point operations) to the same outcome, at its own height."""
    wave2, wave3 = TravelingWave(), TravelingWave3D()
    starts = protocol_trials(wave2).subset(600, 7)
    height = np.random.default_rng(8).uniform(-1.6, 1.6, len(starts))
    level = Trials3D(starts.x, starts.y, height, np.zeros(len(starts)), starts.heading,
                     starts.phase)
    seen = set()
    for offset in (-0.25, 0.25):
        for strategy in ("excitatory", "inhibitory"):
            swimmer = make_swimmer(strategy, Sensor("speed", "transverse", offset))
            flat = evaluate(wave2, swimmer, starts, time_limit=120, progress=False)
            solid = evaluate_3d(wave3, strategy, offset, trials=level, time_limit=120,
                                progress=False, record_paths=True)
            np.testing.assert_array_equal(solid.outcome, flat.outcome)
            np.testing.assert_array_equal(solid.steps, flat.steps)
            np.testing.assert_array_equal(solid.arrival_time, flat.arrival_time)
            np.testing.assert_array_equal(solid.terminal_y, flat.terminal_y)
            np.testing.assert_array_equal(solid.final_position[:, 0], flat.final_x)
            np.testing.assert_array_equal(solid.final_position[:, 1], flat.final_y)
            np.testing.assert_array_equal(solid.final_position[:, 2], height)
            assert solid.paths.shape[1] == PATH_TRIALS
            z = solid.paths[..., 2]
            assert np.all(np.isnan(z) | (z == height[:PATH_TRIALS]))
            seen.update(np.unique(flat.outcome).tolist())
    assert {SUCCESS, LEFT_DOMAIN} <= seen


@pytest.mark.parametrize("strategy", ["excitatory", "inhibitory"])
def test_a_trailing_sensor_is_stable_in_3d(strategy):
    """docs/science.md section 6 in 3D: with the sensor a quarter wavelength behind, upstream motion
    attracts and nearly every random start reaches the source; ahead, downstream attracts.

    Starts heading downstream and steeply pitched can fall into a slow mode, heading nearly
    across the stream while creeping upstream, that reaches the side of the reference box
    (+-8 L) first: about 4 % of all starts, none of those heading within 60 degrees of
    upstream. In a box wide enough across, all of them arrive.
    """
    wave = TravelingWave3D()
    starts = random_starts_3d(wave, 3000, seed=11)
    behind = evaluate_3d(wave, strategy, -0.25, trials=starts, progress=False)
    assert behind.success_rate >= 0.94
    heading_up = np.cos(starts.psi) * np.cos(starts.theta) > 0.5
    assert behind.success[heading_up].all()
    wide = TravelingWave3D(bounds=VolumeBounds(-24.0, 8.0, -30.0, 30.0, -30.0, 30.0))
    assert evaluate_3d(wide, strategy, -0.25, trials=starts, progress=False).success_rate \
        >= 0.995
    ahead = evaluate_3d(wave, strategy, 0.25, trials=starts, progress=False)
    assert ahead.success_rate <= 0.02
    assert np.abs(behind.terminal_z[behind.success]).mean() < 2.0


def test_the_gridded_wave_gives_the_analytic_success_rate(gridded_wave):
    wave = TravelingWave3D()
    starts = random_starts_3d(wave, 2000, seed=5)
    for strategy, offset in (("excitatory", -0.25), ("inhibitory", 0.0), ("excitatory", 0.25)):
        exact = evaluate_3d(wave, strategy, offset, trials=starts, time_limit=60,
                            progress=False)
        gridded = evaluate_3d(gridded_wave, strategy, offset, trials=starts, time_limit=60,
                              progress=False)
        assert gridded.success_rate == pytest.approx(exact.success_rate, abs=0.03)


def test_random_starts_fill_the_protocol_region_with_isotropic_headings():
    wave = TravelingWave3D(source=(1.0, -0.5, 2.0))
    starts = random_starts_3d(wave, 20_000, seed=3)
    assert starts.x.min() >= 1.0 - 9.8 and starts.x.max() <= 1.0 - 1.0
    assert np.abs(starts.y + 0.5).max() <= 1.6 and np.abs(starts.z - 2.0).max() <= 1.6
    assert starts.phase.min() >= 0 and starts.phase.max() < wave.period
    tangent = np.column_stack([np.cos(starts.psi) * np.cos(starts.theta),
                               np.sin(starts.psi) * np.cos(starts.theta), -np.sin(starts.theta)])
    np.testing.assert_allclose(tangent.mean(axis=0), 0.0, atol=0.02)  # no direction favoured
    np.testing.assert_allclose((tangent**2).mean(axis=0), 1 / 3, atol=0.01)
    again = random_starts_3d(wave, 20_000, seed=3)
    np.testing.assert_array_equal(again.theta, starts.theta)
    with pytest.raises(ValueError, match="does not fit"):
        random_starts_3d(TravelingWave3D(bounds=VolumeBounds(-5, 1, -8, 8, -8, 8)), 10)
