"""A survey of the Braitenberg rules in one field: every sensed quantity, reading, sensor side
and sign, on the same trials; saved cell by cell, so an interrupted survey resumes."""

from __future__ import annotations

import itertools
from pathlib import Path

from tqdm.auto import tqdm

from trailtrack.core.constants import DT, OMEGA, SPEED, TIME_LIMIT
from trailtrack.core.records import resumed_record, write_json
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import Trials
from trailtrack.dynamics.rollout_cuda import check_device
from trailtrack.flows.base import QUANTITIES, Field
from trailtrack.swimmer import Sensor, make_swimmer

STRATEGIES = ("excitatory", "inhibitory")


def survey(
    field: Field,
    trials: Trials,
    *,
    readings: tuple[str, ...] = ("transverse", "longitudinal"),
    offsets: tuple[float, ...] = (-0.25, 0.25),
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
) -> dict:
    """Success rates of both Braitenberg rules for every quantity of ``field``, every reading
    and every sensor offset (in wavelengths of the field), with decisions every ``dt`` and
    trials of ``time_limit`` (periods T).

    ``threshold`` is the detection threshold s_min, or with ``relative_threshold`` its fraction
    of each quantity's largest gradient (:meth:`~flows.base.Field.gradient_scale`). With
    ``path``, the record is rewritten atomically after each cell, and cells already in a record
    made with the same parameters are not run again. ``device``: where the rules run
    (:func:`dynamics.evaluation.evaluate`).
    """
    parameters = {"field": field.describe(), "n_trials": len(trials),
                  "trial_ids_sum": int(trials.trial_id.sum()), "omega": omega, "speed": speed,
                  "dt_periods": dt, "time_limit_periods": time_limit, "threshold": threshold,
                  "relative_threshold": relative_threshold, "seed": seed}
    if check_device(device) != "cpu":  # records made before the devices stay resumable
        parameters["device"] = device
    record = resumed_record(path, parameters)
    done = {(c["quantity"], c["reading"], c["offset_lambda"], c["strategy"])
            for c in record["cells"]}
    cells = list(itertools.product(field.quantities, readings, offsets, STRATEGIES))
    s_min = {q: threshold * (field.gradient_scale(q) if relative_threshold else 1.0)
             for q in field.quantities}
    for quantity, reading, offset, strategy in tqdm(cells, desc="survey", unit="cell",
                                                    disable=not progress):
        if (quantity, reading, offset, strategy) in done:
            continue
        sensor = Sensor(quantity, reading, offset * field.wavelength, s_min[quantity])
        result = evaluate(field, make_swimmer(strategy, sensor, omega=omega, speed=speed),
                          trials, dt=dt, time_limit=time_limit, seed=seed, progress=False,
                          device=device)
        record["cells"].append({
            "quantity": quantity, "reading": reading, "offset_lambda": offset,
            "strategy": strategy, "threshold": s_min[quantity],
            "success_rate": result.success_rate,
            "arrival_time_periods_mean": result.summary()["arrival_time_periods"]["mean"],
        })
        if path is not None:
            write_json(path, record)
    return record


def survey_named(flow: str, *, protocol: str = "text", trials: int | None = None,
                 omega: float = OMEGA, speed: float = SPEED, threshold: float = 0.0,
                 relative_threshold: bool = False, seed: int = 0,
                 path: str | Path | None = None, progress: bool = True,
                 device: str = "cpu") -> dict:
    """:func:`survey` of the field named ``flow`` (``flows.named.build_field``'s name; the
    turbulent plume seeded by ``seed``) under the named ``protocol``
    (:data:`dynamics.protocol.PROTOCOLS`: its domain, starts, step and limit) on ``trials`` of
    its trials drawn at random (None: all of them)."""
    from trailtrack.dynamics.protocol import named_protocol
    from trailtrack.flows.named import build_field

    rules = named_protocol(protocol)
    check_device(device)  # before the field is built (a turbulent plume takes a while)
    field = rules.field(build_field(flow, seed=seed, duration=rules.time_limit + 1.0))
    grid = rules.trials(field)
    chosen = grid if trials is None else grid.subset(trials, seed)
    return survey(field, chosen, omega=omega, speed=speed, dt=rules.dt_periods(field),
                  time_limit=rules.time_limit_periods(field), threshold=threshold,
                  relative_threshold=relative_threshold, seed=seed, path=path,
                  progress=progress, device=device)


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
