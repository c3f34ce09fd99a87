"""Controller design for articulated swimmers: success and speed over the gait and the rule.

The Braitenberg rule on joints (:class:`swimmer.fish.BraitenbergGait`) has four settings to
design: the turning bias's gain K, the gait's amplitude and frequency (its thrust), and the
sensor's offset l along the body (which decides, as for the unicycle, which way along a trail is
stable: docs/science.md section 6). A cell is one setting, run on the same seeded protocol trials
as every other cell, for the three-link fish or a user's own multi-link swimmer
(:func:`models.load_swimmer`), in worker processes; an interrupted study resumes without
recomputing finished cells (see :mod:`analysis.cells`).

Each cell records the success rate, the mean swimming speed (the net distance from the start to
where the trial ended, the source for a success, over the trial's time, averaged over all
trials: a fish circling in place scores near zero), the mean arrival time of the successful
trials, the outcome counts and the agent steps. The heading that orients the sensor is averaged
over one gait cycle, ``1 / frequency``. The recommended setting has the highest success rate,
ties broken by the mean speed.
"""

from __future__ import annotations

import hashlib
import itertools
from pathlib import Path

import numpy as np

from trailtrack.analysis.cells import cached_field, cell_grid, run_cells, save, use_threads
from trailtrack.core.pool import check_ray
from trailtrack.core.records import atomic_path, resumed_record
from trailtrack.core.validation import ParameterError, choice, finite

STRATEGIES = ("excitatory", "inhibitory")
AXES = ("gain", "amplitude", "frequency", "offset_L")
"""The settings of a cell, in the order cells are sorted."""
_LISTS = {"gain": "gains", "amplitude": "amplitudes", "frequency": "frequencies",
          "offset_L": "offsets_L"}
_LABELS = {"gain": "turning gain K (rad)", "amplitude": "gait amplitude (rad)",
           "frequency": "gait frequency (1/time)", "offset_L": "sensor offset l / L"}
CONTROL_TIMESTEP = 0.02
"""The fish's decision step, in time units (10 physics steps of 2 ms)."""
TAU = 0.1
"""Time constant of the turning bias's low-pass (see BraitenbergGait)."""


def fish_design(flow: str = "traveling-wave", *, gains=(0.4, 0.8, 1.2), amplitudes=(0.3, 0.5),
                frequencies=(1.0, 2.0), offsets=(-0.25, 0.0, 0.25),
                strategy: str = "excitatory", quantity: str = "speed",
                reading: str = "transverse", lag: float = np.pi / 2, trials: int = 200,
                time_limit: float = 100.0, model: str | Path | None = None,
                sensor_site: str | None = None, joints: tuple[str, ...] | None = None,
                seed: int = 0, workers: int | None = None, path: str | Path | None = None,
                progress: bool = True, ray: str | None = None) -> dict:
    """Success and mean speed in every (gain, amplitude, frequency, offset) cell for the field
    ``flow``: offsets in L ahead of the body's centre, ``lag`` the gait's phase lag from one
    joint to the next, ``trials`` protocol trials per cell (seeded), ``time_limit`` in periods
    T. ``model``: a user's MJCF swimmer, with the ``sensor_site`` its rule reads and the
    ``joints`` its gait drives (head to tail); by default the three-link fish. ``ray``: a Ray
    address to run the cells as Ray tasks (:func:`analysis.cells.run_cells`)."""
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.swimmer import Sensor

    choice("strategy", strategy, STRATEGIES)
    check_ray(ray, workers)
    axes = {"gain": gains, "amplitude": amplitudes, "frequency": frequencies,
            "offset_L": offsets}
    for name, values in axes.items():
        values = [finite(_LABELS[name], v) for v in values]
        if not values or len(set(values)) != len(values):
            raise ParameterError(f"give each {_LABELS[name]} once, at least one")
        axes[name] = values
    if min(axes["gain"]) < 0 or min(axes["amplitude"]) < 0 or min(axes["frequency"]) <= 0:
        raise ParameterError("gains and amplitudes must be >= 0, frequencies > 0")
    if not time_limit > 0:
        raise ParameterError(f"the time limit must be > 0 (got {time_limit})")
    swimmer = _swimmer(model, sensor_site, joints)  # a bad model fails before any worker
    field = cached_field(flow, seed, time_limit + 1.0)
    field.quantity_id(quantity)
    Sensor(quantity, reading)  # a clear error for a bad reading, before any worker
    protocol_trials(field).subset(trials, seed)
    body = swimmer.describe()
    if swimmer.path is not None:  # a changed file is a new study, not one to resume
        body["sha256"] = hashlib.sha256(swimmer.path.read_bytes()).hexdigest()
    parameters = {"flow": flow, "field": field.describe(), "swimmer": body,
                  "strategy": strategy, "quantity": quantity, "reading": reading,
                  **{_LISTS[name]: values for name, values in axes.items()},
                  "gait_lag": float(lag), "bias_tau": TAU, "trials": int(trials),
                  "time_limit_periods": float(time_limit),
                  "control_timestep": CONTROL_TIMESTEP, "forcing": "disturbance",
                  "heading_window": "one gait cycle, 1 / frequency",
                  "mean_speed": "net distance from the start to the trial's end over its "
                                "time, mean over all trials, in L per time unit",
                  "seed": seed, "wavelength": field.wavelength, "period": field.period}
    record = resumed_record(path, parameters)
    grid = [dict(zip(AXES, key, strict=True)) for key in itertools.product(*axes.values())]
    job = {"flow": flow, "model": None if swimmer.path is None else str(swimmer.path),
           "sensor_site": sensor_site, "joints": joints, "sign": 1 if strategy == STRATEGIES[0]
           else -1, "quantity": quantity, "reading": reading, "lag": float(lag),
           "trials": int(trials), "time_limit": float(time_limit), "seed": seed}
    run_cells(record, grid, AXES, _run_cells, job, batch=len(axes["offset_L"]),
              workers=workers, path=path, desc="fish design", progress=progress, ray=ray)
    record["recommended"] = recommend(record)
    save(record, path)
    return record


def _swimmer(model, sensor_site, joints):
    from trailtrack.models import THREE_LINK_FISH, load_swimmer

    if model is None:
        if sensor_site is not None or joints is not None:
            raise ParameterError("a sensor site and joints go with a model file")
        return THREE_LINK_FISH
    if sensor_site is None or not joints:
        raise ParameterError("a swimmer model needs the name of its sensor site and of the "
                             "joints its gait drives, head to tail")
    return load_swimmer(model, sensor_site, tuple(joints))


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    """Run ``cells`` (gain, amplitude, frequency, offset in L) in this process."""
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.dynamics.school import evaluate_fish
    from trailtrack.swimmer import Sensor
    from trailtrack.swimmer.fish import BraitenbergGait, Gait

    use_threads(job)
    field = cached_field(job["flow"], job["seed"], job["time_limit"] + 1.0)
    trials = protocol_trials(field).subset(job["trials"], job["seed"])
    swimmer = _swimmer(job["model"], job["sensor_site"], job["joints"])
    out = []
    for cell in cells:
        gait = Gait(cell["amplitude"], cell["frequency"], job["lag"], len(swimmer.joints))
        controller = BraitenbergGait(job["sign"], gait, cell["gain"], TAU)
        sensor = Sensor(job["quantity"], job["reading"], cell["offset_L"])
        result = evaluate_fish(field, sensor, controller, trials, time_limit=job["time_limit"],
                               control_timestep=CONTROL_TIMESTEP,
                               heading_window=1.0 / cell["frequency"], seed=job["seed"],
                               progress=False, swimmer=swimmer)
        out.append({**cell, **figures(result)})
    return out


def figures(result) -> dict:
    """A cell's numbers from its :class:`dynamics.evaluation.Evaluation`."""
    from trailtrack.dynamics.rules import OUTCOMES

    ok = result.success
    elapsed = np.where(ok, result.arrival_time, result.steps * CONTROL_TIMESTEP)
    distance = np.hypot(result.final_x - result.trials.x, result.final_y - result.trials.y)
    arrival = result.arrival_time[ok] / result.period
    counts = np.bincount(result.outcome, minlength=len(OUTCOMES))
    return {"success_rate": result.success_rate,
            "mean_speed": float(np.mean(distance / elapsed)),
            "mean_arrival_periods": float(arrival.mean()) if arrival.size else None,
            "outcomes": {name: int(n) for name, n in zip(OUTCOMES, counts, strict=True)},
            "agent_steps": result.agent_steps}


def recommend(record: dict) -> dict:
    """The cell with the highest success rate, ties broken by the mean speed."""
    return dict(max(record["cells"], key=lambda c: (c["success_rate"], c["mean_speed"])))


def grid_of(record: dict, value: str, rows: str, columns: str, at: dict) -> np.ndarray:
    """``value`` over the settings ``rows`` x ``columns`` (two of :data:`AXES`), the other two
    settings as in ``at`` (NaN where a cell is missing)."""
    p = record["parameters"]
    fixed = {a: at[a] for a in AXES if a not in (rows, columns)}
    return cell_grid(record["cells"], value, (rows, p[_LISTS[rows]]),
                     (columns, p[_LISTS[columns]]), fixed)


def markdown(record: dict) -> str:
    """Every cell as a table row, the recommended one marked."""
    best = tuple(record["recommended"][a] for a in AXES)
    lines = ["| K | amplitude | frequency | l / L | success % | mean speed (L/U) | "
             "arrival (T) | |", "|---" * 8 + "|"]
    for c in record["cells"]:
        arrival = "" if c["mean_arrival_periods"] is None else f"{c['mean_arrival_periods']:.1f}"
        mark = "recommended" if tuple(c[a] for a in AXES) == best else ""
        lines.append(f"| {c['gain']:g} | {c['amplitude']:g} | {c['frequency']:g} | "
                     f"{c['offset_L']:+g} | {100 * c['success_rate']:.1f} | "
                     f"{c['mean_speed']:.3f} | {arrival} | {mark} |")
    return "\n".join(lines)


def plot(record: dict, out: str | Path) -> None:
    """Heatmaps of success and mean speed over gain x offset at the recommended gait, and over
    amplitude x frequency at the recommended gain and offset, the recommendation outlined
    (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    p, best = record["parameters"], record["recommended"]
    speeds = [c["mean_speed"] for c in record["cells"]]
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 8), constrained_layout=True)
    for row, (rows, columns) in zip(axes, (("gain", "offset_L"), ("amplitude", "frequency")),
                                    strict=True):
        fixed = [a for a in AXES if a not in (rows, columns)]
        for ax, value, top, label in ((row[0], "success_rate", 1.0, "success rate"),
                                      (row[1], "mean_speed", max(speeds) or 1.0,
                                       "mean speed (L/U)")):
            grid = grid_of(record, value, rows, columns, best)
            image = ax.imshow(grid, origin="lower", vmin=0, vmax=top, cmap="viridis",
                              aspect="auto")
            for (i, j), v in np.ndenumerate(grid):
                if np.isfinite(v):
                    text = f"{100 * v:.0f}" if value == "success_rate" else f"{v:.2f}"
                    ax.text(j, i, text, ha="center", va="center", fontsize=8,
                            color="w" if v < 0.6 * top else "k")
            ys, xs = p[_LISTS[rows]], p[_LISTS[columns]]
            ax.add_patch(Rectangle((xs.index(best[columns]) - 0.5, ys.index(best[rows]) - 0.5),
                                   1, 1, fill=False, ec="r", lw=2.5))
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
            ax.set(xlabel=_LABELS[columns], ylabel=_LABELS[rows],
                   title=f"{label}; " + ", ".join(f"{a.split('_')[0]} {best[a]:g}"
                                                  for a in fixed))
            fig.colorbar(image, ax=ax, label=label)
    fig.suptitle(f"{p['swimmer']['body']}\n{p['strategy']} rule on {p['reading']} "
                 f"{p['quantity']} in {p['flow']}: {p['trials']} trials per cell, limit "
                 f"{p['time_limit_periods']:g} T (outlined: recommended)")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
