"""Pictures of evaluation results: trajectories drawn over the signal field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from trailtrack.core.records import atomic_path
from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import Evaluation
from trailtrack.dynamics.evaluation3d import Evaluation3D
from trailtrack.dynamics.rules import OUTCOMES
from trailtrack.flows.base import Field
from trailtrack.flows.volume import VolumeField

OUTCOME_COLORS = {"success": "tab:green", "left-domain": "tab:red", "timeout": "tab:orange"}


def colour_scale(field: Field, quantity: str, values: np.ndarray):
    """How ``values`` of ``quantity`` are coloured so the field's structure shows: ``(cmap,
    norm, label)``. Concentrations on a log scale (a puff's peak falls as r^-3); a signed
    quantity symmetric about zero; a wake's flow speed symmetric about the free stream (the
    deficit and the jet on either side of it); anything else over its 1-99 % range."""
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 1.0
    if quantity == "odor" and top > 0:
        return "Blues", LogNorm(top * 1e-4, top, clip=True), "odor (log scale)"
    if quantity == "speed" and field.has_velocity:
        centre = abs(float(field.free_stream))
        half = float(np.percentile(np.abs(finite - centre), 99)) or 1.0
        return "RdBu_r", Normalize(centre - half, centre + half), \
            f"speed (free stream {centre:g} U white)"
    if finite.size and finite.min() < 0 < finite.max():
        half = float(np.percentile(np.abs(finite), 99)) or 1.0
        return "RdBu_r", Normalize(-half, half), quantity
    low, high = np.percentile(finite, [1, 99]) if finite.size else (0.0, 1.0)
    return "viridis", Normalize(low, high if high > low else low + 1.0), quantity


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
    cmap, norm, label = colour_scale(field, quantity, values)
    image = ax.imshow(values.reshape(gx.shape), origin="lower", extent=(x_lo, x_hi, y_lo, y_hi),
                      cmap=cmap, aspect="equal", norm=norm)
    fig.colorbar(image, ax=ax, shrink=0.8, label=f"{label} at t = 0")
    for i in range(paths.shape[1]):
        outcome = OUTCOMES[evaluation.outcome[i]]
        ax.plot(paths[:, i, 0], paths[:, i, 1], lw=0.9, color=OUTCOME_COLORS[outcome])
        ax.plot(paths[0, i, 0], paths[0, i, 1], "o", ms=3, color="k")
    for outcome, color in OUTCOME_COLORS.items():
        ax.plot([], [], color=color, label=outcome)
    ax.plot(sx, sy, marker="*", ms=14, color="gold", mec="k", ls="none", label="source")
    ax.axvline(sx, color="gold", lw=0.8, ls="--")
    ax.set(xlim=(x_lo, x_hi), ylim=(y_lo, y_hi), xlabel="x / L", ylabel="y / L", title=title)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    with atomic_path(path, suffix=".png") as tmp:  # atomically, making its folder
        fig.savefig(tmp, format="png", dpi=130)


_PANELS = (("vorticity", "RdBu_r"), ("speed", "viridis"), ("pressure", "PuOr_r"),
           ("odor", "Blues"))


def plot_wake_frame(wake: Field, t: float, path: str | Path, title: str = "") -> None:
    """Each quantity of ``wake`` at time ``t`` over its domain, with its signal along the line
    through the source beneath its panel; save a PNG."""
    b = wake.bounds
    sx, sy = wake.source
    nx, ny = 480, max(int(480 * (b.ymax - b.ymin) / (b.xmax - b.xmin)), 60)
    gx, gy = np.meshgrid(np.linspace(b.xmin, b.xmax, nx), np.linspace(b.ymin, b.ymax, ny))
    line_x = np.linspace(b.xmin, b.xmax, 800)
    line = np.column_stack([line_x, np.full_like(line_x, sy)])
    shown = [(q, cmap) for q, cmap in _PANELS if q in wake.quantities]
    aspect = (b.ymax - b.ymin) / (b.xmax - b.xmin)
    fig = Figure(figsize=(11, (9.0 * aspect + 1.8) * len(shown)), layout="constrained")
    rows = fig.subfigures(len(shown), 1)
    for row, (quantity, cmap) in zip(np.atleast_1d(rows), shown, strict=True):
        top, bottom = row.subplots(2, 1, sharex=True, height_ratios=(9.0 * aspect, 1.4))
        values = wake.sample(quantity, np.column_stack([gx.ravel(), gy.ravel()]), t).value
        if quantity == "vorticity":  # signed: centred on zero, which tells the street's rows
            limit = np.percentile(np.abs(values), 99) or 1.0
            norm = {"vmin": -limit, "vmax": limit}
        else:
            norm = {"vmin": np.percentile(values, 1), "vmax": np.percentile(values, 99)}
        image = top.imshow(values.reshape(gx.shape), origin="lower", cmap=cmap, aspect="auto",
                           extent=(b.xmin, b.xmax, b.ymin, b.ymax), **norm)
        top.plot(sx, sy, marker="*", ms=10, color="gold", mec="k")
        top.axhline(sy, color="k", lw=0.5, ls=":")
        top.set(ylabel="y / L", title=quantity if quantity != "vorticity"
                else "vorticity (signed)")
        row.colorbar(image, ax=top, shrink=0.9)
        bottom.plot(line_x, wake.sample(quantity, line, t).value, color="k", lw=0.9)
        bottom.set(ylabel=f"{quantity}\non y = {sy:g}")
        bottom.grid(alpha=0.3)
    bottom.set_xlabel("x / L")
    if title:
        fig.suptitle(title)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def plot_trajectories_3d(field: VolumeField, evaluation: Evaluation3D, path: str | Path,
                         title: str = "") -> None:
    """Draw the recorded paths of ``evaluation`` in 3D, coloured by outcome, with the source
    and the goal plane through it; save a PNG atomically."""
    from matplotlib.figure import Figure

    paths = evaluation.paths
    if paths is None:
        raise ParameterError("the evaluation recorded no paths; run it with record_paths=True")
    sx, sy, sz = field.source
    fig = Figure(figsize=(10, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for i in range(paths.shape[1]):
        color = OUTCOME_COLORS[OUTCOMES[evaluation.outcome[i]]]
        ax.plot(paths[:, i, 0], paths[:, i, 1], paths[:, i, 2], lw=0.9, color=color)
        ax.scatter(*paths[0, i], s=6, color="k")
    for outcome, color in OUTCOME_COLORS.items():
        ax.plot([], [], color=color, label=outcome)
    points = paths[np.isfinite(paths[..., 0])]
    half = max(float(np.abs(points[:, 1:] - [sy, sz]).max()), 2.0)
    gy, gz = np.meshgrid([sy - half, sy + half], [sz - half, sz + half])
    ax.plot_surface(np.full_like(gy, sx), gy, gz, color="gold", alpha=0.15)
    ax.scatter([sx], [sy], [sz], marker="*", s=220, color="gold", edgecolors="k",
               label="source", depthshade=False)
    x_lo = min(float(points[:, 0].min()), sx - 10.0)
    ax.set(xlim=(x_lo, sx + 1.0), ylim=(sy - half, sy + half), zlim=(sz - half, sz + half),
           xlabel="x / L", ylabel="y / L", zlabel="z / L", title=title)
    ax.set_box_aspect((sx + 1.0 - x_lo, 2 * half, 2 * half))
    ax.legend(loc="upper left", fontsize=8)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=130)
