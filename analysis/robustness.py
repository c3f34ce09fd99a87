"""Robustness of trail following: success against the decision step and the detection threshold.

Every subject (a Braitenberg rule, or a trained policy) runs on the same protocol trials at each
decision step ``dt`` (in periods T, at no threshold) and at each threshold ``s_min`` (a fraction
of the sensed quantity's largest gradient, at the default step), so their curves compare cell
for cell. Cells run in worker processes or Ray tasks, the swimmers sent to them (a policy
travels as its weights, so workers need no access to its folder); the record is rewritten
atomically after each cell and an interrupted run resumes (see :mod:`analysis.cells`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from trailtrack.analysis.cells import cached_field, run_cells, use_threads
from trailtrack.core.constants import DT
from trailtrack.core.pool import check_ray
from trailtrack.core.records import atomic_path, resumed_record
from trailtrack.core.validation import ParameterError
from trailtrack.swimmer import Sensor, Swimmer, make_swimmer

RULES = ("excitatory", "inhibitory")


def robustness(flow: str, *, quantity: str = "speed", reading: str = "transverse",
               offset: float = -0.25, offset_units: str = "lambda", omega: float = 3.0,
               speed: float = 0.25, policies: tuple[str | Path, ...] = (),
               dts: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5),
               thresholds: tuple[float, ...] = (0.0, 1e-4, 1e-3, 1e-2, 1e-1),
               trials: int | None = 5000, seed: int = 0, path: str | Path | None = None,
               progress: bool = True, trust_pickle: bool = False, workers: int | None = None,
               ray: str | None = None) -> dict:
    """Success of both rules (one sensor at ``offset``) and of each trained policy in
    ``policies`` (instance folders, trained in ``flow``; ``trust_pickle`` as
    :func:`train.policy.load_weights`) at every ``dt`` and ``s_min``; the cells on ``workers``
    processes (None: one per core) or as Ray tasks (``ray``: a Ray address;
    :func:`analysis.cells.run_cells`)."""
    from trailtrack.train.policy import policy_label, policy_swimmer

    if any(not 0 < dt <= 1 for dt in dts):
        raise ParameterError(f"decision steps must lie in (0, 1] periods (got {list(dts)})")
    if any(not 0 <= t < math.inf for t in thresholds):
        raise ParameterError(f"thresholds must be finite and >= 0 (got {list(thresholds)})")
    check_ray(ray, workers)
    field = cached_field(flow, seed)
    scale = field.gradient_scale(quantity)
    sensor = Sensor(quantity, reading, offset * (field.wavelength if offset_units == "lambda"
                                                 else 1.0))
    subjects: dict[str, Swimmer] = {
        rule: make_swimmer(rule, sensor, omega=omega, speed=speed) for rule in RULES}
    for folder in policies:
        config, swimmer = policy_swimmer(folder, trust_pickle)
        if config.flow != flow:
            raise ParameterError(f"{folder} was trained in {config.flow}, not {flow}")
        subjects[f"policy {policy_label(folder)}"] = swimmer
    parameters = {"flow": flow, "field": field.describe(), "quantity": quantity,
                  "reading": reading, "offset": offset, "offset_units": offset_units,
                  "omega": omega, "speed": speed, "subjects": list(subjects),
                  "policies": [str(p) for p in policies], "dts": list(dts),
                  "thresholds": list(thresholds), "gradient_scale": scale,
                  "trials": "full" if trials is None else trials, "seed": seed}
    record = resumed_record(path, parameters)
    grid = [{"subject": name, "dt": dt, "threshold_fraction": 0.0, "threshold": 0.0}
            for name in subjects for dt in dts] + \
        [{"subject": name, "dt": DT, "threshold_fraction": t, "threshold": t * scale}
         for name in subjects for t in thresholds if t > 0]
    job = {"flow": flow, "subjects": subjects, "trials": trials, "seed": seed}
    return run_cells(record, grid, ("subject", "dt", "threshold_fraction"), _run_cells, job,
                     batch=1, workers=workers, path=path, desc="robustness",
                     progress=progress, ray=ray)


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    """Run ``cells`` (a subject of ``job["subjects"]``, decision step, threshold) in this
    process."""
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import protocol_trials

    use_threads(job)
    field = cached_field(job["flow"], job["seed"])
    grid = protocol_trials(field)
    chosen = grid if job["trials"] is None else grid.subset(job["trials"], job["seed"])
    out = []
    for cell in cells:
        swimmer = job["subjects"][cell["subject"]]
        swimmer = replace(swimmer, sensors=tuple(replace(s, threshold=cell["threshold"])
                                                 for s in swimmer.sensors))
        result = evaluate(field, swimmer, chosen, dt=cell["dt"], seed=job["seed"],
                          progress=False, flow_parameters=False)
        out.append({**cell, "success_rate": result.success_rate})
    return out


def curves(record: dict, subject: str) -> dict[str, np.ndarray]:
    """One subject's success against ``dt`` (at no threshold) and against ``s_min`` (at the
    default step, the no-threshold cell first)."""
    cells = [c for c in record["cells"] if c["subject"] == subject]
    by_dt = sorted((c["dt"], c["success_rate"]) for c in cells if c["threshold_fraction"] == 0)
    by_threshold = sorted((c["threshold_fraction"], c["success_rate"]) for c in cells
                          if c["dt"] == DT)
    return {"dt": np.array(by_dt).reshape(-1, 2), "threshold": np.array(by_threshold)
            .reshape(-1, 2)}


def markdown(record: dict) -> str:
    """The record as a Markdown table: a row per subject, its success against each decision
    step (no threshold), then against each threshold above zero (at the default step)."""
    p = record["parameters"]
    thresholds = [v for v in p["thresholds"] if v > 0]
    lines = ["| subject | " + " | ".join(f"dt {v:g} T" for v in p["dts"]) + " | "
             + " | ".join(f"s_min {v:g}" for v in thresholds) + " |",
             "|---" * (1 + len(p["dts"]) + len(thresholds)) + "|"]
    for subject in p["subjects"]:
        c = curves(record, subject)
        values = list(c["dt"][:, 1]) + list(c["threshold"][c["threshold"][:, 0] > 0, 1])
        lines.append(f"| {subject} | " + " | ".join(f"{100 * v:.1f} %" for v in values) + " |")
    return "\n".join(lines)


def plot(record: dict, out: str | Path) -> None:
    """Success against the decision step and against the threshold, a line per subject (PNG;
    the threshold axis is logarithmic, no threshold drawn at its left edge)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = record["parameters"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    positive = [t for t in p["thresholds"] if t > 0]
    floor = min(positive) / 3 if positive else 1e-4
    for subject in p["subjects"]:
        c = curves(record, subject)
        left.plot(c["dt"][:, 0], 100 * c["dt"][:, 1], "o-", label=subject)
        right.plot(np.maximum(c["threshold"][:, 0], floor), 100 * c["threshold"][:, 1], "o-",
                   label=subject)
    left.set(xlabel="decision step dt (T)", ylabel="success (%)", ylim=(-2, 102),
             title="against the decision step (no threshold)")
    right.set(xscale="log", xlabel="s_min / largest gradient (left edge: none)",
              ylabel="success (%)", ylim=(-2, 102),
              title=f"against the threshold (dt = {DT:g} T)")
    left.legend(fontsize=8)
    fig.suptitle(f"{p['flow']}: {p['quantity']} {p['reading']}, rules at l = {p['offset']:+g} "
                 f"{p['offset_units']}, {p['trials']} trials")
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
