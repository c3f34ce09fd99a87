"""Pictures of evaluation results: trajectories drawn over the signal field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from flows.base import Field
from tasks.evaluation import OUTCOMES, Evaluation

_OUTCOME_COLORS = {"success": "tab:green", "left-domain": "tab:red", "timeout": "tab:orange"}


def plot_trajectories(
    field: Field,
    quantity: str,
    evaluation: Evaluation,
    path: str | Path,
    title: str = "",
) -> None:
    """Draw the recorded paths of ``evaluation`` over ``quantity`` at t = 0; save a PNG.

    Each path is coloured by its outcome.
    """
    paths = evaluation.paths
    if paths is None:
        raise ValueError("the evaluation recorded no paths; run it with record_paths=True")
    sx, sy = field.source
    xs = paths[..., 0][np.isfinite(paths[..., 0])]
    ys = paths[..., 1][np.isfinite(paths[..., 1])]
    x_lo, x_hi = min(xs.min(), sx - 11.0) - 0.5, max(xs.max(), sx) + 1.0
    y_half = max(np.abs(ys - sy).max(), 3.0) + 0.5
    bounds = field.bounds
    x_lo, x_hi = max(x_lo, bounds.xmin), min(x_hi, bounds.xmax)
    y_lo, y_hi = max(sy - y_half, bounds.ymin), min(sy + y_half, bounds.ymax)
    gx, gy = np.meshgrid(np.linspace(x_lo, x_hi, 400), np.linspace(y_lo, y_hi, 200))
    values = field.sample(quantity, np.column_stack([gx.ravel(), gy.ravel()]), 0.0).value
    fig = Figure(figsize=(10, 10 * (y_hi - y_lo) / (x_hi - x_lo) + 1.5), layout="constrained")
    ax = fig.subplots()
    # Concentrations span decades (a puff's peak falls as r^-3): show them on a log scale.
    top = values.max()
    norm = LogNorm(top * 1e-4, top, clip=True) if values.min() >= 0 and top > 0 else None
    image = ax.imshow(values.reshape(gx.shape), origin="lower", extent=(x_lo, x_hi, y_lo, y_hi),
                      cmap="Blues", aspect="equal", norm=norm)
    fig.colorbar(image, ax=ax, shrink=0.8, label=f"{quantity} at t = 0")
    for i in range(paths.shape[1]):
        outcome = OUTCOMES[evaluation.outcome[i]]
        ax.plot(paths[:, i, 0], paths[:, i, 1], lw=0.9, color=_OUTCOME_COLORS[outcome])
        ax.plot(paths[0, i, 0], paths[0, i, 1], "o", ms=3, color="k")
    for outcome, color in _OUTCOME_COLORS.items():
        ax.plot([], [], color=color, label=outcome)
    ax.plot(sx, sy, marker="*", ms=14, color="gold", mec="k", ls="none", label="source")
    ax.axvline(sx, color="gold", lw=0.8, ls="--")
    ax.set(xlim=(x_lo, x_hi), ylim=(y_lo, y_hi), xlabel="x / L", ylabel="y / L", title=title)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    fig.savefig(path, dpi=130)
