"""The fish domain: the three-link fish following a trail, pushed by the water it swims in.

Before every physics step the water's forces on each link are computed from the link's
velocity relative to the local water velocity (:class:`swimmer.fish.LinkForces`): by default
the wake's disturbance velocity ``u - U`` (the water a swimmer feels when the source moves
through still water), or the full velocity (``forcing="full"``). Fields without a flow (the
traveling wave, the plumes' signal) are still water. The action is the two joint targets.

The sensors sit on the mid link's axis; their left normal is the mid link's heading averaged
over ``heading_window`` (one gait cycle by default): the head yaws about +-0.3 rad each beat,
which would otherwise flip the reading's sign near alignment.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control import mujoco
from dm_control.mujoco.wrapper.mjbindings import mjlib
from dm_control.rl import control
from dm_env import specs

from trailtrack.core.constants import FISH_CONTROL_TIMESTEP, FISH_HEADING_WINDOW, TIME_LIMIT
from trailtrack.core.validation import ParameterError, mapping
from trailtrack.dynamics.fish import HeadingAverage, control_substeps, step_fish
from trailtrack.dynamics.rules import check_timing, field_geometry, goal_rule
from trailtrack.flows.base import Field
from trailtrack.models import fish_model
from trailtrack.swimmer.fish import FlowForcing, LinkForces
from trailtrack.swimmer.sensors import Sensor
from trailtrack.tasks.trail import TrailFollowing, check_sensors, checked_action
from trailtrack.tasks.view import FieldView


class Physics(FieldView):
    """The fish's links, joints and sensor sites, and the water's forces on its links; its
    renders show the field."""

    _forcing: FlowForcing | None = None
    phase = 0.0
    """Flow time at the start of the episode (the wake's phase)."""

    def couple(self, field: Field, forcing: str = "disturbance", density: float = 1.0,
               viscosity: float = 0.0) -> None:
        """Let the water of ``field`` push the links from now on."""
        self._forcing = FlowForcing(LinkForces(self.model.ptr, density, viscosity), field,
                                    forcing)
        self.phase = 0.0

    def step(self, nstep: int = 1) -> None:
        step_fish(self.model.ptr, self.data.ptr, self._forcing, self.phase, nstep)

    _STATE = mjlib.mjtState.mjSTATE_INTEGRATION
    """MuJoCo's state that the next step depends on: time, positions, velocities, actuator
    activations, controls, applied forces and the solver's warm start."""

    def snapshot(self) -> dict[str, np.ndarray]:
        """MuJoCo's integration state and the episode's wake phase, as arrays."""
        state = np.empty(mjlib.mj_stateSize(self.model.ptr, self._STATE))
        mjlib.mj_getState(self.model.ptr, self.data.ptr, state, self._STATE)
        return {"mujoco": state, "phase": np.array(self.phase)}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        """Go on from :meth:`snapshot`'s state, with what a step leaves computed (its positions'
        and velocities' consequences: :func:`dynamics.fish.step_fish` ends on ``mj_step1``)."""
        mjlib.mj_setState(self.model.ptr, self.data.ptr, snapshot["mujoco"], self._STATE)
        mjlib.mj_step1(self.model.ptr, self.data.ptr)
        self.phase = float(snapshot["phase"])

    def centre(self) -> tuple[float, float]:
        """The body centre: the mid link's origin."""
        x, y = self.named.data.xpos["mid", :2]
        return float(x), float(y)

    def heading(self) -> float:
        return float(self.data.qpos[2])

    def joint_angles(self) -> np.ndarray:
        return self.named.data.qpos[["neck", "waist"]].copy()

    def joint_velocities(self) -> np.ndarray:
        return self.named.data.qvel[["neck", "waist"]].copy()

    def sensor_positions(self, n: int) -> np.ndarray:
        return self.named.data.site_xpos[[f"sensor_{i}" for i in range(n)], :2].copy()

    def sensor_pair_positions(self, i: int) -> np.ndarray:
        """The left and right sites (2, 2) across the body at sensor ``i``."""
        return self.named.data.site_xpos[[f"sensor_{i}_left", f"sensor_{i}_right"], :2].copy()

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Place the body straight and at rest."""
        self.data.qpos[:] = 0.0
        self.data.qpos[:3] = x, y, heading
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = 0.0
        self.forward()


class FishFollowTrail(TrailFollowing):
    """The fish's trail-following task: the action is the joint targets; the observation
    holds the sensor readings, the joint angles and the joint velocities."""

    def __init__(self, field: Field, sensors, *, control_timestep: float,
                 heading_window: float = FISH_HEADING_WINDOW, **kwargs):
        super().__init__(field, sensors, dt=control_timestep / field.period, **kwargs)
        self._headings = HeadingAverage(1, round(heading_window / control_timestep))
        self._before = (0.0, 0.0)

    def set_start(self, physics: Physics, x: float, y: float, heading: float) -> None:
        physics.set_pose(x, y, heading)
        physics.phase = self.phase
        self._headings.reset(heading)

    def centre(self, physics: Physics) -> tuple[float, float]:
        return physics.centre()

    def snapshot(self) -> dict[str, np.ndarray]:
        return {**super().snapshot(), "before": np.array(self._before),
                **{f"heading_{k}": v for k, v in self._headings.snapshot().items()}}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        super().restore(snapshot)
        self._before = tuple(float(v) for v in snapshot["before"])
        self._headings.restore({k.removeprefix("heading_"): v for k, v in snapshot.items()
                                if k.startswith("heading_")})

    def averaged_heading(self) -> float:
        return float(self._headings.mean()[0])

    def sensor_frames(self, physics: Physics) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.sensors)
        heading = self.averaged_heading()
        axes = np.tile([np.cos(heading), np.sin(heading)], (n, 1))
        return physics.sensor_positions(n), axes

    def before_step(self, action, physics: Physics) -> None:
        self._before = physics.centre()
        action = checked_action(action, self.action_spec(physics))
        super().before_step(action, physics)  # sets the controls

    def after_step(self, physics: Physics) -> None:
        self._headings.append(physics.heading())
        x0, y0 = self._before
        x, y = physics.centre()
        status, fraction = goal_rule(x0, x, y, *field_geometry(self.field))
        self.finish_step(x, y, status, fraction, x0, y0)

    def named_observation_spec(self, physics: Physics) -> collections.OrderedDict:
        spec = super().named_observation_spec(physics)
        for name in ("joint_angles", "joint_velocities"):
            spec[name] = specs.Array((2,), np.float64, name=name)
        return spec

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        observation = super().get_observation(physics)
        observation["joint_angles"] = physics.joint_angles()
        observation["joint_velocities"] = physics.joint_velocities()
        return observation


def joint_target_bounds() -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the joint targets, the fish task's actions: its actuators'
    ``ctrlrange``."""
    xml = fish_model((0.0,), (-1.0, 1.0, -1.0, 1.0), (0.0, 0.0))
    ranges = mujoco.Physics.from_xml_string(xml).model.actuator_ctrlrange
    return ranges[:, 0].astype(np.float64), ranges[:, 1].astype(np.float64)


def make_environment(field: Field, sensors: tuple[Sensor, ...], *,
                     control_timestep: float | None = None,
                     time_limit: float = TIME_LIMIT,
                     forcing: str = "disturbance", heading_window: float = FISH_HEADING_WINDOW,
                     density: float = 1.0, viscosity: float = 0.0, starts=None,
                     noise_seed: int = 0, random=None,
                     environment_kwargs=None) -> control.Environment:
    """A three-link fish in ``field``; ``control_timestep`` in time units (a multiple of the
    2 ms physics step; default 0.02), ``time_limit`` in periods T. Of ``environment_kwargs``,
    ``flat_observation`` flattens the observation (and its spec); ``control_timestep`` or
    ``n_sub_steps`` (physics steps per decision) set the decision step in place of the task's
    ``control_timestep``."""
    options = mapping("environment_kwargs", environment_kwargs)
    flat = bool(options.pop("flat_observation", False))
    xml = fish_model(tuple(s.offset for s in sensors), field.bounds.as_tuple(), field.source)
    physics = Physics.from_xml_string(xml)
    given = [k for k in ("control_timestep", "n_sub_steps") if k in options]
    if given:
        if control_timestep is not None or len(given) > 1:
            raise ParameterError("give the decision step once: task_kwargs control_timestep, "
                                 "or environment_kwargs control_timestep or n_sub_steps")
        control_timestep = options.pop("control_timestep", None) or \
            options.pop("n_sub_steps") * physics.model.opt.timestep
    control_timestep = FISH_CONTROL_TIMESTEP if control_timestep is None else control_timestep
    control_substeps(control_timestep, physics.model.opt.timestep)
    check_timing(control_timestep / field.period, time_limit)
    check_sensors(field, sensors, time_limit)
    physics.couple(field, forcing, density, viscosity)
    task = FishFollowTrail(field, sensors, control_timestep=control_timestep,
                           heading_window=heading_window, starts=starts,
                           noise_seed=noise_seed, random=random)
    task.flat_observation = flat
    return control.Environment(physics, task, time_limit=time_limit * field.period,
                               control_timestep=control_timestep, flat_observation=flat,
                               **options)
