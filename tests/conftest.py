"""Test settings: offscreen rendering for MuJoCo, and shared fixtures."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
