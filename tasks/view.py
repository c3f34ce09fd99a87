"""What a task's cameras show: the field painted on the floor, at the episode's flow time, with
its colour bar, the time and the stream's direction, whoever renders (``physics.render()``,
Gymnasium's ``env.render()``, ``trailtrack render``): the painter and legend of
:mod:`tasks.render`, imported when a frame is first rendered."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
from dm_control.mujoco import engine

__all__ = ["FieldView"]


class FieldView(engine.Physics):
    """A Physics whose RGB renders show the field its task follows (:meth:`show_field`);
    depth and segmentation renders are MuJoCo's own."""

    _shown = None  # (field, quantity, flow time) once a task shows its field
    _painting = None  # (painter, {(width, height): legend}), made at the first render

    def show_field(self, field, quantity: str, flow_time: Callable[[], float]) -> None:
        """Paint ``field`` (signed vorticity where it has a flow, else ``quantity``) at the
        flow time ``flow_time()`` in every render from now on."""
        if self._shown is None or self._shown[0] is not field:
            self._painting = None
        self._shown = (field, quantity, flow_time)

    def render(self, height=240, width=320, camera_id=-1, overlays=(), depth=False,
               segmentation=False, **kwargs):
        if self._shown is None or depth or segmentation:
            return super().render(height, width, camera_id, overlays, depth, segmentation,
                                  **kwargs)
        from trailtrack.tasks.render import FloorPainter, Legend

        field, quantity, flow_time = self._shown
        if self._painting is None:
            shown = "vorticity" if field.has_velocity else quantity
            self._painting = (FloorPainter(self.model.ptr, field, shown), {})
        painter, legends = self._painting
        t = flow_time()
        painter.paint(t)
        contexts = self.contexts
        with contexts.gl.make_current() as ctx:
            ctx.call(mujoco.mjr_uploadTexture, self.model.ptr, contexts.mujoco.ptr,
                     painter.tex_id)
        frame = super().render(height, width, camera_id, overlays, depth, segmentation,
                               **kwargs)
        legend = legends.get((width, height))
        if legend is None:
            legend = legends[width, height] = Legend(painter, field.period, width, height)
        return legend.draw(frame, t)
