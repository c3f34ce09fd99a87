"""Test settings: offscreen rendering for MuJoCo, and shared fixtures."""

import os
import subprocess
import sys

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


@pytest.fixture
def run_python():
    """``run_python(script, timeout=..., env=...)``: run ``script`` in a fresh interpreter (what
    it imports starts from nothing there), require it to succeed, and return its stdout."""

    def run(script: str, timeout: float = 300, env: dict | None = None) -> str:
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                              timeout=timeout, env=env)
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout

    return run
