"""Benchmark: Ray's cost against the local worker processes, on the same sweep in the same run.

The sweep (``--cells`` x ``--cells`` cells of offset by turning radius, ``--trials`` trials each
(default: the 76,500 of the protocol),
excitatory rule, transverse speed, in the shipped default wake) runs twice from scratch: on
``--workers`` local worker processes, then as Ray tasks on a local Ray cluster of as many CPUs
(``--ray local``), starting the cluster included. Prints one JSON line: both wall times, their
ratio (target: Ray within 15 % on 2 CPUs for 64 cells), whether the two records are the same
bytes, and the machine.

    python benchmarks/ray_overhead.py [--cells 8] [--trials full] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

if __name__ == "__main__":  # not in worker processes: they import this file without its folder
    from machine import machine
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]


def main() -> None:
    from trailtrack.analysis.sweep import sweep

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", "--flow", dest="flow", default="default")
    parser.add_argument("--cells", type=int, default=8, help="cells per axis")
    parser.add_argument("--trials", default="full", help="'full' or a number per cell")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    trials = None if args.trials == "full" else int(args.trials)
    options = {"strategies": ("excitatory",), "offsets": np.linspace(-0.75, 0.75, args.cells),
               "radii": np.geomspace(0.025, 0.5, args.cells), "trials": trials,
               "workers": args.workers, "progress": False}
    folder = Path(tempfile.mkdtemp(prefix="ray-overhead-"))
    sweep(args.flow, **{**options, "radii": options["radii"][:1], "offsets": [0.0],
                        "trials": 10, "workers": 1})  # the kernels compiled and cached
    walls = {}
    for name, ray in (("processes", None), ("ray", "local")):
        start = time.perf_counter()
        sweep(args.flow, **options, ray=ray, path=folder / f"{name}.json")
        walls[name] = time.perf_counter() - start
    print(json.dumps({
        "benchmark": "Ray against local worker processes, one sweep each",
        "flow": args.flow, "cells": args.cells**2, "trials_per_cell": args.trials,
        "workers": args.workers, "processes_wall_s": round(walls["processes"], 2),
        "ray_wall_s": round(walls["ray"], 2),
        "ray_over_processes": round(walls["ray"] / walls["processes"], 3), "target": 1.15,
        "same_bytes": (folder / "ray.json").read_bytes()
        == (folder / "processes.json").read_bytes(),
        "machine": machine()}))


if __name__ == "__main__":
    main()
