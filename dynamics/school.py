"""The evaluation protocol for articulated swimmers: many fish in one MuJoCo model.

Each batch of trials is a school of independent fish (contacts off, so they never meet) in one
model, stepped together: one call to the field for the water at every link, one vectorized
force computation (:class:`swimmer.fish.LinkForces`), one ``mj_step``. The physics, sensing
and bookkeeping are those of the fish task (:mod:`tasks.fish`): the same force model and
forcing, the sensor read with the root link's heading averaged over a gait cycle, the same
success criterion as the unicycle (the body centre reaches the source streamwise). The fish is
the three-link fish by default, or any :class:`models.SwimmerModel` (a user's multi-link
swimmer, :func:`models.load_swimmer`): its root body's origin is the centre, its root joints
the pose, its named joints the gait's.
"""

from __future__ import annotations

import time
from dataclasses import asdict

import mujoco
import numpy as np
from tqdm.auto import tqdm

from trailtrack.core.constants import FISH_CONTROL_TIMESTEP, FISH_HEADING_WINDOW, TIME_LIMIT
from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.delay import DelayLine
from trailtrack.dynamics.evaluation import Evaluation
from trailtrack.dynamics.fish import HeadingAverage, control_substeps, step_fish
from trailtrack.dynamics.protocol import Trials
from trailtrack.dynamics.rules import (
    LEFT_DOMAIN,
    SUCCESS,
    TIMEOUT,
    crossing,
    field_geometry,
    goal_rules,
)
from trailtrack.flows.base import Field
from trailtrack.models import THREE_LINK_FISH, SwimmerModel, joint_servos
from trailtrack.swimmer.fish import BraitenbergGait, FlowForcing, LinkForces
from trailtrack.swimmer.sensors import READINGS, Sensor, impair_batch, read_batch


def evaluate_fish(field: Field, sensor: Sensor, controller: BraitenbergGait, trials: Trials, *,
                  time_limit: float = TIME_LIMIT,
                  control_timestep: float = FISH_CONTROL_TIMESTEP,
                  forcing: str = "disturbance", heading_window: float = FISH_HEADING_WINDOW,
                  batch: int = 64, seed: int = 0, progress: bool = True,
                  swimmer: SwimmerModel = THREE_LINK_FISH) -> Evaluation:
    """Roll out a school of ``swimmer`` driven by ``controller`` from ``trials``;
    ``time_limit`` in periods T, ``control_timestep`` in time units."""
    if batch < 1:
        raise ParameterError(f"batch must be at least 1 (got {batch})")
    if controller.gait.joints != len(swimmer.joints):
        raise ParameterError(f"the gait drives {controller.gait.joints} joints, the swimmer "
                             f"has {len(swimmer.joints)} ({', '.join(swimmer.joints)})")
    field.quantity_id(sensor.quantity)
    n = len(trials)
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    max_steps = round(time_limit * field.period / control_timestep)
    start = time.perf_counter()
    with tqdm(total=n, unit="trial", desc="evaluate fish", disable=not progress) as bar:
        for lo in range(0, n, batch):
            part = slice(lo, min(lo + batch, n))
            columns = _school_rollout(field, swimmer, sensor, controller,
                                      trials.take(np.arange(n)[part]), max_steps,
                                      control_timestep, forcing, heading_window, seed)
            outcome[part], steps[part], elapsed[part], x_end[part], y_end[part] = columns
            bar.update(part.stop - part.start)
    wall = time.perf_counter() - start
    ok = outcome == SUCCESS
    nan = np.full(n, np.nan)
    parameters = {
        "field": field.describe(),
        "agent": "fish",
        "swimmer": {
            **swimmer.describe(),
            "controller": {"name": "BraitenbergGait", "sign": controller.sign,
                           "gain": controller.gain, "tau": controller.tau,
                           "gait_amplitude": controller.gait.amplitude,
                           "gait_frequency": controller.gait.frequency,
                           "gait_lag": controller.gait.lag},
            "sensors": [asdict(sensor)],
        },
        "dt_periods": control_timestep / field.period,
        "control_timestep": control_timestep, "forcing": forcing,
        "heading_window": heading_window, "time_limit_periods": time_limit, "seed": seed,
        "batch": batch,
    }
    return Evaluation(trials=trials, outcome=outcome, steps=steps,
                      arrival_time=np.where(ok, elapsed, np.nan),
                      terminal_y=np.where(ok, y_end, np.nan), final_x=x_end, final_y=y_end,
                      flow_agreement=nan, thrust=nan.copy(), period=field.period,
                      parameters=parameters, wall_time_s=wall)


def _school_rollout(field, swimmer, sensor, controller, trials, max_steps, control_timestep,
                    forcing, heading_window, seed):
    m = len(trials)
    model = swimmer.school(m, sensor.offset, field.bounds.as_tuple(), field.source)
    data = mujoco.MjData(model)
    substeps = control_substeps(control_timestep, model.opt.timestep)
    forces = LinkForces(model)
    water = FlowForcing(forces, field, forcing)
    roots = np.array([model.body(f"fish{i}/{swimmer.root}").id for i in range(m)])
    fish_of_body = np.full(model.nbody, -1)
    fish_of_body[roots] = np.arange(m)
    fish_of_geom = fish_of_body[model.body_rootid[model.geom_bodyid[forces.geoms]]]
    pose = model.jnt_qposadr[model.body_jntadr[roots]]  # x, y, heading
    sites = np.array([model.site(f"fish{i}/{swimmer.sensor_site}").id for i in range(m)])
    servos = joint_servos(model, np.array([[model.joint(f"fish{i}/{j}").id
                                            for j in swimmer.joints] for i in range(m)]))
    start = model.body_pos[roots, :2]  # the slides move the root body from where it is placed
    data.qpos[pose], data.qpos[pose + 1] = trials.x - start[:, 0], trials.y - start[:, 1]
    data.qpos[pose + 2] = trials.heading
    mujoco.mj_forward(model, data)
    headings = HeadingAverage(m, round(heading_window / control_timestep))
    headings.reset(trials.heading)
    delay_line = DelayLine([sensor.delay_steps(control_timestep)], m)
    code = READINGS.index(sensor.reading)
    goal = field.source[0]
    controller.reset()
    active = np.ones(m, bool)
    outcome = np.full(m, TIMEOUT, np.int8)
    steps = np.zeros(m, np.int64)
    elapsed, x_end, y_end = np.full(m, np.nan), np.full(m, np.nan), np.full(m, np.nan)
    for k in range(max_steps):
        t = trials.phase + data.time
        heading = headings.mean()
        cos_h, sin_h = np.cos(heading), np.sin(heading)
        sample = field.sample(sensor.quantity, data.site_xpos[sites, :2], t)
        raw = read_batch(sample.value, sample.gradient[:, 0], sample.gradient[:, 1], cos_h,
                         sin_h, code)
        impaired = impair_batch(raw, sensor.threshold, sensor.noise, seed, trials.trial_id, k, 0)
        reading = delay_line.push(impaired[:, None], k)[:, 0]
        data.ctrl[servos] = controller(reading, data.time, control_timestep)
        before = data.xpos[roots, :2].copy()
        step_fish(model, data, water, trials.phase[fish_of_geom], substeps)
        headings.append(data.qpos[pose + 2])
        after = data.xpos[roots, :2]
        steps[active] += 1
        x, y = after[:, 0], after[:, 1]
        status, fraction = goal_rules(before[:, 0], x, y, *field_geometry(field))
        out, won = active & (status == LEFT_DOMAIN), active & (status == SUCCESS)
        for mask, code_out in ((out, LEFT_DOMAIN), (won, SUCCESS)):
            outcome[mask] = code_out
            elapsed[mask] = (steps[mask] - 1 + fraction[mask]) * control_timestep
            x_end[mask] = np.where(code_out == SUCCESS, goal, x[mask])
            y_end[mask] = crossing(before[mask, 1], y[mask], fraction[mask])
        active &= ~(out | won)
        if not active.any():
            break
    elapsed[active] = steps[active] * control_timestep
    x_end[active], y_end[active] = data.xpos[roots[active], 0], data.xpos[roots[active], 1]
    return outcome, steps, elapsed, x_end, y_end
