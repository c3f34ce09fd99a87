"""Offscreen rollouts of a suite task as pictures: MP4, GIF, or the final frame as PNG.

Each frame paints the field onto the floor (a texture spanning the flow domain, refreshed every
frame: signed vorticity with a diverging colormap where the field has a flow, the sensed
quantity otherwise), draws the swimmer's recent path and its sensor sites, and looks down with
the tracking camera (or the fixed overview). Rendering is MuJoCo's, through EGL: on machines
without a GPU that is Mesa's software renderer, so shadows, reflections and multisampling are
off (its cost per frame: docs/notes/rendering.md).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import mujoco
import numpy as np
from dm_control.rl import control
from tqdm.auto import tqdm

from trailtrack.core.records import atomic_path
from trailtrack.core.validation import ParameterError

FORMATS = (".mp4", ".gif", ".png")


class FloorPainter:
    """Writes a field's quantity at flow time ``t`` into the floor's ``flow`` texture.

    A field that repeats (``field.repeat_time``) is painted once per phase and the texture
    reused: with ``phase_step`` given, flow times are rounded to the nearest multiple of it
    within the repeat, so a long rollout samples the field only over its first repeat.
    """

    def __init__(self, model: mujoco.MjModel, field, quantity: str,
                 phase_step: float | None = None):
        self.model, self.field, self.quantity = model, field, quantity
        repeat = field.repeat_time
        self.phases: int | None = None  # texture phases per repeat; None: paint every time
        if repeat == 0.0:
            self.phases = 1
        elif repeat is not None and phase_step is not None:
            self.phases = max(1, round(repeat / phase_step))
        self._textures: dict[int, np.ndarray] = {}
        tex = model.texture("flow")
        self.tex_id, self.adr = tex.id, int(model.tex_adr[tex.id])
        self.width, self.height = int(model.tex_width[tex.id]), int(model.tex_height[tex.id])
        self.channels = int(model.tex_nchannel[tex.id])
        b = field.bounds
        # texel centres over the domain; texture rows run from the plane's -y edge upward
        xs = b.xmin + (np.arange(self.width) + 0.5) * (b.xmax - b.xmin) / self.width
        ys = b.ymin + (np.arange(self.height) + 0.5) * (b.ymax - b.ymin) / self.height
        gx, gy = np.meshgrid(xs, ys)
        self.points = np.column_stack([gx.ravel(), gy.ravel()])
        self.signed = quantity == "vorticity" and field.has_velocity
        colormap = matplotlib.colormaps["RdBu_r" if self.signed else "viridis"]
        # a 256-entry lookup table, indexed per pixel (cheaper than calling the colormap)
        self.palette = (255 * colormap(np.linspace(0.0, 1.0, 256))).astype(np.uint8)
        self.palette = np.ascontiguousarray(self.palette[:, :self.channels])
        self.scale: float | None = None

    def values(self, t: float) -> np.ndarray:
        if self.signed:
            return self.field.velocity(self.points, t).vorticity
        return self.field.sample(self.quantity, self.points, t).value

    def paint(self, t: float) -> None:
        if self.phases is None:
            texels = self.texels(t)
        else:
            repeat = self.field.repeat_time
            phase = round(t % repeat / repeat * self.phases) % self.phases if repeat else 0
            texels = self._textures.get(phase)
            if texels is None:
                texels = self._textures[phase] = self.texels(phase * repeat / self.phases)
        self.model.tex_data[self.adr:self.adr + texels.size] = texels.ravel()

    def texels(self, t: float) -> np.ndarray:
        """The texture at flow time ``t``: (height, width, channels) bytes."""
        values = np.nan_to_num(self.values(t))
        if self.scale is None:  # fixed for the whole rollout, from its first frame
            self.scale = float(np.percentile(np.abs(values), 99)) or 1.0
        if self.signed:
            unit = 0.5 + 0.5 * np.clip(values / self.scale, -1.0, 1.0)
        else:
            low = float(values.min()) if values.min() < 0 else 0.0
            unit = np.clip((values - low) / (self.scale - low or 1.0), 0.0, 1.0)
        texels = self.palette[(255 * unit).astype(np.uint8)]
        return texels.reshape(self.height, self.width, self.channels)


def _add_path(scene: mujoco.MjvScene, path: list[tuple[float, float]]) -> None:
    """Draw the recent path as a line just above the floor, fading into the past (lines, not
    spheres: a software renderer draws a sphere's mesh at the cost of a whole frame's floor)."""
    points = [np.array([x, y, 0.02]) for x, y in path]
    for k in range(1, len(points)):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        fade = k / len(points)
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                            np.zeros(9), np.array([1.0, 0.95, 0.6, 0.3 + 0.7 * fade], np.float32))
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, 3.0, points[k - 1], points[k])
        scene.ngeom += 1


def render_rollout(env: control.Environment, act: Callable[[object], np.ndarray],
                   seconds: float, out: str | Path, *, quantity: str = "vorticity",
                   camera: str = "tracking", width: int = 640, height: int = 480,
                   fps: int = 20, progress: bool = True) -> dict:
    """Run ``env`` for ``seconds`` of simulated time (or to the episode's end) with the action
    ``act(timestep)`` and write the frames to ``out`` (``.mp4``, ``.gif`` or ``.png``: the
    final frame), played at ``fps``: a frame every ``1 / fps`` of simulated time, or every
    control step where that is longer (then the video runs faster than real time). Returns the
    run's figures (frames, status, wall time per frame)."""
    import time

    import imageio.v2 as imageio

    out = Path(out)
    if out.suffix not in FORMATS:
        raise ParameterError(f"--out must end in one of {', '.join(FORMATS)} (got {out.name})")
    if seconds <= 0:
        raise ParameterError(f"seconds must be positive (got {seconds})")
    physics, task = env.physics, env.task
    model = physics.model.ptr
    every = max(1, round(1.0 / (fps * env.control_timestep())))
    frame_interval = every * env.control_timestep()
    repeat = task.field.repeat_time
    # reuse floor textures once the rollout shows the field's repeat at least twice, at phases
    # half a frame apart (the field is shown at most a quarter frame early or late)
    reuse = repeat is not None and 2 * repeat <= seconds
    painter = FloorPainter(model, task.field, quantity, frame_interval / 2 if reuse else None)
    renderer = mujoco.Renderer(model, height, width)
    option = mujoco.MjvOption()
    option.sitegroup[:] = 1
    frames, path = [], []
    timestep = env.reset()
    steps = round(seconds / env.control_timestep())
    render_s = 0.0
    for k in tqdm(range(steps), desc="render", unit="step", disable=not progress):
        if k % every == 0:
            start = time.perf_counter()
            painter.paint(task.flow_time(physics))
            renderer.update_scene(physics.data.ptr, camera=camera, scene_option=option)
            # the Renderer keeps its GPU context private; the texture must be re-uploaded
            mujoco.mjr_uploadTexture(model, renderer._mjr_context, painter.tex_id)
            _add_path(renderer.scene, path[-200:])
            frames.append(renderer.render().copy())
            render_s += time.perf_counter() - start
        timestep = env.step(act(timestep))
        path.append(task.centre(physics))
        if timestep.last():
            break
    renderer.close()
    with atomic_path(out, suffix=out.suffix) as tmp:
        if out.suffix == ".png":
            imageio.imwrite(tmp, frames[-1], format="png")
        elif out.suffix == ".gif":
            imageio.mimsave(tmp, frames, format="gif", duration=1.0 / fps, loop=0)
        else:
            imageio.mimsave(tmp, frames, format="mp4", fps=fps, macro_block_size=1)
    return {"frames": len(frames), "status": int(task.status),
            "render_ms_per_frame": 1e3 * render_s / max(len(frames), 1), "out": str(out)}
