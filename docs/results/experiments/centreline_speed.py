"""What kind of wake each is: the mean downstream speed on its centre line (results 11.10).

The stream runs toward -x (docs/science.md section 1.1), so the trail lies at x below the
source and the downstream speed is -u. Over
one stored cycle (200 instants), at 2, 4, 6 and 8 L behind the source on its line y = y_source,
a mean above the free stream U marks a jet (a thrust wake), below it a deficit (a drag wake).

    python docs/results/experiments/centreline_speed.py WAKE [WAKE ...]

Each WAKE is a catalogue name or a wake file; prints one line per wake. Seconds per wake.
"""

from __future__ import annotations

import sys

import numpy as np

from trailtrack.flows.named import build_field

DISTANCES = (2.0, 4.0, 6.0, 8.0)
"""Behind the source, in L."""
INSTANTS = 200
"""Instants of one cycle averaged over."""


def centreline_speed(name: str) -> np.ndarray:
    """The mean downstream speed, in U, at :data:`DISTANCES` behind ``name``'s source."""
    field = build_field(name)
    x0, y0 = field.source
    points = np.column_stack([x0 - np.array(DISTANCES), np.full(len(DISTANCES), y0)])
    times = np.arange(INSTANTS) * field.repeat_time / INSTANTS
    u = np.array([field.velocity(points, t).velocity[:, 0] for t in times])
    return -u.mean(axis=0) / field.free_stream


def main(names: list[str]) -> None:
    for name in names:
        speeds = centreline_speed(name)
        kind = "a jet" if speeds.mean() > 1.0 else "a deficit"
        print(f"{name}: " + " / ".join(f"{s:.2f}" for s in speeds) + " U at "
              + " / ".join(f"{d:g}" for d in DISTANCES) + f" L: {kind}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
