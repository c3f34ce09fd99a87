"""The task suite, checked in the manner of dm_control's own suite_test.py over every task
tagged ``benchmarking`` (those that load from the package's data), with the observation
flattened and not."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import Trials, protocol_trials
from trailtrack.dynamics.rules import LEFT_DOMAIN, SUCCESS
from trailtrack.flows.catalogue import WakeNotGeneratedError
from trailtrack.swimmer.sensors import make_sensors
from trailtrack.tasks import suite

SHORT = {"time_limit": 3.0}  # periods T; the turbulent plume is simulated for this long only
FLAT = {"flat_observation": True}


def _load(domain, task, seed=0, environment_kwargs=None, **kwargs):
    return suite.load(domain, task, task_kwargs={"random": seed, **SHORT, **kwargs},
                      environment_kwargs=environment_kwargs)


def _random_actions(env, n, seed):
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    return [rng.uniform(spec.minimum, spec.maximum, spec.shape) for _ in range(n)]


def _rollout(env, actions):
    observations, rewards = [env.reset().observation], []
    for action in actions:
        step = env.step(action)
        observations.append(step.observation)
        rewards.append(step.reward)
        if step.last():
            break
    return observations, rewards


def test_registry_names_every_field_and_tags_what_needs_cfd(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAILTRACK_CACHE", str(tmp_path))  # nothing generated
    names = {task for _, task in suite.ALL_TASKS}
    assert {"traveling_wave", "laminar_plume", "turbulent_plume", "wake", "cylinder_re200",
            "foil_re5000_st0_25"} <= names
    assert set(suite.ALL_TASKS) == {(d, t) for d, ts in suite.TASKS_BY_DOMAIN.items()
                                    for t in ts}
    benchmarking = set(suite.BENCHMARKING)
    assert benchmarking | set(suite.tasks_by_tag("cfd")) == set(suite.ALL_TASKS)
    assert {("unicycle", "wake"), ("fish", "foil_re5000_st0_25"), ("fish", "uniform"),
            ("unicycle", "turbulent_plume_plumetracknets")} <= benchmarking  # every field
    for domain, task in suite.tasks_by_tag("cfd"):
        # at once, before any work: the error names the command and its cost
        with pytest.raises(WakeNotGeneratedError, match=r"trailtrack wake generate .* min of CFD"):
            suite.load(domain, task)
    assert all(suite.is_available(task) for _, task in benchmarking)


@pytest.mark.parametrize(("domain", "task"), suite.BENCHMARKING)
def test_environment_is_deterministic(domain, task):
    a, b = _load(domain, task, seed=7), _load(domain, task, seed=7)
    actions = _random_actions(a, 30, seed=1)
    obs_a, rew_a = _rollout(a, actions)
    obs_b, rew_b = _rollout(b, actions)
    np.testing.assert_array_equal(rew_a, rew_b)
    for x, y in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(x["sensors"], y["sensors"])


TRAILS = [(domain, task) for domain, task in suite.BENCHMARKING
          if suite.FIELDS[task] != "uniform"]
"""The benchmarking tasks with a trail to read (uniform flow has none: its own test)."""


def test_uniform_flow_reads_zero_on_every_sensor_and_steps_to_spec():
    """Uniform flow is the control without a trail: no gradient anywhere, so every reading of
    both bodies is zero at every step, whatever the body does."""
    for domain in suite.DOMAINS:
        env = _load(domain, "uniform", seed=3)
        observations, rewards = _rollout(env, _random_actions(env, 30, seed=4))
        for observation in observations:
            for name, spec in env.observation_spec().items():
                spec.validate(observation[name])
            assert not np.any(observation["sensors"]), domain
        assert np.isfinite(rewards).all()


@pytest.mark.parametrize("flat", [False, True], ids=["named", "flat"])
@pytest.mark.parametrize(("domain", "task"), TRAILS)
def test_steps_conform_to_specs_and_observations_change(domain, task, flat):
    # start in the trail, 3 L behind the source (off it, the intermittent turbulent plume may
    # leave the sensors dry for a whole short episode)
    field = suite.build_field(suite.FIELDS[task], duration=5.0)
    sx, sy = field.source
    start = Trials(np.array([sx - 3.0]), np.array([sy + 0.05]), np.array([0.2]),
                   np.array([0.0]), np.array([0]))
    env = _load(domain, task, starts=start, environment_kwargs=FLAT if flat else None)
    obs_spec = env.observation_spec()
    assert list(obs_spec) == (["observations"] if flat else list(
        env.task.named_observation_spec(env.physics)))
    observations, _ = _rollout(env, _random_actions(env, 30, seed=2))
    for observation in observations:
        for name, spec in obs_spec.items():
            spec.validate(observation[name])
    # arrays are fresh each step, and no observation stays constant along the way
    for earlier, later in itertools.pairwise(observations):
        for name in obs_spec:
            assert not np.shares_memory(earlier[name], later[name]), name
    for name in obs_spec:
        stacked = np.stack([o[name] for o in observations])
        assert np.ptp(stacked, axis=0).min() > 0.0, name


@pytest.mark.parametrize(("domain", "task"), suite.BENCHMARKING)
def test_initial_state_is_randomized_across_seeds(domain, task):
    poses = []
    for seed in range(3):
        env = _load(domain, task, seed=seed)
        env.reset()
        poses.append((*env.physics.data.qpos[:3], env.task.phase))
    assert len({tuple(np.round(p, 12)) for p in poses}) == 3


@pytest.mark.parametrize(("domain", "task"), TRAILS)
def test_initial_observations_are_randomized_across_resets(domain, task):
    env = _load(domain, task, seed=42, environment_kwargs=FLAT)
    first = [env.reset().observation["observations"] for _ in range(5)]
    # the turbulent plume is intermittent: some starts read nothing, but not five in a row
    assert len({tuple(o) for o in first}) > 1


def test_environment_kwargs_set_the_time_limit_and_step_as_dm_control_counts_them():
    period = suite.build_field("traveling-wave").period
    env = suite.load("unicycle", "traveling_wave",
                     environment_kwargs={"time_limit": 1.5 * period,
                                         "control_timestep": 0.1 * period})
    assert env.control_timestep() == pytest.approx(0.1 * period)
    step, steps = env.reset(), 0
    while not step.last():
        step, steps = env.step(np.zeros(1)), steps + 1
    assert steps == 15  # 1.5 T at 0.1 T a decision
    fish = suite.load("fish", "traveling_wave", environment_kwargs={"n_sub_steps": 20})
    assert fish.control_timestep() == pytest.approx(20 * fish.physics.model.opt.timestep)
    with pytest.raises(ParameterError, match="n_sub_steps is 1"):
        suite.load("unicycle", "traveling_wave", environment_kwargs={"n_sub_steps": 4})
    with pytest.raises(ParameterError, match="time limit once"):
        suite.load("unicycle", "traveling_wave", task_kwargs={"time_limit": 2.0},
                   environment_kwargs={"time_limit": 2.0})
    with pytest.raises(ParameterError, match="decision step once"):
        suite.load("unicycle", "traveling_wave", task_kwargs={"dt": 0.1},
                   environment_kwargs={"control_timestep": 0.1})


def test_model_components_are_named_and_there_are_two_cameras():
    env = _load("unicycle", "traveling_wave")
    model = env.physics.model
    for kind, count in (("body", model.nbody), ("joint", model.njnt), ("geom", model.ngeom),
                        ("site", model.nsite), ("camera", model.ncam), ("light", model.nlight)):
        for i in range(1 if kind == "body" else 0, count):  # body 0 is the world
            assert model.id2name(i, kind), f"unnamed {kind} {i}"
    assert {"tracking", "overview"} <= {model.id2name(i, "camera") for i in range(model.ncam)}


@pytest.mark.parametrize("task", ["traveling_wave", "wake"])
def test_unicycle_task_and_batched_evaluator_agree(task):
    """The same starts and rule give the same trajectories, outcomes and arrival steps."""
    from trailtrack.swimmer.agent import make_swimmer

    field = suite.build_field(suite.FIELDS[task])
    sensors = make_sensors(field, "speed", offsets=(-0.25,), offset_units="lambda")
    swimmer = make_swimmer("inhibitory" if task == "traveling_wave" else "excitatory",
                           sensors[0], omega=3.0, speed=0.25)
    trials = protocol_trials(field).subset(12, seed=4)
    reference = evaluate(field, swimmer, trials, time_limit=20.0, compiled=False,
                         record_paths=True, progress=False)
    env = suite.load("unicycle", task, task_kwargs={
        "starts": trials, "time_limit": 20.0, "offsets": (-0.25,), "offset_units": "lambda"})
    for i in range(len(trials)):
        step = env.reset()
        path = [env.physics.pose()[:2]]
        while not step.last():
            action = swimmer.controller(step.observation["sensors"][None, :])
            step = env.step(action)
            path.append(env.physics.pose()[:2])
        n = reference.steps[i]
        assert len(path) - 1 == n, i
        np.testing.assert_allclose(np.array(path), reference.paths[:n + 1, i], atol=1e-9)
        expected = reference.outcome[i]
        assert env.task.status == (expected if expected != 2 else -1), i  # 2: time out


def test_reward_is_progress_plus_the_bonus_and_episodes_end():
    env = suite.load("unicycle", "traveling_wave",
                     task_kwargs={"random": 0, "time_limit": 200.0, "offsets": (-0.25,)})
    step = env.reset()
    start = np.hypot(*env.physics.pose()[:2])
    total = 0.0
    while not step.last():
        s = step.observation["sensors"][0]
        step = env.step(np.array([-3.0 * np.sign(s)]))  # inhibitory, tail sensor: succeeds
        total += step.reward
    assert env.task.status == SUCCESS and step.discount == 0.0
    # the crossing point is where the goal line x = 0 is met; distance there is |y|
    y_end = env.task._distance
    assert total == pytest.approx(start - y_end + 50.0 * np.exp(-y_end**2), rel=1e-9)


def test_leaving_the_domain_terminates_and_the_time_limit_truncates():
    env = suite.load("unicycle", "traveling_wave", task_kwargs={"random": 0, "time_limit": 2.0})
    step = env.reset()
    env.physics.set_pose(env.task.field.bounds.xmin + 0.01, 0.0, np.pi)  # facing out
    step = env.step(np.zeros(1))
    assert step.last() and step.discount == 0.0 and env.task.status == LEFT_DOMAIN
    step = env.reset()
    env.physics.set_pose(-5.0, 0.0, np.pi / 2)
    steps = 0
    while not step.last():
        step = env.step(np.zeros(1))
        steps += 1
    assert steps == 40 and step.discount == 1.0  # 2 T at dt = 0.05 T: truncated, not failed


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"omega": 0.0}, "turn rate Omega must be > 0"),
    ({"omega": float("nan")}, "turn rate Omega must be a finite number"),
    ({"speed": -0.25}, "swimming speed V must be > 0"),
    ({"dt": 0.0}, "decision step dt must be > 0"),  # once a ZeroDivisionError at the first step
    ({"dt": 5.0}, "at most one period"),
    ({"time_limit": 0.0}, "time limit must be > 0"),
])
def test_a_task_refuses_motion_and_timing_it_cannot_simulate(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        suite.load("unicycle", "traveling_wave", task_kwargs={"random": 0, **kwargs})


@pytest.mark.parametrize("domain", ["unicycle", "fish"])
@pytest.mark.parametrize(("action", "message"), [
    (np.zeros(3), "must have shape"), (np.array([]), "must have shape"),
    (np.full(2, np.nan), "must be finite"), ("left", "must be numbers"),
])
def test_an_action_of_the_wrong_shape_or_not_finite_is_refused_with_the_shape(domain, action,
                                                                             message):
    env = _load(domain, "traveling_wave")
    env.reset()
    shape = env.action_spec().shape
    if message == "must be finite":
        action = action[: int(np.prod(shape))]
    with pytest.raises(ParameterError, match=message) as error:
        env.step(action)
    assert message != "must have shape" or str(shape) in str(error.value)
