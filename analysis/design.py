"""Sensor placement for animals and robots, read off a sweep's success map (docs/science.md section
3, 5).

A body is its length L, swimming speed V and minimum turning radius r (any one unit of length and
time). In the dimensionless terms of the sweeps it is the turning radius ``V / (Omega L) = r / L``
and a sensor offset ``l / L``: a sensor's own position, or the trailing point ``l = -V tau`` that
a sense-to-response delay ``tau`` amounts to (docs/science.md section 3). The success map of a
sweep over ``(l / L, r / L)`` then predicts its success rate (bilinear in ``l`` and ``log r``) and,
at its radius, the offsets that reach a target rate.

The shipped map (``data/design-sweep.json``) is a sweep of the training wake, the foil at Re 5000
and St 0.25; ``data/organisms.csv`` holds the animals and robots of docs/science.md section 3.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trailtrack.core.records import atomic_path, read_json
from trailtrack.core.validation import ParameterError, non_negative, positive

DATA = Path(__file__).parent / "data"
DESIGN_SWEEP = DATA / "design-sweep.json"
ORGANISMS = DATA / "organisms.csv"
TARGET = 0.95


@dataclass(frozen=True)
class Body:
    """A swimmer in physical units: ``length``, ``speed`` and ``turn_radius`` in one length
    and time unit; a sensor ``offset`` from the body's centre (ahead positive) or a
    sense-to-response ``delay``, not both (neither: a sensor at the centre, no delay)."""

    length: float
    speed: float
    turn_radius: float
    delay: float | None = None
    offset: float | None = None

    def __post_init__(self) -> None:
        positive("body length", self.length)
        positive("swimming speed", self.speed)
        positive("minimum turning radius", self.turn_radius)
        if self.delay is not None and self.offset is not None:
            raise ParameterError("give a sensor offset or a delay, not both (a delay places "
                                 "the sensor at l = -V tau)")
        if self.delay is not None:
            non_negative("delay", self.delay)

    @property
    def radius(self) -> float:
        """The dimensionless turning radius ``V / (Omega L) = r / L``."""
        return self.turn_radius / self.length

    @property
    def offset_L(self) -> float:
        """The sensor offset ``l / L``: its position, or ``-V tau / L`` for a delay."""
        if self.offset is not None:
            return self.offset / self.length
        return -self.speed * (self.delay or 0.0) / self.length + 0.0  # no "-0" at no delay


def load_sweep(path: str | Path | None = None) -> dict:
    """A sweep record (``trailtrack sweep``'s ``sweep.json``); the shipped one by default."""
    path = Path(path) if path is not None else DESIGN_SWEEP
    try:
        record = read_json(path)
    except (OSError, ValueError) as error:
        raise ParameterError(f"cannot read the sweep record {path} ({error})") from None
    needed = {"offsets_lambda", "radii", "strategies", "wavelength"}
    if not (isinstance(record, dict) and isinstance(record.get("cells"), list)
            and needed <= set(record.get("parameters", {}))):
        raise ParameterError(f"{path} is not a sweep record written by 'trailtrack sweep' "
                             f"(it needs cells and the parameters {', '.join(sorted(needed))})")
    return record


def success_map(record: dict, strategy: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(offsets l / L, radii, success (radii, offsets))`` of one strategy of a sweep."""
    from trailtrack.analysis.sweep import grid_of

    p = record["parameters"]
    if strategy not in p["strategies"]:
        raise ParameterError(f"the sweep has no {strategy!r} cells; it swept "
                             f"{', '.join(p['strategies'])}")
    offsets = np.array(p["offsets_lambda"]) * p["wavelength"]
    grid = grid_of(record, strategy)
    if np.isnan(grid).any():
        raise ParameterError("the sweep is unfinished (cells are missing); run it to the end")
    return offsets, np.array(p["radii"]), grid


def _row(offsets: np.ndarray, radii: np.ndarray, grid: np.ndarray, radius: float):
    """The success row at ``radius``, linear in ``log radius`` between the sweep's rows."""
    if not radii[0] <= radius <= radii[-1]:
        return None
    s = np.interp(np.log(radius), np.log(radii), np.arange(radii.size))
    i = min(int(s), radii.size - 2)
    w = s - i
    return (1 - w) * grid[i] + w * grid[i + 1]


def predict(record: dict, strategy: str, offset_L: float, radius: float) -> float | None:
    """The success rate at ``(l / L, r / L)``; None outside the swept ranges."""
    offsets, radii, grid = success_map(record, strategy)
    row = _row(offsets, radii, grid, radius)
    if row is None or not offsets[0] <= offset_L <= offsets[-1]:
        return None
    return float(np.interp(offset_L, offsets, row))


def offset_ranges(record: dict, strategy: str, radius: float,
                  target: float = TARGET) -> list[tuple[float, float]]:
    """The intervals of ``l / L`` whose interpolated success at ``radius`` reaches ``target``
    (ends found where the piecewise-linear success crosses it)."""
    offsets, radii, grid = success_map(record, strategy)
    row = _row(offsets, radii, grid, radius)
    if row is None:
        return []
    ranges: list[tuple[float, float]] = []
    start = offsets[0] if row[0] >= target else None
    for k in range(offsets.size - 1):
        a, b = row[k] - target, row[k + 1] - target
        if (a >= 0) != (b >= 0):
            crossing = offsets[k] + (offsets[k + 1] - offsets[k]) * a / (a - b)
            if a < 0:
                start = crossing
            else:
                ranges.append((float(start), float(crossing)))
                start = None
    if start is not None:
        ranges.append((float(start), float(offsets[-1])))
    return ranges


def recommend(body: Body, record: dict | None = None, strategy: str = "excitatory",
              target: float = TARGET) -> dict:
    """Predicted success of ``body`` and the sensor offsets that reach ``target``, for the
    chosen ``strategy`` (top-level keys) and for every strategy of the sweep."""
    record = record if record is not None else load_sweep()
    p = record["parameters"]
    by_strategy = {}
    for name in p["strategies"]:
        ranges = offset_ranges(record, name, body.radius, target)
        widest = max(ranges, key=lambda r: r[1] - r[0], default=None)
        by_strategy[name] = {
            "predicted_success": predict(record, name, body.offset_L, body.radius),
            "recommended_offset_range": list(widest) if widest else None,
            "offset_ranges": [list(r) for r in ranges],
        }
    if strategy not in by_strategy:
        raise ParameterError(f"the sweep has no {strategy!r} cells; it swept "
                             f"{', '.join(p['strategies'])}")
    offsets, radii, _ = success_map(record, strategy)
    return {
        **by_strategy[strategy],
        "strategy": strategy,
        "offset_L": body.offset_L,
        "radius": body.radius,
        "target": target,
        "body": {"length": body.length, "speed": body.speed, "turn_radius": body.turn_radius,
                 "delay": body.delay, "offset": body.offset},
        "by_strategy": by_strategy,
        "within_sweep": bool(radii[0] <= body.radius <= radii[-1]
                             and offsets[0] <= body.offset_L <= offsets[-1]),
        "sweep": {"flow": p["flow"], "quantity": p["quantity"], "reading": p["reading"],
                  "speed": p["speed"], "trials": p["trials"], "wavelength": p["wavelength"],
                  "offsets_L": [float(offsets[0]), float(offsets[-1])],
                  "radii": [float(radii[0]), float(radii[-1])]},
    }


def organisms(path: str | Path | None = None) -> list[dict]:
    """The animals and robots of docs/science.md section 3 (or a CSV of the same columns)."""
    path = Path(path) if path is not None else ORGANISMS
    with path.open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    out = []
    for row in rows:
        try:
            delays = [float(row[k]) for k in ("delay_min_s", "delay_max_s") if row[k]]
            out.append({"name": row["name"], "group": row["group"],
                        "length": float(row["length_m"]), "speed": float(row["speed_m_s"]),
                        "turn_radius": float(row["turn_radius_m"]), "delays": delays,
                        "source": row["source"]})
        except (KeyError, ValueError) as error:
            raise ParameterError(f"{path}: bad row {row} ({error}); columns are name, group, "
                                 "length_m, speed_m_s, turn_radius_m, delay_min_s, delay_max_s, "
                                 "source") from None
    return out


def organism_table(record: dict | None = None, target: float = TARGET,
                   bodies: list[dict] | None = None) -> list[dict]:
    """Every organism and robot (:func:`organisms`) at its turning radius, with the trailing
    sensor offsets ``l / L = -V tau / L`` its delay range spans (or the centre, without delays)
    and at each the predicted success of both Braitenberg rules (None: outside the map)."""
    record = record if record is not None else load_sweep()
    rows = []
    for o in organisms() if bodies is None else bodies:
        lows = [-o["speed"] * d / o["length"] for d in o["delays"]] or [0.0]
        success = {name: [recommend(Body(o["length"], o["speed"], o["turn_radius"],
                                         offset=lo * o["length"]), record, name, target)
                          ["predicted_success"] for lo in lows]
                   for name in ("excitatory", "inhibitory")}
        rows.append({"name": o["name"], "radius": o["turn_radius"] / o["length"],
                     "offsets_L": lows, "success": success})
    return rows


def organisms_markdown(rows: list[dict]) -> str:
    """:func:`organism_table` as a Markdown table."""
    lines = ["| organism | r/L | l/L (delay range) | excitatory | inhibitory |",
             "|---|---|---|---|---|"]
    for row in rows:
        cells = [" to ".join("outside" if r is None else f"{100 * r:.0f} %" for r in rates)
                 for rates in row["success"].values()]
        span = " to ".join(f"{lo:+.3f}" for lo in row["offsets_L"])
        lines.append(f"| {row['name']} | {row['radius']:.3f} | {span} | {cells[0]} | "
                     f"{cells[1]} |")
    return "\n".join(lines)


def design(body: Body | None = None, *, sweep: str | Path | None = None,
           strategy: str = "excitatory", target: float = TARGET, table: bool = False,
           plot: str | Path | None = None) -> dict:
    """The design study of ``trailtrack design``: the recommendation for ``body``
    (:func:`recommend`, None without a body), the organisms' table (:func:`organism_table`,
    with ``table``) and the success map drawn to ``plot``, all off the sweep record ``sweep``
    (default: the shipped one). Returns ``{"advice", "organisms", "sweep"}``."""
    if body is None and not (table or plot):
        raise ParameterError("give --length, --speed and --turn-radius (or --organisms, or "
                             "--plot for the map alone)")
    record = load_sweep(sweep)
    advice = recommend(body, record, strategy, target) if body is not None else None
    rows = organism_table(record, target) if table else None
    if plot is not None:
        plot_map(record, plot, target=target)
    return {"advice": advice, "organisms": rows, "sweep": record}


def plot_map(record: dict, out: str | Path, bodies: list[dict] | None = None,
             target: float = TARGET) -> None:
    """The success map of each strategy over ``(l / L, r / L)`` with the target contour and
    every organism and robot: a delay's range of trailing offsets as a bar, no delay at l = 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bodies = organisms() if bodies is None else bodies
    p = record["parameters"]
    fig, axes = plt.subplots(1, len(p["strategies"]), figsize=(6.4 * len(p["strategies"]), 5.2),
                             squeeze=False, constrained_layout=True)
    colors = plt.cm.tab20(np.linspace(0, 1, max(len(bodies), 1)))
    for ax, strategy in zip(axes[0], p["strategies"], strict=True):
        offsets, radii, grid = success_map(record, strategy)
        image = ax.pcolormesh(offsets, radii, grid, vmin=0, vmax=1, cmap="viridis",
                              shading="nearest")
        ax.contour(offsets, radii, grid, levels=[target], colors="w", linewidths=1.2)
        for body, color in zip(bodies, colors, strict=False):
            radius = body["turn_radius"] / body["length"]
            marker = "o" if body["group"] == "animal" else "s"
            if body["delays"]:
                ends = [-body["speed"] * d / body["length"] for d in body["delays"]]
                ax.plot(ends, [radius] * len(ends), "-", color=color, lw=2.5)
                ax.plot(ends[0], radius, marker, color=color, mec="k", label=body["name"])
            else:
                ax.plot(0.0, radius, marker, color=color, mec="k", label=body["name"])
        ax.set_yscale("log")
        ax.set(xlabel="sensor offset l / L (a delay: l = -V tau)",
               ylabel="turning radius V / (Omega L)",
               xlim=(offsets[0], offsets[-1]), ylim=(radii[0], radii[-1]),
               title=f"{strategy}: {p['quantity']} {p['reading']} in {p['flow']}")
    axes[0][-1].legend(fontsize=6, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.colorbar(image, ax=axes[0], label=f"success rate ({target:.0%} contour in white)",
                 location="left")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
