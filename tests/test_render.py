"""Offscreen rendering of suite rollouts (MuJoCo through EGL)."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from tasks import suite
from tasks.render import render_rollout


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
