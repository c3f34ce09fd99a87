"""Two solvers' wakes of one recipe side by side (docs/validation.md): the force on the body over
the last lift periods and the time-mean speed on the centreline behind it.

    python docs/results/experiments/solver_comparison.py OUT.png WAKE WAKE [...]

Each WAKE is a wake file or a name (``trailtrack wake info`` names them); its label is the
solver its metadata records.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from trailtrack.flows.catalogue import open_wake
from trailtrack.flows.cfd.validate import centreline_speed

SPAN = 15.0
"""How much of the force record's end is drawn (L/U)."""


def main(out: Path, wakes: list[str]) -> None:
    fig, (drag_axis, lift_axis, mean_axis) = plt.subplots(3, 1, figsize=(8, 9))
    for name in wakes:
        wake = open_wake(name, generate=False)
        meta = wake.metadata
        label = f"{meta.get('solver', '?')} ({meta.get('cache_entry', name)})"
        series = meta["forces"]["series"]
        t = np.asarray(series["t"])
        late = t >= t[-1] - SPAN
        drag_axis.plot(t[late] - t[-1], np.asarray(series["drag_coefficient"])[late],
                       label=label)
        lift_axis.plot(t[late] - t[-1], np.asarray(series["lift_coefficient"])[late],
                       label=label)
        x = np.linspace(float(wake.x[0]), -0.5, 400)
        mean_axis.plot(-x, centreline_speed(wake, x), label=label)
    drag_axis.set(ylabel="C_D", title="force on the body (last 15 L/U of the run)")
    lift_axis.set(ylabel="C_L", xlabel="t - t_end (L/U)")
    mean_axis.axhline(0.0, color="grey", lw=0.5)
    mean_axis.set(xlabel="distance behind the rear point (L)",
                  ylabel="mean downstream speed / U", title="time-mean centreline speed")
    for axis in (drag_axis, lift_axis, mean_axis):
        axis.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
