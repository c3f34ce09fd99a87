"""Stepping a MuJoCo fish (or a school of them) through the water, shared by the fish task and
the school evaluator: the control step as whole physics steps, the water's forces before every
physics step, the divergence check, and the heading the sensors are read with.

Each physics step applies the water's forces from the current kinematics, then finishes the
step and starts the next (``mj_step2`` then ``mj_step1``, as dm_control steps), so positions,
velocities and site frames stay current between steps.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trailtrack.core.validation import ParameterError
from trailtrack.swimmer.fish import FlowForcing

_DIVERGENCE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
               mujoco.mjtWarning.mjWARN_BADQVEL)


class FishDiverged(RuntimeError):
    """The simulation blew up (MuJoCo would silently reset it)."""


def check_divergence(data: mujoco.MjData) -> None:
    """Raise :class:`FishDiverged` if MuJoCo flagged the state as diverging or it is not finite,
    rather than let MuJoCo reset the simulation silently."""
    bad = [w.name for w in _DIVERGENCE if data.warning[int(w)].number > 0]
    if bad or not np.isfinite(data.qpos).all():
        raise FishDiverged(
            f"the fish simulation diverged at t = {data.time:.4g} "
            f"({', '.join(bad) or 'non-finite state'}); MuJoCo would have reset it. Lower the "
            "timestep, the gait's frequency or the servo gains, or check the flow field for NaN")


def control_substeps(control_timestep: float, physics_timestep: float) -> int:
    """The number of physics steps in one control step; refuses a control step that is not a
    whole multiple of the physics step."""
    substeps = round(control_timestep / physics_timestep)
    if substeps < 1 or abs(substeps * physics_timestep - control_timestep) > 1e-9:
        raise ParameterError(f"the fish's control timestep must be a whole multiple of the "
                             f"{physics_timestep:g} physics step (got {control_timestep:g})")
    return substeps


def step_fish(model: mujoco.MjModel, data: mujoco.MjData, water: FlowForcing | None,
              phase: float | np.ndarray, substeps: int) -> None:
    """Advance by ``substeps`` physics steps, the water (if any) pushing the links at flow time
    ``phase + data.time`` (``phase``: a scalar, or one per link geom)."""
    for _ in range(substeps):
        if water is not None:
            water.apply(data, phase + data.time)
        mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)
        check_divergence(data)


class HeadingAverage:
    """The circular mean of each body's heading over its last ``window`` control steps (fewer
    at the start of an episode): the fish's head yaws about +-0.3 rad each beat, which would
    otherwise flip a transverse reading's sign near alignment."""

    def __init__(self, bodies: int, window: int):
        self.window = max(1, int(window))
        self._headings = np.zeros((bodies, self.window))
        self._count = 0

    def reset(self, headings) -> None:
        """Start again from ``headings`` (one per body)."""
        self._headings[:, -1] = headings
        self._count = 1

    def append(self, headings) -> None:
        """Add each body's heading after a control step."""
        self._headings[:, :-1] = self._headings[:, 1:]
        self._headings[:, -1] = headings
        self._count = min(self._count + 1, self.window)

    def snapshot(self) -> dict[str, np.ndarray]:
        """The window of headings and how many of it are filled, as arrays."""
        return {"headings": self._headings.copy(), "count": np.array(self._count)}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        """Go on from :meth:`snapshot`'s state."""
        self._headings[:] = snapshot["headings"]
        self._count = int(snapshot["count"])

    def mean(self) -> np.ndarray:
        """The mean headings (one per body)."""
        recent = self._headings[:, self.window - self._count:]
        return np.arctan2(np.sin(recent).mean(axis=1), np.cos(recent).mean(axis=1))
