"""Test settings: offscreen rendering for MuJoCo, and shared fixtures."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from trailtrack.flows.volume import GriddedVolume, TravelingWave3D


@pytest.fixture(scope="module")
def gridded_wave():
    """The 3D wave on a grid: 0.05 apart along x, 40 frames a period; it is uniform in y and z,
    which three nodes across each represent exactly."""
    across = np.linspace(-8.0, 8.0, 3)
    return GriddedVolume.from_field(TravelingWave3D(), np.linspace(-24.0, 8.0, 641), across,
                                    across, np.arange(40) / 40, quantities=("speed",))
