"""Trajectory statistics of one strategy in one field (docs/science.md section 5).

Two parts, each saved as soon as it is done (an interrupted run resumes with the other):

- ``outcomes``: the protocol run, with histograms over the successful trials of the terminal
  lateral offset ``y/L``, the arrival time in periods, the flow agreement and the thrust
  parameter;
- ``directions``: the angle of the sensed quantity's gradient ``atan2(g_y, g_x)``, sampled on a
  regular grid over the region the swimmers cross (at evenly spaced phases of a period), against
  the same angle sampled at the agents' centres along their paths (a seeded subset of the
  trials, every decision step; all paths and the successful ones up to their arrival).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailtrack.analysis.cells import save
from trailtrack.core.records import atomic_path, resumed_record
from trailtrack.core.validation import ParameterError, positive

ANGLE_BINS = 36


def trajectory_statistics(flow: str, *, quantity: str = "speed", reading: str = "transverse",
                          strategy: str = "excitatory", offset: float = -0.25,
                          offset_units: str = "lambda", omega: float = 3.0,
                          speed: float = 0.25, tau: float = 0.25, protocol: str = "text",
                          time_limit: float | None = None, trials: int | None = None,
                          path_trials: int = 1000, grid_spacing: float = 0.05, phases: int = 8,
                          seed: int = 0, path: str | Path | None = None,
                          progress: bool = True) -> dict:
    """The two parts of the statistics for the swimmer of ``strategy`` in the field ``flow``
    under the named ``protocol`` (``tau``: the temporal-difference interval, and
    ``time_limit``, in periods; None: the protocol's limit)."""
    from trailtrack.analysis.evaluate import field_and_trials
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import named_protocol
    from trailtrack.swimmer import Sensor, make_swimmer

    rules = named_protocol(protocol)
    positive("grid spacing", grid_spacing)
    if int(phases) != phases or phases < 1 or int(path_trials) != path_trials or path_trials < 1:
        raise ParameterError(f"phases and path trials must be whole numbers >= 1 (got {phases}, "
                             f"{path_trials})")
    field, chosen = field_and_trials(flow, 1.0, 1.0, 1.0, trials, seed, rules, time_limit)
    field.quantity_id(quantity)
    dt = rules.dt_periods(field)
    time_limit = rules.time_limit_periods(field) if time_limit is None else time_limit
    scale = field.wavelength if offset_units == "lambda" else 1.0
    swimmer = make_swimmer(strategy, Sensor(quantity, reading, offset * scale), omega=omega,
                           speed=speed, tau=tau * field.period)
    parameters = {"flow": flow, "field": field.describe(), "quantity": quantity,
                  "reading": reading, "strategy": strategy, "offset": offset,
                  "offset_units": offset_units, "omega": omega, "speed": speed, "tau": tau,
                  "protocol": rules.name, "time_limit_periods": time_limit,
                  "trials": "full" if trials is None else trials, "path_trials": path_trials,
                  "grid_spacing": grid_spacing, "phases": phases, "seed": seed}
    record = resumed_record(path, parameters)
    parts = {cell["part"] for cell in record["cells"]}
    run = dict(dt=dt, time_limit=time_limit, seed=seed, progress=progress,
               hold_when_blank=rules.hold_when_blank)
    if "outcomes" not in parts:
        result = evaluate(field, swimmer, chosen, **run)
        record["cells"].append(_outcomes(result))
        save(record, path)
    if "directions" not in parts:
        sample = chosen.subset(min(path_trials, len(chosen)), seed)
        shown = evaluate(field, swimmer, sample, record_paths=True, **run)
        record["cells"].append(_directions(field, quantity, shown, grid_spacing, phases))
        save(record, path)
    return record


def part(record: dict, name: str) -> dict:
    """The part ``name`` (``outcomes`` or ``directions``) of a statistics record."""
    return next(cell for cell in record["cells"] if cell["part"] == name)


def _histogram(values: np.ndarray, bins: int, limits: tuple[float, float] | None = None) -> dict:
    values = values[np.isfinite(values)]
    if limits is None:
        limits = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
        if limits[0] == limits[1]:
            limits = (limits[0] - 0.5, limits[1] + 0.5)
    counts, edges = np.histogram(values, bins=bins, range=limits)
    return {"counts": counts.tolist(), "edges": edges.tolist(), "n": int(values.size),
            "mean": float(values.mean()) if values.size else None,
            "median": float(np.median(values)) if values.size else None}


def _symmetric(values: np.ndarray) -> tuple[float, float]:
    """Limits symmetric about 0 that hold the start region's width (+-1.6 L) and every value."""
    reach = max(1.6, float(np.abs(values).max()) if values.size else 0.0)
    return -reach, reach


def _outcomes(result) -> dict:
    ok = result.success
    return {
        "part": "outcomes",
        "success_rate": result.success_rate,
        "n_trials": len(result.trials),
        "agent_steps": result.agent_steps,
        "terminal_y": _histogram(result.terminal_y[ok], 32, _symmetric(result.terminal_y[ok])),
        "arrival_time_periods": _histogram(result.arrival_time[ok] / result.period, 40),
        "flow_agreement": _histogram(result.flow_agreement[ok], 40),
        "thrust": _histogram(result.thrust[ok], 40),
    }


def angle_statistics(gradient: np.ndarray) -> dict:
    """Histogram of the angle ``atan2(g_y, g_x)`` (points with no gradient left out),
    the mean resultant length of the angle and of twice the angle (the axial concentration,
    blind to the gradient's sense) and the fraction pointing more across the stream than
    along it."""
    gx, gy = gradient[:, 0], gradient[:, 1]
    keep = np.isfinite(gx) & np.isfinite(gy) & ((gx != 0) | (gy != 0))
    angle = np.arctan2(gy[keep], gx[keep])
    half = np.pi / ANGLE_BINS  # bins centred on multiples of their width: 0 and pi on a centre
    counts, edges = np.histogram(np.mod(angle + half, 2 * np.pi) - half, bins=ANGLE_BINS,
                                 range=(-half, 2 * np.pi - half))
    n = int(angle.size)
    return {
        "counts": counts.tolist(), "edges": edges.tolist(), "n": n,
        "resultant_length": float(np.abs(np.exp(1j * angle).mean())) if n else None,
        "axial_resultant_length": float(np.abs(np.exp(2j * angle).mean())) if n else None,
        "cross_stream_fraction": float((np.abs(gy[keep]) > np.abs(gx[keep])).mean())
        if n else None,
    }


def _directions(field, quantity: str, shown, spacing: float, phases: int) -> dict:
    sx, sy = field.source
    b = field.bounds
    x_lo, x_hi = max(sx - 10.0, b.xmin), min(sx, b.xmax)
    y_lo, y_hi = max(sy - 2.0, b.ymin), min(sy + 2.0, b.ymax)
    gx, gy = np.meshgrid(np.arange(x_lo, x_hi + 1e-9, spacing),
                         np.arange(y_lo, y_hi + 1e-9, spacing))
    points = np.column_stack([gx.ravel(), gy.ravel()])
    start = 0.0 if field.time_span is None else field.time_span[0]
    on_grid = np.concatenate([field.sample(quantity, points, start + k * field.period / phases)
                              .gradient for k in range(phases)])
    paths = shown.paths  # (steps + 1, N, 2), NaN once an agent is done
    step = shown.parameters["dt_periods"] * field.period
    times = shown.trials.phase[None, :] + step * np.arange(paths.shape[0])[:, None]
    arrived = np.where(shown.success, shown.steps, -1)
    before = np.arange(paths.shape[0])[:, None] < arrived[None, :]  # the successful, pre-arrival
    along = np.isfinite(paths[..., 0])
    # the last recorded position of a successful agent is past the goal line: leave it out
    along &= ~(shown.success[None, :] & ~before)

    def sampled(mask: np.ndarray) -> np.ndarray:
        if not mask.any():
            return np.zeros((0, 2))
        return field.sample(quantity, paths[mask], times[mask]).gradient

    return {
        "part": "directions",
        "grid": {**angle_statistics(on_grid), "box": [x_lo, x_hi, y_lo, y_hi]},
        "paths": angle_statistics(sampled(along)),
        "successful_paths": angle_statistics(sampled(before)),
        "n_paths": len(shown.trials),
        "path_success_rate": shown.success_rate,
    }


def plot(record: dict, out: str | Path) -> None:
    """Histograms of the outcomes and polar histograms of the gradient's direction (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = record["parameters"]
    outcomes, directions = part(record, "outcomes"), part(record, "directions")
    fig = plt.figure(figsize=(14, 7), constrained_layout=True)
    panels = (("terminal_y", "terminal y / L"), ("arrival_time_periods", "arrival time (T)"),
              ("flow_agreement", "flow agreement"), ("thrust", "thrust parameter"))
    for i, (key, label) in enumerate(panels):
        ax = fig.add_subplot(2, 4, 1 + i + (i >= 2) * 2)
        h = outcomes[key]
        if not h["n"]:
            empty = "no successful trial" if not outcomes["success_rate"] else "no velocity field"
            ax.text(0.5, 0.5, empty, ha="center", transform=ax.transAxes)
        else:
            ax.stairs(h["counts"], np.array(h["edges"]), fill=True, alpha=0.7)
            ax.axvline(h["mean"], color="k", lw=1, ls="--", label=f"mean {h['mean']:.3g}")
            ax.legend(fontsize=7)
        ax.set(xlabel=label, ylabel="successful trials")
    for j, (key, title) in enumerate((("grid", "on a regular grid"),
                                      ("successful_paths", "along successful paths"))):
        ax = fig.add_subplot(2, 4, 3 + 4 * j, projection="polar")
        h = directions[key]
        edges = np.array(h["edges"])
        density = np.array(h["counts"], float) / max(h["n"], 1)
        ax.bar(edges[:-1], density, width=np.diff(edges), align="edge", alpha=0.7)
        ax.set_title(f"grad {p['quantity']} angle {title}\n(n = {h['n']:,}, across-stream "
                     f"{100 * (h['cross_stream_fraction'] or 0):.0f} %)", fontsize=9)
        ax.set_yticklabels([])
    ax = fig.add_subplot(2, 4, (4, 8))
    ax.axis("off")
    ax.text(0, 1, "\n".join([
        f"flow: {p['flow']}", f"strategy: {p['strategy']}",
        f"sensor: {p['reading']} {p['quantity']}", f"l = {p['offset']:+g} {p['offset_units']}",
        f"Omega = {p['omega']:g}, V = {p['speed']:g}", f"trials: {outcomes['n_trials']:,}",
        f"success: {100 * outcomes['success_rate']:.1f} %",
        f"paths sampled: {directions['n_paths']:,}"]), va="top", family="monospace")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
