"""Benchmark: a wake's lattice on several MPI processes beside busy processes, with MPICH's
waiting as trailtrack sets it (``core.mpi.YIELDING``: a waiting process sleeps after a few empty
polls) and as MPICH leaves it (spinning), against the same run on an idle machine and on one
process, all in the same run.

A coarse catalogue wake is generated (its transient shortened if asked): on one process and on
``--processes`` with nothing else running, then beside ``--busy`` spinning processes (pure
Python loops, one core each) on one process, and on ``--processes`` with each waiting setting.
Each run's metadata gives its lattice steps and run time (pylbm's build excluded). Prints one
JSON line, with the machine.

    python benchmarks/cfd_load.py [--wake cylinder-re200] [--cells-per-length 8]
        [--transient L/U] [--processes 2] [--busy 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from machine import machine

from trailtrack.core import mpi
from trailtrack.flows.catalogue import CATALOGUE

SPINNING = {"MPIR_CVAR_CH4_PROGRESS_THROTTLE": "0"}
"""MPICH's own waiting: poll without sleeping."""


def timed(name: str, processes: int, overrides: dict, env: dict[str, str]) -> float:
    """Milliseconds per lattice step of one shortened run (``env`` set meanwhile)."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        metadata = CATALOGUE[name].generate(progress=False, processes=processes,
                                            **overrides).metadata
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return round(1e3 * metadata["run_wall_time_s"] / metadata["lattice_steps"], 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wake", default="cylinder-re200", choices=sorted(CATALOGUE))
    parser.add_argument("--cells-per-length", type=int, default=8)
    parser.add_argument("--transient", type=float, default=None,
                        help="L/U before the frames [default: the recipe's]")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--busy", type=int, default=1, help="spinning processes beside")
    args = parser.parse_args()
    overrides = {"cells_per_length": args.cells_per_length}
    if args.transient is not None:
        overrides["transient"] = args.transient
    n = args.processes
    result = {"benchmark": "a wake's lattice on MPI processes beside busy ones",
              "wake": args.wake, **overrides, "processes": n, "busy": args.busy,
              "yielding": mpi.YIELDING, "ms_per_step": {}, "machine_idle": machine()}
    steps = result["ms_per_step"]
    steps["idle, 1 process"] = timed(args.wake, 1, overrides, {})
    steps[f"idle, {n} processes"] = timed(args.wake, n, overrides, {})
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(args.busy)]
    try:
        steps["busy, 1 process"] = timed(args.wake, 1, overrides, {})
        steps[f"busy, {n} processes, yielding"] = timed(args.wake, n, overrides, {})
        steps[f"busy, {n} processes, spinning"] = timed(args.wake, n, overrides, SPINNING)
        result["machine_busy"] = machine()
    finally:
        for loop in loops:
            loop.kill()
    idle = steps[f"idle, {n} processes"]
    result["slowdown_under_load"] = {
        "yielding": round(steps[f"busy, {n} processes, yielding"] / idle, 2),
        "spinning": round(steps[f"busy, {n} processes, spinning"] / idle, 2),
        "one process": round(steps["busy, 1 process"] / idle, 2)}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
