"""Controller design for articulated swimmers: the physics of the fish's settings in the wave,
a user's four-link swimmer, resuming, the command, and clear errors for bad models."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner

from trailtrack.analysis.fish_design import AXES, fish_design, grid_of, markdown, plot
from trailtrack.cli import main
from trailtrack.core.validation import ParameterError
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.models import MODELS_DIR, THREE_LINK_FISH, check_swimmer, fish_model, load_swimmer
from trailtrack.swimmer.fish import Gait, LinkForces

FOUR_LINK = MODELS_DIR / "four_link_swimmer.xml"
FOUR_JOINTS = ("neck", "waist", "peduncle")


def _cells(record: dict) -> dict:
    return {tuple(c[a] for a in AXES): c for c in record["cells"]}


def test_in_the_wave_the_gait_swims_and_a_sensor_behind_the_centre_tracks(tmp_path):
    """Thrust needs the gait or the steering; steering needs the sensor; and, as for the
    unicycle (docs/science.md section 6), a sensor behind the centre makes swimming up the wave
    stable."""
    path = tmp_path / "fish-design.json"
    record = fish_design("traveling-wave", gains=(0.0, 0.8), amplitudes=(0.0, 0.5),
                         frequencies=(2.0,), offsets=(-0.25, 0.25), trials=32,
                         time_limit=60.0, workers=2, path=path, progress=False)
    cells = _cells(record)
    assert len(cells) == 8 and all(c["agent_steps"] > 0 for c in cells.values())
    for offset in (-0.25, 0.25):  # no gait, no steering: nothing moves the body
        still = cells[(0.0, 0.0, 2.0, offset)]
        assert still["success_rate"] == 0.0 and still["mean_speed"] < 1e-9, still
    blind = [cells[(0.0, 0.5, 2.0, o)] for o in (-0.25, 0.25)]  # K = 0: the sensor is unread
    assert {k: v for k, v in blind[0].items() if k != "offset_L"} == \
        {k: v for k, v in blind[1].items() if k != "offset_L"}
    assert blind[0]["mean_speed"] > 0.15  # measured 0.24 L/U: the gait alone swims
    behind, ahead = cells[(0.8, 0.5, 2.0, -0.25)], cells[(0.8, 0.5, 2.0, 0.25)]
    assert behind["success_rate"] > 0.85, behind  # measured 0.91
    assert ahead["success_rate"] < 0.5, ahead  # measured 0.25-0.3: downstream is stable
    assert behind["success_rate"] > blind[0]["success_rate"] + 0.3  # steering, not luck
    # without the gait the turning bias alone, flipping as the wave passes the sensor, beats
    # the body like a tail (the rule's own propulsion), but far slower than the gait
    unpowered = cells[(0.8, 0.0, 2.0, -0.25)]
    assert 0.0 < unpowered["mean_speed"] < 0.5 * behind["mean_speed"], unpowered
    best = record["recommended"]
    assert tuple(best[a] for a in AXES) == (0.8, 0.5, 2.0, -0.25)
    saved = json.loads(path.read_text())
    assert saved["recommended"] == best and saved["cells"] == record["cells"]
    p = saved["parameters"]
    for key in ("field", "swimmer", "strategy", "quantity", "reading", "gains", "amplitudes",
                "frequencies", "offsets_L", "gait_lag", "bias_tau", "trials",
                "time_limit_periods", "control_timestep", "forcing", "seed"):
        assert key in p, key
    assert grid_of(record, "success_rate", "gain", "offset_L", best).shape == (2, 2)
    assert markdown(record).count("\n") == 9 and "recommended" in markdown(record)
    plot(record, tmp_path / "fish-design.png")
    assert (tmp_path / "fish-design.png").stat().st_size > 20_000


def test_an_interrupted_study_resumes_without_recomputing(tmp_path, monkeypatch):
    import trailtrack.analysis.fish_design as study

    path = tmp_path / "fish-design.json"
    settings = dict(gains=(0.4, 0.8), amplitudes=(0.5,), frequencies=(2.0,),
                    offsets=(-0.25, 0.25), trials=6, time_limit=2.0, workers=1, path=path,
                    progress=False)
    real, ran = study._run_cells, []

    def killed_after_one_batch(job, cells):
        if ran:
            raise KeyboardInterrupt
        ran.append([c["gain"] for c in cells])
        return real(job, cells)

    monkeypatch.setattr(study, "_run_cells", killed_after_one_batch)
    with pytest.raises(KeyboardInterrupt):
        fish_design("traveling-wave", **settings)
    assert [c["gain"] for c in json.loads(path.read_text())["cells"]] == [0.4, 0.4]

    def counted(job, cells):
        ran.append([c["gain"] for c in cells])
        return real(job, cells)

    monkeypatch.setattr(study, "_run_cells", counted)
    record = fish_design("traveling-wave", **settings)
    assert ran == [[0.4, 0.4], [0.8, 0.8]]  # only the missing batch ran
    assert len(record["cells"]) == 4

    def not_again(job, cells):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr(study, "_run_cells", not_again)
    again = fish_design("traveling-wave", **settings)
    assert again["cells"] == record["cells"] == json.loads(path.read_text())["cells"]


def _straight_swim(swimmer, gait: Gait, seconds: float = 10.0) -> float:
    """Speed along the mean heading over the last ``seconds - 4`` of a gait in still water."""
    wave = TravelingWave()
    model = swimmer.school(1, 0.0, wave.bounds.as_tuple(), wave.source)
    data = mujoco.MjData(model)
    forces = LinkForces(model)
    still = np.zeros((forces.geoms.size, 3))
    mujoco.mj_forward(model, data)
    path = []
    for _ in range(round(seconds / model.opt.timestep)):
        data.ctrl[:] = gait.targets(data.time)
        forces.apply(data, still)
        mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)
        path.append(data.qpos[:3].copy())
    steady = np.array(path)[round(4.0 / model.opt.timestep):]
    heading = np.arctan2(np.sin(steady[:, 2]).mean(), np.cos(steady[:, 2]).mean())
    shift = steady[-1, :2] - steady[0, :2]
    return float(shift @ [np.cos(heading), np.sin(heading)]) / (seconds - 4.0)


def test_a_users_four_link_swimmer_swims_head_first_and_tracks_the_wave(tmp_path):
    swimmer = load_swimmer(FOUR_LINK, "lateral_line", FOUR_JOINTS)
    assert swimmer.root == "trunk"
    forward = _straight_swim(swimmer, Gait(0.5, 2.0, joints=3))
    assert 0.15 < forward < 0.45, forward  # measured 0.28 L per unit time
    assert _straight_swim(swimmer, Gait(0.5, 2.0, lag=-np.pi / 2, joints=3)) < -0.1
    assert abs(_straight_swim(swimmer, Gait(0.0, 2.0, joints=3))) < 1e-12
    record = fish_design("traveling-wave", gains=(0.8,), amplitudes=(0.5,), frequencies=(2.0,),
                         offsets=(-0.25, 0.25), trials=32, time_limit=60.0, model=FOUR_LINK,
                         sensor_site="lateral_line", joints=FOUR_JOINTS, workers=2,
                         path=tmp_path / "four.json", progress=False)
    behind, ahead = (_cells(record)[(0.8, 0.5, 2.0, o)] for o in (-0.25, 0.25))
    assert behind["success_rate"] > 0.85 and ahead["success_rate"] < 0.5, (behind, ahead)
    body = record["parameters"]["swimmer"]
    assert body["joints"] == list(FOUR_JOINTS) and body["sensor_site"] == "lateral_line"
    assert Path(body["model_file"]) == FOUR_LINK.resolve() and len(body["sha256"]) == 64
    # the sensor site is moved along the straight body's axis: l ahead of the trunk's origin
    model = swimmer.school(2, -0.3, (-1, 1, -1, 1), (0, 0))
    np.testing.assert_allclose(model.site("fish1/lateral_line").pos, [-0.3, 0.0, 0.06])


def test_the_gait_drives_any_number_of_joints_and_the_fish_passes_the_model_checks():
    gait = Gait(0.5, 2.0, lag=0.3, joints=3)
    targets = gait.targets(0.1, np.array([0.0, 0.2]))
    assert targets.shape == (2, 3)
    np.testing.assert_allclose(targets[0], 0.5 * np.sin(2 * np.pi * 0.2 - 0.3 * np.arange(3)))
    np.testing.assert_allclose(targets[1] - targets[0], 0.2)
    assert Gait().joints == 2 and Gait().targets(0.3).shape == (2,)
    wave = TravelingWave()
    fish = mujoco.MjModel.from_xml_string(fish_model((0.0,), wave.bounds.as_tuple(),
                                                     wave.source))
    assert check_swimmer(fish, "sensor_0", THREE_LINK_FISH.joints) == THREE_LINK_FISH.root
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer.fish import BraitenbergGait
    from trailtrack.swimmer.sensors import Sensor

    with pytest.raises(ParameterError, match="the gait drives 3 joints, the swimmer has 2"):
        evaluate_fish(wave, Sensor(), BraitenbergGait(1, gait), protocol_trials(wave).take(
            np.arange(2)), progress=False)


def _variant(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    text = FOUR_LINK.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "variant.xml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("edits", "site", "joints", "message"), [
    ((), "nope", FOUR_JOINTS, "has no site 'nope'; its sites: lateral_line"),
    ((), "lateral_line", ("neck", "fin"), "has no joint 'fin'; its joints: x, y, heading"),
    ((), "lateral_line", ("peduncle", "waist", "neck"), "list the joints from head to tail"),
    ((), "lateral_line", ("neck", "neck"), "each once"),
    ((), "lateral_line", ("heading", "neck"), "'heading' must be a hinge about z between"),
    ((('<joint name="waist" class="spine" axis="0 0 -1"/>',
       '<joint name="waist" class="spine" axis="0 0 1"/>'),), "lateral_line", FOUR_JOINTS,
     "joint 'waist' must bend the body to its left"),
    ((('gravity="0 0 0" ', ''),), "lateral_line", FOUR_JOINTS, "switch gravity off"),
    ((('density="0" viscosity="0"', 'density="1" viscosity="0"'),), "lateral_line",
     FOUR_JOINTS, "fluid model off"),
    ((('<flag contact="disable"/>', ''), ('contype="0" conaffinity="0" ', '')),
     "lateral_line", FOUR_JOINTS, "disable contacts"),
    ((('<position name="waist" joint="waist"/>', ''),), "lateral_line", FOUR_JOINTS,
     "joint 'waist' needs one position actuator"),
    ((('fluidshape="ellipsoid"', 'fluidshape="none"'),), "lateral_line", FOUR_JOINTS,
     "interacts with the water"),
    ((('<joint name="y" type="slide" axis="0 1 0"/>', ''),), "lateral_line", FOUR_JOINTS,
     "a slide along x, a slide along y and a hinge about z"),
    ((('<body name="trunk">', '<body name="trunk" euler="0 0 0.5">'),), "lateral_line",
     FOUR_JOINTS, "must be unrotated"),
    ((('</mujoco>', ''),), "lateral_line", FOUR_JOINTS, "cannot read the swimmer model"),
    ((('joint="waist"/>', 'joint="spine"/>'),), "lateral_line", FOUR_JOINTS,
     "cannot compile the swimmer model .*unknown transmission target 'spine'"),
])
def test_bad_models_sites_and_joints_are_refused_clearly(tmp_path, edits, site, joints,
                                                         message):
    path = _variant(tmp_path, *edits) if edits else FOUR_LINK
    with pytest.raises(ParameterError, match=message):
        load_swimmer(path, site, joints)


def test_the_design_command_runs_the_fish_study_resumes_and_refuses_bad_input(tmp_path,
                                                                              monkeypatch):
    out = tmp_path / "design"
    args = ["design", "--agent", "fish", "--model", str(FOUR_LINK), "--sensor-site",
            "lateral_line", "--joints", "neck, waist, peduncle", "--gains", "0.8",
            "--amplitudes", "0.5", "--frequencies", "2", "--offsets", "-0.25,0.25", "--trials",
            "6", "--time-limit", "2", "--workers", "1", "--out", str(out), "--no-progress"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "recommended: K = 0.8" in result.output and "| 0.8 | 0.5 | 2 | -0.25 |" in \
        result.output
    saved = json.loads((out / "fish-design.json").read_text())
    assert len(saved["cells"]) == 2 and saved["parameters"]["swimmer"]["joints"] == \
        list(FOUR_JOINTS)
    assert (out / "fish-design.png").stat().st_size > 20_000

    def not_again(job, cells):
        raise AssertionError("a finished cell was computed again")

    monkeypatch.setattr("trailtrack.analysis.fish_design._run_cells", not_again)
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0, again.output
    assert json.loads((out / "fish-design.json").read_text())["cells"] == saved["cells"]
    for bad, message in (
            (["--sensor-site", "fin"], "has no site 'fin'"),
            (["--joints", "neck,tail"], "has no joint 'tail'"),
            (["--length", "1"], "--length: not an option of --agent fish")):
        wrong = CliRunner().invoke(main, args + bad)
        assert wrong.exit_code == 2 and message in wrong.output, wrong.output
    lone = CliRunner().invoke(main, ["design", "--agent", "fish", "--sensor-site", "x",
                                     "--out", str(out)])
    assert lone.exit_code == 2 and "go with a model file" in lone.output
    unicycle = CliRunner().invoke(main, ["design", "--gains", "0.8"])
    assert unicycle.exit_code == 2 and "not an option of --agent unicycle" in unicycle.output
