"""Benchmark: a catalogue wake's lattice on several MPI processes against one, in the same run.

The wake (default ``foil-re5000-st0.25`` at its full resolution) is generated twice with a
shortened transient (``--transient``, in L/U; the frames as in the full run): on one process,
then on ``--processes`` (``wake generate --processes``). Each run's metadata gives its lattice
steps and its run time (pylbm's build excluded), so the time per step, the lattice updates per
second and the speed-up; the whole run's time is projected from the steps the catalogue's copy
of the wake took (its metadata), where there is one. Prints one JSON line, with the machine.

    python benchmarks/cfd_processes.py [--wake foil-re5000-st0.25] [--transient 2]
        [--processes 2] [--cells-per-length N]
"""

from __future__ import annotations

import argparse
import json

from machine import machine

from trailtrack.core.validation import ParameterError
from trailtrack.flows.catalogue import CATALOGUE, WakeRecipe, open_wake


def timed(recipe: WakeRecipe, processes: int, overrides: dict) -> dict:
    """One shortened run of ``recipe`` on ``processes``: its steps, cells and times."""
    metadata = recipe.generate(progress=False, processes=processes, **overrides).metadata
    nx, ny = metadata["lattice_cells"]
    cells = nx * ny
    per_step = metadata["run_wall_time_s"] / metadata["lattice_steps"]
    return {"processes": processes, "lattice_steps": metadata["lattice_steps"],
            "build_s": round(metadata["build_time_s"], 1),
            "run_s": round(metadata["run_wall_time_s"], 1), "ms_per_step": round(1e3 * per_step, 2),
            "million_cell_updates_per_s": round(cells / per_step / 1e6, 1), "cells": cells}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wake", default="foil-re5000-st0.25", choices=sorted(CATALOGUE))
    parser.add_argument("--transient", type=float, default=2.0, help="L/U before the frames")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--cells-per-length", type=int, default=None)
    args = parser.parse_args()
    recipe = CATALOGUE[args.wake]
    overrides = {"transient": args.transient}
    if args.cells_per_length is not None:
        overrides["cells_per_length"] = args.cells_per_length
    runs = [timed(recipe, n, overrides) for n in (1, args.processes)]
    result = {"benchmark": "a wake's lattice on several MPI processes against one",
              "wake": args.wake, **overrides, "runs": runs,
              "speed_up": round(runs[0]["ms_per_step"] / runs[1]["ms_per_step"], 2)}
    try:
        whole = open_wake(args.wake, progress=False).metadata
    except ParameterError:  # not generated here: no projection
        whole = {}
    if "lattice_steps" in whole and args.cells_per_length in (None, whole["cells_per_length"]):
        result["whole_run_steps"] = whole["lattice_steps"]
        result["whole_run_min"] = {
            run["processes"]: round(run["ms_per_step"] * whole["lattice_steps"] / 6e4, 1)
            for run in runs}
    print(json.dumps({**result, "machine": machine()}))


if __name__ == "__main__":
    main()
