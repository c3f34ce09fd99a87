"""The three-link fish: its water forces against MuJoCo's own model, swimming, drifting,
turning, a clear error when it diverges, and a Braitenberg gait that follows the wave."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trailtrack.dynamics.fish import FishDiverged
from trailtrack.dynamics.protocol import Trials
from trailtrack.flows.named import build_field
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.flows.uniform import UniformFlow
from trailtrack.models import fish_model, read_model
from trailtrack.swimmer.fish import BraitenbergGait, FlowForcing, Gait, LinkForces
from trailtrack.tasks import suite
from trailtrack.tasks.fish import Physics


def _model():
    return mujoco.MjModel.from_xml_string(read_model("three_link_fish.xml"))


def _swim(model, data, gait: Gait, seconds: float, bias: float = 0.0, water=None):
    forces = LinkForces(model)
    water = np.zeros((forces.geoms.size, 3)) if water is None else water
    mujoco.mj_forward(model, data)
    path = []
    for _ in range(round(seconds / model.opt.timestep)):
        data.ctrl[:] = gait.targets(data.time, bias)
        forces.apply(data, water)  # from the current kinematics (mj_step would leave them
        mujoco.mj_step2(model, data)  # one step behind)
        mujoco.mj_step1(model, data)
        path.append(data.qpos[:3].copy())
    return np.array(path)


def test_link_forces_match_mujoco_fluid_model_in_a_uniform_wind():
    model = _model()
    model.geom_fluid[:, 6:12] = 0.0  # no added mass on either side (see swimmer/fish.py)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    data.qpos[:] = [0.3, -0.2, 0.7, 0.4, -0.5]
    data.qvel[:] = rng.normal(0.0, 0.5, model.nv)
    wind = np.array([-0.8, 0.3, 0.0])
    model.opt.density, model.opt.wind[:] = 1.0, wind
    mujoco.mj_forward(model, data)
    builtin = data.qfrc_fluid.copy()
    model.opt.density, model.opt.wind[:] = 0.0, 0.0
    mujoco.mj_forward(model, data)
    forces = LinkForces(model)
    forces.apply(data, np.tile(wind, (forces.geoms.size, 1)))
    ours = np.zeros(model.nv)
    for body in range(model.nbody):
        mujoco.mj_applyFT(model, data, data.xfrc_applied[body, :3].copy(),
                          data.xfrc_applied[body, 3:].copy(), data.xipos[body].copy(), body, ours)
    np.testing.assert_allclose(ours, builtin, rtol=0, atol=1e-14 * np.abs(builtin).max())


def test_tail_lagging_gait_swims_head_first_in_still_water():
    model = _model()
    data = mujoco.MjData(model)
    gait = Gait(amplitude=0.5, frequency=2.0)
    path = _swim(model, data, gait, 12.0)
    steady = path[round(4.0 / model.opt.timestep):]
    shift = steady[-1, :2] - steady[0, :2]
    per_period = np.linalg.norm(shift) / (8.0 * gait.frequency)
    assert 0.08 < per_period < 0.2, per_period  # measured: 0.12 L per gait period
    heading = np.arctan2(np.sin(steady[:, 2]).mean(), np.cos(steady[:, 2]).mean())
    direction = np.arctan2(shift[1], shift[0])
    assert abs(np.angle(np.exp(1j * (direction - heading)))) < 0.3  # forward, head first
    # the reverse wave (head lagging) swims backward: the wave's direction sets the thrust's
    back = _swim(model, mujoco.MjData(model), Gait(0.5, 2.0, lag=-np.pi / 2), 12.0)
    assert np.dot(back[-1, :2] - back[round(4.0 / model.opt.timestep), :2],
                  [np.cos(heading), np.sin(heading)]) < 0


def test_passive_fish_drifts_with_a_uniform_current():
    field = UniformFlow()
    physics = Physics.from_xml_string(fish_model((), field.bounds.as_tuple(), field.source))
    physics.couple(field, forcing="full")
    physics.set_pose(0.0, 0.0, 0.5)
    for _ in range(round(10.0 / physics.model.opt.timestep)):
        physics.step()
    # quadratic drag: the slip decays as 1 / t (measured: 3 % at t = 5, 1.7 % at t = 10)
    velocity = physics.named.data.qvel[["x", "y"]]
    np.testing.assert_allclose(velocity, field.velocity(np.zeros((1, 2)), 0.0).velocity[0],
                               atol=0.025)
    # the disturbance of a uniform stream is still water: the fish stays put
    physics.couple(field, forcing="disturbance")
    physics.set_pose(0.0, 0.0, 0.5)
    for _ in range(round(5.0 / physics.model.opt.timestep)):
        physics.step()
    assert np.abs(physics.data.qpos[:2]).max() < 1e-12


@pytest.mark.parametrize("forcing", ["disturbance", "full"])
def test_flow_forcing_applies_the_wakes_water_at_each_link(forcing):
    field = build_field("default")
    model = mujoco.MjModel.from_xml_string(fish_model((), field.bounds.as_tuple(), field.source))
    data = mujoco.MjData(model)
    data.qpos[:] = [-2.0, 0.4, 0.7, 0.4, -0.5]
    data.qvel[:] = np.random.default_rng(1).normal(0.0, 0.5, model.nv)
    mujoco.mj_forward(model, data)
    forces = LinkForces(model)
    forcing_ = FlowForcing(forces, field, forcing)
    t = 1.3
    expected = np.zeros((forces.geoms.size, 3))
    expected[:, :2] = field.velocity(forces.centres(data)[:, :2], t).velocity
    if forcing == "disturbance":
        expected[:, 0] += field.free_stream
    water = forcing_.water(data, t)
    np.testing.assert_allclose(water, expected, rtol=0, atol=1e-12)
    assert np.ptp(water[:, 1]) > 1e-3  # the links feel different water
    forcing_.apply(data, t)
    fused = data.xfrc_applied.copy()
    forces.apply(data, expected)
    np.testing.assert_allclose(fused, data.xfrc_applied, rtol=0, atol=1e-12)
    assert np.abs(fused).max() > 1e-3


def test_site_pair_across_the_body_senses_the_transverse_gradient():
    field = TravelingWave()
    physics = Physics.from_xml_string(fish_model((-0.25, 0.25), field.bounds.as_tuple(),
                                                 field.source))
    physics.set_pose(-3.0, 0.4, 0.9)
    physics.named.data.qpos[["neck", "waist"]] = 0.3, -0.4
    physics.forward()
    for i in range(2):
        left, right = physics.sensor_pair_positions(i)
        centre = physics.sensor_positions(i + 1)[i]
        np.testing.assert_allclose(0.5 * (left + right), centre, atol=1e-12)
        values = field.sample("speed", np.array([left, right]), 0.7).value
        across = (values[0] - values[1]) / np.linalg.norm(left - right)
        normal = physics.named.data.xmat["mid"].reshape(3, 3)[:2, 1]  # the mid link's left
        gradient = field.sample("speed", centre[None], 0.7).gradient[0]
        # a central difference over 0.12 L of a wave of wavelength 1: within (k h)^2 / 6
        assert abs(across - gradient @ normal) < 0.03 * np.abs(gradient).max()


@pytest.mark.parametrize("bias", [0.3, -0.3])
def test_joint_bias_turns_the_fish(bias):
    model = _model()
    path = _swim(model, mujoco.MjData(model), Gait(0.5, 2.0), 10.0, bias=bias)
    turned = np.unwrap(path[:, 2])[-1] - path[0, 2]
    assert np.sign(turned) == np.sign(bias) and abs(turned) > 1.0, turned  # bent left: left


def test_divergence_is_an_error_not_a_silent_reset():
    env = suite.load("fish", "traveling_wave", task_kwargs={"random": 0, "time_limit": 5.0})
    env.reset()
    env.physics.data.qvel[3] = 1e12  # an impossible joint speed
    with pytest.raises(FishDiverged, match="diverged"):
        env.step(np.zeros(2))


def test_braitenberg_gait_follows_the_wave_upstream():
    wave = TravelingWave()
    starts = Trials(np.array([-4.0, -5.0, -3.5, -6.0]), np.array([0.5, -1.0, 1.2, 0.0]),
                    np.array([0.0, 2.5, -1.5, np.pi]), np.array([0.0, 0.3, 0.6, 0.9]),
                    np.arange(4))
    env = suite.load("fish", "traveling_wave", task_kwargs={
        "starts": starts, "offsets": (-0.25,), "time_limit": 60.0})
    assert env.task.field.wavelength == wave.wavelength
    for sign in (-1, 1):
        controller = BraitenbergGait(sign)
        for _ in range(len(starts)):
            step = env.reset()
            controller.reset()
            while not step.last():
                action = controller(step.observation["sensors"][0], env.physics.data.time,
                                    env.control_timestep())
                step = env.step(action)
            assert env.task.status == 0, (sign, env.physics.centre())


def test_school_evaluation_agrees_with_the_fish_task():
    """The batched school and the dm_control task give the same fish the same fate."""
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer.sensors import Sensor

    wave = TravelingWave()
    starts = Trials(np.array([-3.0, -4.5, -2.5]), np.array([0.4, -0.6, 0.0]),
                    np.array([0.5, -2.0, 3.0]), np.array([0.0, 0.25, 0.5]), np.arange(3))
    sensor = Sensor("speed", "transverse", -0.25)
    school = evaluate_fish(wave, sensor, BraitenbergGait(1), starts, time_limit=40.0,
                           batch=3, progress=False)
    env = suite.load("fish", "traveling_wave", task_kwargs={
        "starts": starts, "offsets": (-0.25,), "time_limit": 40.0})
    controller = BraitenbergGait(1)
    for i in range(len(starts)):
        step = env.reset()
        controller.reset()
        n = 0
        while not step.last():
            step = env.step(controller(step.observation["sensors"][0], env.physics.data.time,
                                       env.control_timestep()))
            n += 1
        assert env.task.status == school.outcome[i] == 0, i
        assert n == school.steps[i], i
        np.testing.assert_allclose(env.physics.centre()[1], school.terminal_y[i], atol=0.02)


def test_unknown_forcing_is_refused_by_the_task_and_the_school():
    from trailtrack.core.validation import ParameterError
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer.sensors import Sensor

    field = UniformFlow()
    physics = Physics.from_xml_string(fish_model((), field.bounds.as_tuple(), field.source))
    with pytest.raises(ParameterError, match="unknown forcing 'sideways'"):
        physics.couple(field, forcing="sideways")
    starts = Trials(np.array([-3.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]),
                    np.arange(1))
    with pytest.raises(ParameterError, match="unknown forcing 'sideways'"):
        evaluate_fish(TravelingWave(), Sensor(), BraitenbergGait(1), starts, forcing="sideways",
                      progress=False)
