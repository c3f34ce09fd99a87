"""The unicycle domain: the kinematic swimmer of docs/science.md section 3 following a trail in a
field.

The swimmer is not pushed by the flow and has no inertia, so MuJoCo integrates nothing here:
each decision step the task moves the body along the exact arc of :mod:`swimmer.unicycle`
(through :func:`trailtrack.dynamics.rules.advance`, the evaluator's own step), and MuJoCo
supplies the frames of the sensor sites, from which the sensors read, and the rendering.
"""

from __future__ import annotations

import math

import numpy as np
from dm_control.rl import control

from trailtrack.core.constants import DT, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.validation import ParameterError, mapping
from trailtrack.dynamics.rules import advance, check_timing, field_geometry
from trailtrack.flows.base import Field
from trailtrack.models import unicycle_model
from trailtrack.swimmer.sensors import Sensor
from trailtrack.swimmer.unicycle import arc_chord
from trailtrack.tasks.trail import TurnRateTask, check_sensors
from trailtrack.tasks.view import FieldView


class Physics(FieldView):
    """The unicycle's pose and the frames of its sensor sites; its renders show the field."""

    def pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)`` of the body centre."""
        x, y, heading = self.data.qpos[:3]
        return float(x), float(y), float(heading)

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Place the body and update the frames (kinematics only)."""
        self.data.qpos[:3] = x, y, heading
        self.data.qvel[:] = 0.0
        self.forward()

    def sensor_frames(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 2) and body axes (n, 2: cos, sin) of the sites ``sensor_0...``."""
        names = [f"sensor_{i}" for i in range(n)]
        positions = self.named.data.site_xpos[names, :2].copy()
        axes = self.named.data.site_xmat[names].reshape(n, 3, 3)[:, :2, 0].copy()
        return positions, axes


class FollowTrail(TurnRateTask):
    """The unicycle's trail-following task: the action is the turn rate."""

    def set_start(self, physics: Physics, x: float, y: float, heading: float) -> None:
        physics.set_pose(x, y, heading)

    def centre(self, physics: Physics) -> tuple[float, float]:
        x, y, _ = physics.pose()
        return x, y

    def sensor_frames(self, physics: Physics) -> tuple[np.ndarray, np.ndarray]:
        return physics.sensor_frames(len(self.sensors))

    def before_step(self, action, physics: Physics) -> None:
        a = self.turn_rate(action)
        x, y, heading = physics.pose()
        chord, cos_half, sin_half = arc_chord(a, self.speed, self.step_time)
        x_new, y_new, heading_new, _, _, status, fraction = advance(
            x, y, heading, math.cos(heading), math.sin(heading), a, self.step_time, chord,
            cos_half, sin_half, *field_geometry(self.field))
        physics.set_pose(x_new, y_new, heading_new)
        self.finish_step(x_new, y_new, status, fraction, x, y)


def make_environment(field: Field, sensors: tuple[Sensor, ...], *, omega: float = OMEGA,
                     speed: float = SPEED, dt: float | None = None,
                     time_limit: float = TIME_LIMIT, starts=None, noise_seed: int = 0,
                     random=None, environment_kwargs=None) -> control.Environment:
    """A unicycle in ``field``: decision step ``dt`` (default 0.05) and ``time_limit`` in
    periods T. Of ``environment_kwargs``, ``flat_observation`` flattens the observation (and
    its spec), ``control_timestep`` (time units) sets the decision step in place of ``dt``,
    and ``n_sub_steps`` can only be 1: the body moves one exact arc per decision."""
    options = mapping("environment_kwargs", environment_kwargs)
    flat = bool(options.pop("flat_observation", False))
    if options.pop("n_sub_steps", 1) != 1:
        raise ParameterError("the unicycle moves one exact arc per decision step, so "
                             "n_sub_steps is 1; set the step with environment_kwargs "
                             "control_timestep (time units) or task_kwargs dt (periods T)")
    if "control_timestep" in options:
        if dt is not None:
            raise ParameterError("give the decision step once: task_kwargs dt (periods T) or "
                                 "environment_kwargs control_timestep (time units)")
        dt = options.pop("control_timestep") / field.period
    dt = DT if dt is None else dt
    check_timing(dt, time_limit)
    check_sensors(field, sensors, time_limit)
    xml = unicycle_model(tuple(s.offset for s in sensors), dt * field.period,
                         field.bounds.as_tuple(), field.source)
    physics = Physics.from_xml_string(xml)
    task = FollowTrail(field, sensors, omega=omega, speed=speed, dt=dt, starts=starts,
                       noise_seed=noise_seed, random=random)
    task.flat_observation = flat
    return control.Environment(physics, task, time_limit=time_limit * field.period,
                               flat_observation=flat, **options)
