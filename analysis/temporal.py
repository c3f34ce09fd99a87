"""Strategies that compare a signal across time: success against ``tau`` and ``Omega``.

Two families (docs/science.md sections 3 and 4), each over a grid of ``tau`` (in periods T) by turn
rate:

- temporal difference, ``a = +-Omega sgn(g(x(t), t) - g(x(t - tau), t - tau))`` on the raw value
  of one sensor at the body's centre: the strategy of the turbulent plume, whose gradients are
  ill-defined;
- time delay, a Braitenberg rule on the gradient reading whose sensor at the centre reports
  ``tau`` late: the sense-to-response delay of an animal, which docs/science.md section 3 maps onto
  a trailing sensor at ``l = -V tau``.

Cells run on the same protocol trials in worker processes and resume (see
:mod:`analysis.cells`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trailtrack.analysis.cells import cached_field, cell_grid, percent_table, run_cells, use_threads
from trailtrack.core.pool import check_ray
from trailtrack.core.records import atomic_path, resumed_record
from trailtrack.core.validation import ParameterError, choice
from trailtrack.swimmer.agent import TURBULENT_PLUMES, default_quantity

TEMPORAL_DIFFERENCE = ("temporal-difference", "temporal-difference-inverse")
TIME_DELAY = ("excitatory", "inhibitory")
STRATEGIES = TEMPORAL_DIFFERENCE + TIME_DELAY


def temporal_study(flow: str, *, quantity: str | None = None, reading: str = "transverse",
                   strategies: tuple[str, ...] | None = None,
                   taus: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0),
                   omegas: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 5.0, 10.0),
                   trials: int | None = 2000, speed: float = 0.25, time_limit: float = 200.0,
                   seed: int = 0, workers: int | None = None, path: str | Path | None = None,
                   progress: bool = True, ray: str | None = None) -> dict:
    """Success in every (strategy, tau, Omega) cell of the field ``flow``. ``quantity``
    defaults to odor in the plumes and speed elsewhere; ``reading`` is the time-delay rules'
    (temporal difference reads the raw value); ``strategies`` default to both temporal
    difference rules, and in a field with gradients the two delayed Braitenberg rules too;
    ``ray``: a Ray address to run the cells as Ray tasks (:func:`analysis.cells.run_cells`)."""
    check_ray(ray, workers)
    field = cached_field(flow, seed, time_limit + 1.0)
    quantity = quantity or default_quantity(flow)
    field.quantity_id(quantity)
    if strategies is None:
        strategies = TEMPORAL_DIFFERENCE if flow in TURBULENT_PLUMES else STRATEGIES
    for strategy in strategies:
        choice("strategy", strategy, STRATEGIES)
    if reading == "raw":
        raise ParameterError("the time-delay rules steer by a gradient: choose a transverse or "
                             "longitudinal reading")
    step = 0.05
    for tau in taus:
        if not (tau > 0 and abs(round(tau / step) * step - tau) < 1e-9):
            raise ParameterError(f"every tau must be a positive whole number of decision steps "
                                 f"{step:g} T (got {tau:g})")
    if any(not omega > 0 for omega in omegas) or speed <= 0:
        raise ParameterError("turn rates Omega and the speed must be positive")
    parameters = {"flow": flow, "field": field.describe(), "quantity": quantity,
                  "reading": reading, "strategies": list(strategies), "taus": list(taus),
                  "omegas": list(omegas), "trials": "full" if trials is None else int(trials),
                  "speed": speed, "time_limit_periods": time_limit, "seed": seed}
    record = resumed_record(path, parameters)
    grid = [{"strategy": s, "tau": float(tau), "omega": float(omega)}
            for s in strategies for omega in omegas for tau in taus]
    job = {"flow": flow, "quantity": quantity, "reading": reading, "trials": trials,
           "speed": speed, "time_limit": time_limit, "seed": seed}
    return run_cells(record, grid, ("strategy", "omega", "tau"), _run_cells, job,
                     batch=len(taus), workers=workers, path=path, desc="temporal",
                     progress=progress, ray=ray)


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.swimmer import Sensor, make_swimmer

    use_threads(job)
    field = cached_field(job["flow"], job["seed"], job["time_limit"] + 1.0)
    grid = protocol_trials(field)
    trials = grid if job["trials"] is None else grid.subset(job["trials"], job["seed"])
    out = []
    for cell in cells:
        tau = cell["tau"] * field.period
        if cell["strategy"] in TEMPORAL_DIFFERENCE:
            swimmer = make_swimmer(cell["strategy"], Sensor(job["quantity"], "raw"),
                                   omega=cell["omega"], speed=job["speed"], tau=tau)
        else:
            sensor = Sensor(job["quantity"], job["reading"], delay=tau)
            swimmer = make_swimmer(cell["strategy"], sensor, omega=cell["omega"],
                                   speed=job["speed"])
        result = evaluate(field, swimmer, trials, time_limit=job["time_limit"],
                          seed=job["seed"], progress=False,
                          flow_parameters=False)
        out.append({**cell, "success_rate": result.success_rate,
                    "agent_steps": result.agent_steps})
    return out


def grid_of(record: dict, strategy: str) -> np.ndarray:
    """Success rates ``(omegas, taus)`` of one strategy (NaN where a cell is missing)."""
    p = record["parameters"]
    return cell_grid(record["cells"], "success_rate", ("omega", p["omegas"]),
                     ("tau", p["taus"]), {"strategy": strategy})


def markdown(record: dict, strategy: str) -> str:
    """One strategy's table: a row per turn rate, a column per tau."""
    p = record["parameters"]
    return percent_table(grid_of(record, strategy), "Omega \\ tau (T)",
                         [f"{o:g}" for o in p["omegas"]], [f"{t:g}" for t in p["taus"]])


def plot(record: dict, out: str | Path) -> None:
    """A heatmap of success over (tau, Omega) per strategy (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = record["parameters"]
    strategies = p["strategies"]
    fig, axes = plt.subplots(1, len(strategies), figsize=(4.6 * len(strategies), 4),
                             squeeze=False, constrained_layout=True)
    for ax, strategy in zip(axes[0], strategies, strict=True):
        grid = grid_of(record, strategy)
        image = ax.imshow(grid, origin="lower", vmin=0, vmax=1, cmap="viridis", aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(j, i, f"{100 * value:.0f}", ha="center", va="center", fontsize=7,
                        color="w" if value < 0.6 else "k")
        ax.set_xticks(range(len(p["taus"])), [f"{t:g}" for t in p["taus"]])
        ax.set_yticks(range(len(p["omegas"])), [f"{o:g}" for o in p["omegas"]])
        kind = ("temporal difference, raw" if strategy in TEMPORAL_DIFFERENCE
                else f"delayed, {p['reading']}")
        ax.set(xlabel="tau (T)", ylabel="Omega (U/L)",
               title=f"{strategy}\n({kind} {p['quantity']})")
    fig.colorbar(image, ax=axes[0], label="success rate")
    fig.suptitle(f"{p['flow']}: {p['trials']} trials per cell, V = {p['speed']:g}")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
