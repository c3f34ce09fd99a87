"""Grids of protocol runs: cells in worker processes or Ray tasks, a record saved after every
batch.

A study (a sweep, the temporal strategies, the fish controller) is a list of cells, each a few
keys that say what to run. Finished cells live in a record (``trailtrack.core.records``), rewritten
atomically as results come in, so an interrupted study resumes with only the missing cells.
Workers (:mod:`core.pool`: spawned processes, or Ray tasks on a cluster) run one numba thread
each and take a batch of cells at a time, since a field's kernels load once per process. A
record holds results only, no timings, so the same study gives the same bytes wherever it ran.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from trailtrack.core.memory import check_memory
from trailtrack.core.pool import check_ray, worker_pool
from trailtrack.core.records import write_json
from trailtrack.core.validation import ParameterError, output_folder

Cell = dict
Worker = Callable[[dict, list[Cell]], list[dict]]

CELL_BYTES = 1024
"""The memory one cell of a study takes, in bytes: its grid entry, its result and its share of
the record's JSON (about 0.8 KiB for a sweep's cell), rounded up."""


def check_cells(count: int, what: str, lower: str) -> None:
    """Refuse, before the grid is made, a study ``what`` ("a sweep") of ``count`` cells whose
    record would not fit in memory (:func:`core.memory.check_memory`); ``lower``: what to
    lower."""
    check_memory(f"{what} of {count:,} cells", count * CELL_BYTES, lower)


def run_cells(record: dict, grid: list[Cell], keys: tuple[str, ...], worker: Worker,
              job: dict, *, batch: int, workers: int | None, path: str | Path | None,
              desc: str, progress: bool = True, ray: str | None = None) -> dict:
    """Run ``worker(job, cells)`` over the cells of ``grid`` that ``record`` does not hold yet
    (a cell is known by its values of ``keys``), in batches of ``batch`` cells on ``workers``
    processes (default: one per core; in this process, all its threads, when one process or
    one batch is all there is) or, given a Ray address ``ray``, as Ray tasks
    (:func:`core.pool.worker_pool`), appending each result to ``record["cells"]`` and saving
    the record to ``path`` after every batch; at the end the cells are sorted by ``keys`` and
    saved, so the record is the same whichever ran them. ``worker`` must be a module-level
    function."""

    def key(cell: Cell) -> tuple:
        return tuple(cell[k] for k in keys)

    done = {key(cell) for cell in record["cells"]}
    todo = [cell for cell in grid if key(cell) not in done]
    batches = [todo[i:i + batch] for i in range(0, len(todo), batch)]
    here = ray is None and min(workers or os.cpu_count() or 1, len(batches)) <= 1
    job = {**job, "threads": None if here else 1}

    def collect(finished: Iterator[list[dict]]) -> None:
        for results in finished:
            record["cells"].extend(results)
            save(record, path)
            bar.update(len(results))

    with tqdm(total=len(todo), desc=desc, unit="cell", disable=not progress) as bar:
        if here:
            collect(worker(job, cells) for cells in batches)
        elif batches:
            with worker_pool(workers, ray, tasks=len(batches)) as pool:
                collect(f.result() for f in as_completed(
                    [pool.submit(worker, job, cells) for cells in batches]))
    record["cells"].sort(key=key)
    save(record, path)
    return record


def cell_workers(device: str, workers: int | None, ray: str | None) -> int | None:
    """The ``workers`` a study whose rules may run on ``device`` gives :func:`run_cells`: one
    on the GPU, where the cells run one after another in this process (``workers`` above one
    or a Ray address refused there, in one line), else ``workers`` (``ray`` checked)."""
    from trailtrack.dynamics.rollout_cuda import check_device

    if device == "cuda" and (workers not in (None, 1) or ray is not None):
        raise ParameterError("device cuda runs the cells in one process, one after another "
                             "on the GPU; leave out workers (or give 1) and ray")
    check_ray(ray, workers)
    return 1 if check_device(device) == "cuda" else workers


def save(record: dict, path: str | Path | None) -> None:
    """Write ``record`` to ``path`` atomically (nothing without a path)."""
    if path is not None:
        write_json(path, record)


def use_threads(job: dict) -> None:
    """Give this worker process the numba threads the job allows."""
    if job.get("threads"):
        import numba

        numba.set_num_threads(job["threads"])


@functools.cache
def cached_field(flow: str, seed: int, duration: float = 201.0):
    """The field of a study, built (a wake: read from disk) once per process."""
    from trailtrack.flows.named import build_field

    return build_field(flow, seed=seed, duration=duration)


def named_setting(flow: str, protocol: str, trials: int | None, seed: int):
    """The named ``protocol``'s rules (:func:`dynamics.protocol.named_protocol`), the field
    ``flow`` placed in its domain (cached per process) and ``trials`` of its trials drawn with
    ``seed`` (None: all of them): what a study's worker rebuilds from the names it is sent."""
    from trailtrack.dynamics.protocol import named_protocol

    rules = named_protocol(protocol)
    field = rules.field(cached_field(flow, seed, rules.time_limit + 1.0))
    grid = rules.trials(field)
    return rules, field, grid if trials is None else grid.subset(trials, seed)


def cell_grid(cells: list[Cell], value: str, rows: tuple[str, Sequence[float]],
              columns: tuple[str, Sequence[float]], where: dict | None = None) -> np.ndarray:
    """``value`` of the cells that match ``where`` on a grid: ``grid[i, j]`` is the cell whose
    ``rows[0]`` is nearest ``rows[1][i]`` and whose ``columns[0]`` is nearest
    ``columns[1][j]`` (a record's floats may be rounded); NaN where no cell is."""
    (row_key, row_values), (column_key, column_values) = rows, columns
    ys, xs = np.asarray(row_values, float), np.asarray(column_values, float)
    grid = np.full((ys.size, xs.size), np.nan)
    for cell in cells:
        if all(cell[k] == v for k, v in (where or {}).items()):
            grid[np.argmin(np.abs(ys - cell[row_key])),
                 np.argmin(np.abs(xs - cell[column_key]))] = cell[value]
    return grid


def percent_table(grid: np.ndarray, corner: str, rows: list[str], columns: list[str]) -> str:
    """A Markdown table of ``grid`` (fractions) in percent, labelled ``rows`` x ``columns``
    (``corner``: what the rows and columns are), blank where a cell is missing."""
    lines = [f"| {corner} | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for label, row in zip(rows, grid, strict=True):
        lines.append(f"| {label} | " + " | ".join(
            "" if np.isnan(v) else f"{100 * v:.0f}" for v in row) + " |")
    return "\n".join(lines)


def study_in_folder(study: Callable[..., dict], plot: Callable[[dict, Path], None],
                    out: str | Path, name: str, restart: bool = False, **options) -> dict:
    """Run ``study(**options)`` into the folder ``out`` (made if need be): its record saved to
    (and resumed from, unless ``restart``) ``out/NAME.json``, drawn by ``plot`` to
    ``out/NAME.png``. Returns the record."""
    out = output_folder("out", out)
    out.mkdir(parents=True, exist_ok=True)
    if restart:
        (out / f"{name}.json").unlink(missing_ok=True)
    record = study(**options, path=out / f"{name}.json")
    plot(record, out / f"{name}.png")
    return record
