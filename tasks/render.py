"""Offscreen rollouts of a suite task as pictures: MP4, GIF, or the final frame as PNG.

Each frame paints the field onto the floor (a texture spanning the flow domain, refreshed every
frame: signed vorticity with a diverging colormap where the field has a flow, the sensed
quantity otherwise), draws the swimmer's recent path and a line from its centre to each sensor
site (a ring around it in the overview), looks down with the tracking camera (or the fixed
overview), and writes over the picture a colour bar with the quantity and its scale, the time
in periods and an arrow along the free stream. Rendering is MuJoCo's, through EGL: on machines
without a GPU that is Mesa's software renderer, so shadows, reflections and multisampling are
off (its cost per frame: docs/notes/rendering.md).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from pathlib import Path

import matplotlib
import mujoco
import numpy as np
from dm_control.rl import control
from tqdm.auto import tqdm

from trailtrack.core.constants import RENDER_FORMATS
from trailtrack.core.records import atomic_path
from trailtrack.core.validation import output_file, positive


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
        self.from_flow = quantity == "vorticity" and field.has_velocity
        self.signed = self.from_flow
        """Whether the palette is diverging and symmetric about zero: for signed vorticity,
        and for any quantity the first frame shows with both signs."""
        self.palette = self._palette("RdBu_r")
        self.scale: float | None = None
        self.limits = (0.0, 1.0)
        """The values at the ends of the palette (fixed by the first frame painted)."""

    def _palette(self, name: str) -> np.ndarray:
        """A 256-entry lookup table, indexed per pixel (cheaper than calling the colormap)."""
        palette = (255 * matplotlib.colormaps[name](np.linspace(0.0, 1.0, 256))).astype(np.uint8)
        return np.ascontiguousarray(palette[:, :self.channels])

    @property
    def label(self) -> str:
        return "signed vorticity (U/L)" if self.from_flow else self.quantity

    def values(self, t: float) -> np.ndarray:
        if self.from_flow:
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
            self.signed = self.from_flow or values.min() < 0.0 < values.max()
            self.palette = self._palette("RdBu_r" if self.signed else "viridis")
            low = -self.scale if self.signed else min(float(values.min()), 0.0)
            self.limits = (low, self.scale)
        low, high = self.limits
        if self.signed:
            unit = 0.5 + 0.5 * np.clip(values / self.scale, -1.0, 1.0)
        else:
            unit = np.clip((values - low) / (high - low or 1.0), 0.0, 1.0)
        texels = self.palette[(255 * unit).astype(np.uint8)]
        return texels.reshape(self.height, self.width, self.channels)


def _add_path(scene: mujoco.MjvScene, path: list[tuple[float, float]]) -> None:
    """Draw the recent path as a line just above the floor, fading into the past (lines, not
    spheres: a software renderer draws a sphere's mesh at the cost of a whole frame's floor)."""
    points = [np.array([x, y, 0.02]) for x, y in path]
    for k in range(1, len(points)):
        fade = k / len(points)
        _add_line(scene, points[k - 1], points[k], (1.0, 0.95, 0.6, 0.3 + 0.7 * fade))


class Legend:
    """What each frame says about itself, drawn over it: a colour bar with the painted
    quantity and the values at its ends, the flow time in periods T, and an arrow along the
    free stream (toward -x, to the left in both cameras; "downstream" in a field without a
    flow)."""

    def __init__(self, painter: FloorPainter, period: float, width: int, height: int):
        from PIL import ImageFont

        self.painter, self.period = painter, period
        self.stream = "free stream U" if painter.field.has_velocity else "downstream"
        self.size = (width, height)
        self.font = ImageFont.load_default(size=max(11, height // 36))

    def _text(self, draw, xy, text: str, anchor: str) -> None:
        """Dark text on a light box, readable over the floor and over the void around it."""
        box = draw.textbbox(xy, text, font=self.font, anchor=anchor)
        draw.rectangle((box[0] - 2, box[1] - 2, box[2] + 2, box[3] + 2), fill=(245, 245, 245))
        draw.text(xy, text, fill=(20, 20, 20), font=self.font, anchor=anchor)

    def draw(self, frame: np.ndarray, t: float) -> np.ndarray:
        from PIL import Image, ImageDraw

        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        width, height = self.size
        pad = max(6, height // 60)
        # the colour bar: the floor's palette from its low end (bottom) to its high end (top)
        bar_w, bar_h = max(8, width // 64), height // 3
        x0, y0 = width - pad - bar_w, 2 * pad + 2 * self.font.size  # below the title
        rows = np.linspace(255, 0, bar_h).astype(int)
        strip = np.repeat(self.painter.palette[rows][:, None, :3], bar_w, axis=1)
        image.paste(Image.fromarray(np.ascontiguousarray(strip)), (x0, y0))
        draw.rectangle((x0, y0, x0 + bar_w - 1, y0 + bar_h - 1), outline=(40, 40, 40))
        low, high = self.painter.limits
        for value, y in ((high, y0), (0.5 * (low + high), y0 + bar_h // 2),
                         (low, y0 + bar_h - 1)):
            self._text(draw, (x0 - 6, y), f"{value:.3g}", "rm")
        self._text(draw, (width - pad, pad), self.painter.label, "rt")
        # the time, and the free stream's direction
        self._text(draw, (pad, pad), f"t = {t / self.period:.2f} T", "lt")
        ax, ay, length = pad, height - 2 * pad, width // 10
        self._text(draw, (ax + length + 6, ay), self.stream, "lm")
        draw.rectangle((ax - 2, ay - 7, ax + length + 2, ay + 7), fill=(245, 245, 245))
        draw.line((ax + length, ay, ax, ay), fill=(20, 20, 20), width=2)
        draw.polygon(((ax, ay), (ax + 8, ay - 5), (ax + 8, ay + 5)), fill=(20, 20, 20))
        return np.asarray(image)


def _add_line(scene: mujoco.MjvScene, a, b, rgba, width: float = 3.0) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                        np.zeros(9), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, np.asarray(a, float),
                         np.asarray(b, float))
    scene.ngeom += 1


def _add_body_marks(scene: mujoco.MjvScene, centre, sensors: np.ndarray,
                    ring: float | None) -> None:
    """A thin line from the body's centre to each sensor site (the sensors sit on the body's
    axis, some way off it), and with ``ring`` a circle of that radius around the body: in the
    overview, where the body itself is a few pixels, it shows where the swimmer is."""
    z = 0.03
    c = np.array([centre[0], centre[1], z])
    for x, y in sensors:
        _add_line(scene, c, (x, y, z), (0.95, 0.2, 0.2, 0.9), 2.0)
    if ring:
        angles = np.linspace(0.0, 2 * np.pi, 33)
        points = c + ring * np.column_stack([np.cos(angles), np.sin(angles), 0 * angles])
        for a, b in itertools.pairwise(points):
            _add_line(scene, a, b, (1.0, 0.85, 0.1, 1.0), 4.0)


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
    output_file("out", out, RENDER_FORMATS)
    positive("seconds", seconds)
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
    legend = Legend(painter, task.field.period, width, height)
    ring = 0.6 if camera == "overview" else None  # L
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
            _add_body_marks(renderer.scene, task.centre(physics),
                            task.sensor_frames(physics)[0], ring)
            frames.append(legend.draw(renderer.render(), task.flow_time(physics)))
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
