"""A survey of the Braitenberg rules in one field: every sensed quantity, reading, sensor side
and sign, on the same trials; cells run in worker processes or Ray tasks and an interrupted
survey resumes (see :mod:`analysis.cells`)."""

from __future__ import annotations

import itertools
from pathlib import Path

from trailtrack.analysis.cells import cell_workers, named_setting, run_cells, use_threads
from trailtrack.core.constants import DT, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.records import resumed_record
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import Trials
from trailtrack.flows.base import QUANTITIES, Field
from trailtrack.swimmer import Sensor, make_swimmer

STRATEGIES = ("excitatory", "inhibitory")
READINGS = ("transverse", "longitudinal")
OFFSETS = (-0.25, 0.25)
"""The sensor's readings and offsets (in wavelengths) a survey covers unless told."""
KEYS = ("quantity", "reading", "offset_lambda", "strategy")
"""What tells a survey's cells apart (its record is sorted by them)."""


def survey(
    field: Field,
    trials: Trials,
    *,
    readings: tuple[str, ...] = READINGS,
    offsets: tuple[float, ...] = OFFSETS,
    omega: float = OMEGA,
    speed: float = SPEED,
    dt: float = DT,
    time_limit: float = TIME_LIMIT,
    threshold: float = 0.0,
    relative_threshold: bool = False,
    seed: int = 0,
    path: str | Path | None = None,
    progress: bool = True,
    device: str = "cpu",
    workers: int | None = 1,
    ray: str | None = None,
) -> dict:
    """Success rates of both Braitenberg rules for every quantity of ``field``, every reading
    and every sensor offset (in wavelengths of the field), with decisions every ``dt`` and
    trials of ``time_limit`` (periods T).

    ``threshold`` is the detection threshold s_min, or with ``relative_threshold`` its fraction
    of each quantity's largest gradient (:meth:`~flows.base.Field.gradient_scale`). With
    ``path``, the record is rewritten atomically after each batch of cells, and cells already
    in a record made with the same parameters are not run again. ``device``: where the rules
    run (:func:`dynamics.evaluation.evaluate`). The cells run in this process unless
    ``workers`` (None: one per core) or ``ray`` say otherwise; ``field`` and ``trials`` then
    travel to every worker (:func:`survey_named` sends their names instead).
    """
    return _survey(field, trials, {"field": field, "trials": trials}, readings=readings,
                   offsets=offsets, omega=omega, speed=speed, dt=dt, time_limit=time_limit,
                   threshold=threshold, relative_threshold=relative_threshold, seed=seed,
                   path=path, progress=progress, device=device,
                   workers=cell_workers(device, workers, ray), ray=ray)


def survey_named(flow: str, *, protocol: str = "text", trials: int | None = None,
                 omega: float = OMEGA, speed: float = SPEED, threshold: float = 0.0,
                 relative_threshold: bool = False, seed: int = 0,
                 path: str | Path | None = None, progress: bool = True,
                 device: str = "cpu", workers: int | None = None,
                 ray: str | None = None) -> dict:
    """:func:`survey` of the field named ``flow`` (``flows.named.build_field``'s name; the
    turbulent plume seeded by ``seed``) under the named ``protocol``
    (:data:`dynamics.protocol.PROTOCOLS`: its domain, starts, step and limit) on ``trials`` of
    its trials drawn at random (None: all of them); its cells on ``workers`` processes (None:
    one per core) or as Ray tasks (``ray``: a Ray address), each rebuilding the field from its
    name."""
    from trailtrack.dynamics.protocol import named_protocol

    named_protocol(protocol)
    workers = cell_workers(device, workers, ray)  # before the field (a turbulent plume is slow)
    rules, field, chosen = named_setting(flow, protocol, trials, seed)
    return _survey(field, chosen, {"flow": flow, "protocol": protocol, "trials": trials},
                   omega=omega, speed=speed, dt=rules.dt_periods(field),
                   time_limit=rules.time_limit_periods(field), threshold=threshold,
                   relative_threshold=relative_threshold, seed=seed, path=path,
                   progress=progress, device=device, workers=workers, ray=ray)


def _survey(field: Field, trials: Trials, setting: dict, *, omega: float, speed: float,
            dt: float, time_limit: float, threshold: float, relative_threshold: bool, seed: int,
            path: str | Path | None, progress: bool, device: str, workers: int | None,
            ray: str | None, readings: tuple[str, ...] = READINGS,
            offsets: tuple[float, ...] = OFFSETS) -> dict:
    """:func:`survey`, its workers rebuilding the field and trials from ``setting`` (the
    objects themselves, or the names :func:`analysis.cells.named_setting` takes) and its
    ``workers`` those :func:`analysis.cells.cell_workers` gave."""
    parameters = {"field": field.describe(), "n_trials": len(trials),
                  "trial_ids_sum": int(trials.trial_id.sum()), "omega": omega, "speed": speed,
                  "dt_periods": dt, "time_limit_periods": time_limit, "threshold": threshold,
                  "relative_threshold": relative_threshold, "seed": seed}
    if device != "cpu":  # records made before the devices stay resumable
        parameters["device"] = device
    record = resumed_record(path, parameters)
    s_min = {q: threshold * (field.gradient_scale(q) if relative_threshold else 1.0)
             for q in field.quantities}
    grid = [{"quantity": q, "reading": r, "offset_lambda": o, "strategy": s,
             "threshold": s_min[q]}
            for q, r, o, s in itertools.product(field.quantities, readings, offsets, STRATEGIES)]
    job = {**setting, "omega": omega, "speed": speed, "dt": dt, "time_limit": time_limit,
           "seed": seed, "device": device}
    return run_cells(record, grid, KEYS, _run_cells, job, batch=len(STRATEGIES),
                     workers=workers, path=path, desc="survey",
                     progress=progress, ray=ray)


def _run_cells(job: dict, cells: list[dict]) -> list[dict]:
    """Run ``cells`` (quantity, reading, offset in wavelengths, rule, threshold) in this
    process."""
    use_threads(job)
    if "flow" in job:
        _, field, trials = named_setting(job["flow"], job["protocol"], job["trials"],
                                         job["seed"])
    else:
        field, trials = job["field"], job["trials"]
    out = []
    for cell in cells:
        sensor = Sensor(cell["quantity"], cell["reading"],
                        cell["offset_lambda"] * field.wavelength, cell["threshold"])
        swimmer = make_swimmer(cell["strategy"], sensor, omega=job["omega"], speed=job["speed"])
        result = evaluate(field, swimmer, trials, dt=job["dt"], time_limit=job["time_limit"],
                          seed=job["seed"], progress=False, device=job["device"])
        out.append({**cell, "success_rate": result.success_rate,
                    "arrival_time_periods_mean": result.summary()["arrival_time_periods"][
                        "mean"]})
    return out


def markdown_table(record: dict) -> str:
    """The survey as a Markdown table: a row per quantity and reading, a column per sensor
    offset and rule."""
    cells = record["cells"]
    offsets = sorted({c["offset_lambda"] for c in cells})
    columns = [(o, s) for o in offsets for s in STRATEGIES]
    header = "| quantity | reading | " + " | ".join(
        f"l = {o:+g} lambda, {s[:2]}" for o, s in columns) + " |"
    lines = [header, "|" + "---|" * (2 + len(columns))]
    rows = sorted({(c["quantity"], c["reading"]) for c in cells},
                  key=lambda r: (QUANTITIES.index(r[0]), r[1]))
    rates = {(c["quantity"], c["reading"], c["offset_lambda"], c["strategy"]): c["success_rate"]
             for c in cells}
    for quantity, reading in rows:
        values = [rates.get((quantity, reading, o, s)) for o, s in columns]
        lines.append(f"| {quantity} | {reading} | " + " | ".join(
            "" if v is None else f"{100 * v:.1f} %" for v in values) + " |")
    return "\n".join(lines)
