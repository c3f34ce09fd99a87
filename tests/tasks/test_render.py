"""Offscreen rendering of suite rollouts (MuJoCo through EGL)."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from trailtrack.tasks import suite
from trailtrack.tasks.render import FloorPainter, render_rollout


@pytest.mark.parametrize(("domain", "task"), [("unicycle", "wake"), ("fish", "traveling_wave")])
def test_rollout_frames_show_the_field_and_move(domain, task, tmp_path):
    env = suite.load(domain, task, task_kwargs={"random": 2, "offsets": (-0.25,)})

    def act(timestep):
        return np.zeros(env.action_spec().shape)

    out = tmp_path / "rollout.gif"
    figures = render_rollout(env, act, 2.0, out, fps=10, progress=False)
    frames = np.asarray(imageio.mimread(out))
    assert frames.shape[0] == figures["frames"] >= 5
    assert frames.shape[1:3] == (480, 640)
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert first.std() > 5.0  # not blank: the field, the body and its path
    assert np.abs(last - first).mean() > 0.5  # the scene changes between frames
    png = tmp_path / "final.png"
    render_rollout(env, act, 0.2, png, progress=False)
    assert imageio.imread(png).shape == (480, 640, 3)


def test_floor_reuses_a_repeating_field_exactly_at_its_phases():
    env = suite.load("unicycle", "traveling_wave", task_kwargs={"random": 0})
    model, field = env.physics.model.ptr, env.task.field
    period = field.repeat_time
    reusing = FloorPainter(model, field, "speed", phase_step=period / 10)
    direct = FloorPainter(model, field, "speed")
    tex = model.texture("flow")
    size = int(model.tex_width[tex.id] * model.tex_height[tex.id] * model.tex_nchannel[tex.id])

    def texture() -> np.ndarray:
        return model.tex_data[reusing.adr:reusing.adr + size].copy()

    direct.paint(0.0)  # fixes the colour scale from the same first frame as ``reusing``
    reusing.paint(0.0)
    reusing.paint(0.3 * period)
    at_phase = texture()
    direct.paint(0.3 * period)
    assert np.array_equal(at_phase, texture())
    reusing.paint(3.3 * period)  # three repeats later: the stored texture
    assert np.array_equal(at_phase, texture())
    assert len(reusing._textures) == 2
    direct.paint(0.35 * period)  # between phases the field moves on
    assert not np.array_equal(at_phase, texture())
    plume = suite.load("unicycle", "turbulent_plume", task_kwargs={"random": 0}).task.field
    assert plume.repeat_time is None
    assert FloorPainter(model, plume, "odor", phase_step=0.1).phases is None


def test_each_frame_carries_its_colour_bar_time_and_stream_direction():
    from trailtrack.tasks.render import Legend

    env = suite.load("unicycle", "wake", task_kwargs={"random": 0})
    painter = FloorPainter(env.physics.model.ptr, env.task.field, "vorticity")
    painter.texels(0.0)  # fixes the scale and the palette, as the first painted frame does
    assert painter.signed and -painter.limits[0] == painter.limits[1] > 0
    legend = Legend(painter, env.task.field.period, 640, 480)
    blank = np.full((480, 640, 3), 128, np.uint8)
    early, late = legend.draw(blank.copy(), 0.0), legend.draw(blank.copy(), 3.7)
    # the bar's top and bottom rows are the palette's ends: red above, blue below
    bar = early[:, 600:640].astype(int)
    reddest = np.unravel_index(np.argmax(bar[..., 0] - bar[..., 2]), bar.shape[:2])[0]
    bluest = np.unravel_index(np.argmax(bar[..., 2] - bar[..., 0]), bar.shape[:2])[0]
    assert reddest < bluest
    assert not np.array_equal(early[:40, :120], late[:40, :120])  # the time stamp moves on
    assert np.array_equal(early[200:400, 100:500], blank[200:400, 100:500])  # the view is clear
    assert (early[440:, :200] != 128).any()  # the stream's arrow


@pytest.mark.parametrize("agent", ["fish", "unicycle"])
def test_a_rendered_episode_lasts_the_seconds_asked_for_in_the_wake(agent, tmp_path):
    """The episode's time limit follows from ``seconds`` (the fish's 2 ms steps in the wake's
    period once made a fixed long limit of too many decisions)."""
    from trailtrack.train.policy import render_episode

    out = tmp_path / "final.png"
    figures = render_episode(agent, "default", out, seconds=0.5, progress=False)
    assert out.exists() and figures["status"] == -1  # still swimming when the seconds ran out
    env = suite.load(agent, "wake", task_kwargs={"random": 0})
    steps = round(0.5 / env.control_timestep())
    every = max(1, round(1.0 / (20 * env.control_timestep())))  # a frame each 1/20 s or step
    assert figures["frames"] == -(-steps // every)  # every step of the 0.5 s ran


def _reds_and_blues(frame: np.ndarray) -> tuple[int, int]:
    rgb = frame.astype(int)
    red = (rgb[..., 0] > rgb[..., 2] + 60).sum()
    blue = (rgb[..., 2] > rgb[..., 0] + 60).sum()
    return int(red), int(blue)


def test_physics_render_and_gymnasium_render_paint_the_field_with_its_colour_bar():
    """Every render of a task shows the field (signed vorticity in a wake: red and blue on the
    floor) and its legend, as ``trailtrack render`` does; depth renders are MuJoCo's own."""
    import gymnasium

    import trailtrack  # noqa: F401 - registers the ids

    env = suite.load("unicycle", "wake", task_kwargs={"random": 0})
    env.reset()
    frame = env.physics.render(240, 320, camera_id="overview")
    red, blue = _reds_and_blues(frame)
    assert red > 500 and blue > 500  # the vortices of both signs
    assert env.physics.render(240, 320, camera_id="overview", depth=True).ndim == 2
    gym_env = gymnasium.make("trailtrack/Fish-Wake-v0", render_mode="rgb_array")
    gym_env.reset(seed=0)
    shown = gym_env.render()
    red, blue = _reds_and_blues(shown)
    assert red > 500 and blue > 500
    bar = shown[46:198, 624:630].astype(int)  # the colour bar, top right: red above blue
    assert (bar[:10, :, 0] > bar[:10, :, 2] + 60).all()
    assert (bar[-10:, :, 2] > bar[-10:, :, 0] + 60).all()
    gym_env.close()
