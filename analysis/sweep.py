"""Success over sensor offset and turning radius: the protocol in every cell of a grid.

A cell is one Braitenberg rule with the sensor ``l = offset x lambda`` ahead of the centre and
the turn rate ``Omega = V / (radius L)`` (radius: the turning radius ``V / (Omega L)``), run on
the same protocol trials as every other cell, in worker processes; an interrupted sweep resumes
without recomputing finished cells (see :mod:`analysis.cells`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailtrack.analysis.cells import (
    cached_field,
    cell_grid,
    cell_workers,
    check_cells,
    named_setting,
    percent_table,
    run_cells,
    use_threads,
)
from trailtrack.core.records import atomic_path, resumed_record
from trailtrack.core.validation import ParameterError, choice

STRATEGIES = ("excitatory", "inhibitory")
TRAINING_POINT = {"offsets_L": (-0.25, 0.25), "radius": 0.25 / 3.0}
"""Where the RL instances train (docs/science.md section 4): sensors at +-0.25 L, V = 0.25, Omega =
3."""


def default_offsets(n: int = 16) -> np.ndarray:
    """``l / lambda`` in [-0.75, 0.75]."""
    return np.linspace(-0.75, 0.75, n)


def default_radii(n: int = 16) -> np.ndarray:
    """Turning radii ``V / (Omega L)`` in [0.025, 0.5], log-spaced."""
    return np.geomspace(0.025, 0.5, n)


def sweep(flow: str, *, quantity: str = "speed", reading: str = "transverse",
          strategies: tuple[str, ...] = STRATEGIES, offsets: np.ndarray | None = None,
          offset_units: str = "lambda", radii: np.ndarray | None = None,
          trials: int | None = None, speed: float = 0.25, protocol: str = "text",
          seed: int = 0, workers: int | None = None, path: str | Path | None = None,
          progress: bool = True, device: str = "cpu", ray: str | None = None) -> dict:
    """Success rate in every (strategy, offset, radius) cell for the field named ``flow``
    under the named ``protocol`` (:data:`dynamics.protocol.PROTOCOLS`); ``offsets`` in
    ``offset_units`` (``lambda`` or ``L``; cells record ``l / lambda``), ``trials`` draws that
    many of the protocol's trials (seeded), None runs all 76,500. With ``device`` ``cuda`` the
    cells run one after another on the GPU, in this process; ``ray``: a Ray address to run the
    cells as Ray tasks (:func:`analysis.cells.run_cells`)."""
    from trailtrack.dynamics.protocol import named_protocol

    named_protocol(protocol)
    workers = cell_workers(device, workers, ray)
    for strategy in strategies:
        choice("strategy", strategy, STRATEGIES)
    offsets = default_offsets() if offsets is None else np.asarray(offsets, dtype=float)
    radii = default_radii() if radii is None else np.asarray(radii, dtype=float)
    if not (radii > 0).all() or speed <= 0:
        raise ParameterError("turning radii and the speed must be positive")
    check_cells(len(strategies) * radii.size * offsets.size, "a sweep",
                "the number of offsets or radii (--offsets, --radii)")
    choice("offset units", offset_units, ("lambda", "L"))
    field = cached_field(flow, seed)
    field.quantity_id(quantity)
    if offset_units == "L":
        offsets = offsets / field.wavelength
    parameters = {"flow": flow, "field": field.describe(), "quantity": quantity,
                  "reading": reading, "strategies": list(strategies),
                  "offsets_lambda": offsets.tolist(), "radii": radii.tolist(),
                  "trials": "full" if trials is None else int(trials), "speed": speed,
                  "seed": seed, "wavelength": field.wavelength}
    if protocol != "text":  # records from before the protocols were named stay resumable
        parameters["protocol"] = protocol
    if device != "cpu":
        parameters["device"] = device
    record = resumed_record(path, parameters)
    grid = [{"strategy": s, "offset_lambda": float(o), "radius": float(r)}
            for s in strategies for r in radii for o in offsets]
    job = {"flow": flow, "quantity": quantity, "reading": reading, "trials": trials,
           "speed": speed, "seed": seed, "protocol": protocol, "device": device}
    return run_cells(record, grid, ("strategy", "radius", "offset_lambda"), _run_cells, job,
                     batch=len(offsets), workers=workers, path=path, desc="sweep",
                     progress=progress, ray=ray)


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    """Run ``cells`` (strategy, offset in wavelengths, radius) in this process."""
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.swimmer import Sensor, make_swimmer

    use_threads(job)
    rules, field, trials = named_setting(job["flow"], job["protocol"], job["trials"],
                                         job["seed"])
    out = []
    for cell in cells:
        omega = job["speed"] / cell["radius"]
        sensor = Sensor(job["quantity"], job["reading"], cell["offset_lambda"] * field.wavelength)
        swimmer = make_swimmer(cell["strategy"], sensor, omega=omega, speed=job["speed"])
        result = evaluate(field, swimmer, trials, dt=rules.dt_periods(field),
                          time_limit=rules.time_limit_periods(field), seed=job["seed"],
                          progress=False, flow_parameters=False, device=job["device"])
        out.append({**cell, "omega": omega, "success_rate": result.success_rate,
                    "agent_steps": result.agent_steps})
    return out


def grid_of(record: dict, strategy: str) -> np.ndarray:
    """Success rates ``(radii, offsets)`` of one strategy (NaN where a cell is missing)."""
    p = record["parameters"]
    return cell_grid(record["cells"], "success_rate", ("radius", p["radii"]),
                     ("offset_lambda", p["offsets_lambda"]), {"strategy": strategy})


def markdown(record: dict, strategy: str) -> str:
    """One strategy's table: a row per turning radius, a column per offset."""
    p = record["parameters"]
    return percent_table(grid_of(record, strategy), "V/(Omega L) \\ l/lambda",
                         [f"{r:.3f}" for r in p["radii"]],
                         [f"{o:+.2f}" for o in p["offsets_lambda"]])


def plot(record: dict, out: str | Path) -> None:
    """A heatmap of success per strategy over (l / lambda, V / (Omega L)), the RL training
    point marked (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = record["parameters"]
    offsets, radii = np.array(p["offsets_lambda"]), np.array(p["radii"])
    strategies = p["strategies"]
    fig, axes = plt.subplots(1, len(strategies), figsize=(5.2 * len(strategies), 4.2),
                             squeeze=False, constrained_layout=True)
    for ax, strategy in zip(axes[0], strategies, strict=True):
        image = ax.pcolormesh(offsets, radii, grid_of(record, strategy), vmin=0, vmax=1,
                              cmap="viridis", shading="nearest")
        ax.set_yscale("log")
        marks = np.array(TRAINING_POINT["offsets_L"]) / p["wavelength"]
        half = 0.5 * np.diff(offsets).min() if offsets.size > 1 else 0.0
        marks = marks[(marks >= offsets.min() - half) & (marks <= offsets.max() + half)]
        ax.plot(marks, [TRAINING_POINT["radius"]] * marks.size, "w*", ms=10, mec="k",
                label="RL training: l = +-0.25 L, V = 0.25, Omega = 3")  # those on the map
        ax.set(xlabel="l / lambda", ylabel="turning radius V / (Omega L)",
               title=f"{strategy}, {p['quantity']} {p['reading']}")
        ax.legend(loc="lower left", fontsize=7)
    fig.colorbar(image, ax=axes[0], label="success rate")
    fig.suptitle(f"{p['flow']}: {p['trials']} trials per cell")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
