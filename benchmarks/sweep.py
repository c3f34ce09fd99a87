"""Benchmark: the default sweep (16 x 16 cells of offset by turning radius, 76,500 trials each,
excitatory rule, transverse speed) in the shipped default wake. Prints its wall time and
agent-steps per second; the target is under 30 minutes on 2 cores. ``--trials`` runs a
subset per cell for a quicker look (the full figures scale with it).

    python benchmarks/sweep.py [--field default] [--trials full] [--workers 2] [--out DIR]
                               [--device cuda]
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
    parser.add_argument("--trials", default="full", help="'full' or a number per cell")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--cells", type=int, default=16, help="cells per axis")
    parser.add_argument("--out", default=None, help="keep sweep.json here (resumes)")
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    args = parser.parse_args()
    trials = None if args.trials == "full" else int(args.trials)
    out = Path(args.out or tempfile.mkdtemp(prefix="sweep-"))
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    record = sweep(args.flow, strategies=("excitatory",),
                   offsets=np.linspace(-0.75, 0.75, args.cells),
                   radii=np.geomspace(0.025, 0.5, args.cells), trials=trials,
                   workers=args.workers, path=out / "sweep.json", device=args.device)
    wall = time.perf_counter() - start
    steps = sum(c["agent_steps"] for c in record["cells"])
    print(json.dumps({"flow": args.flow, "device": args.device, "cells": len(record["cells"]),
                      "trials_per_cell": args.trials, "wall_time_s": wall,
                      "agent_steps": steps, "agent_steps_per_s": steps / wall,
                      "target_s": 1800, "record": str(out / "sweep.json"),
                      "machine": machine()}))


if __name__ == "__main__":
    main()
