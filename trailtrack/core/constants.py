"""The model's shared constants (docs/science.md sections 3 and 5), defined once.

Lengths are in body lengths L, speeds in free-stream units U, times in the field's period T
unless a name says otherwise.
"""

from __future__ import annotations

OMEGA = 3.0
"""Maximum turn rate Omega of the unicycle, in U/L."""
SPEED = 0.25
"""Swimming speed V of the unicycle, in U."""
DT = 0.05
"""Decision (control) step of the unicycle, in periods T."""
TIME_LIMIT = 200.0
"""Time limit of an evaluation trial or suite episode, in periods T."""

START_X = (1.0, 9.8)
"""Where episodes start streamwise: this far downstream of the source, in L (the protocol grid's
span: 45 points 0.2 L apart from 1 L)."""
START_Y = 1.6
"""Where episodes start across the stream: within this distance of the source, in L."""

FISH_CONTROL_TIMESTEP = 0.02
"""Control step of the MuJoCo fish, in time units (a whole number of its 2 ms physics steps)."""
FISH_HEADING_WINDOW = 0.5
"""Time over which the fish's sensing heading is averaged (one gait cycle at 2 Hz), in time
units."""
RENDER_FORMATS = (".mp4", ".gif", ".png")
"""The files a rollout renders to: a video, an animation, or its final frame."""
