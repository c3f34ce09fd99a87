"""Does the stored precision of a wake change success rates? Both Braitenberg rules, every
quantity, on the same trials, in a full-resolution wake and in copies stored coarser (every
n-th grid point) and/or as 16-bit integers, with no detection threshold and with one relative
to each quantity's largest gradient.

    python benchmarks/wake_storage.py [--wake cylinder-re200] [--trials 15000]
        [--storage 1:float32 --storage 3:int16 ...] [--threshold 0.001] [--json out.json]

The default compares the full-resolution cylinder wake at Re 200 (generated into the cache on
first use, about 5 minutes) with the shipped default's storage (stride 3, int16) and the
steps between. Prints one line per rule and quantity, success rates in per cent.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from machine import machine

from trailtrack.analysis.survey import survey
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.catalogue import open_wake
from trailtrack.flows.gridded import GriddedWake


def stored(wake: GriddedWake, stride: int, precision: str, folder: Path) -> GriddedWake:
    """``wake`` after a round trip through a file with this stride and precision."""
    path = folder / f"stride{stride}-{precision}.npz"
    box = (wake.x[0], wake.x[-1], wake.y[0], wake.y[-1])
    wake.cropped(box, stride).save(path, precision=precision)
    return GriddedWake.load(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wake", default="cylinder-re200",
                        help="full-resolution wake: a catalogue name or a .npz file")
    parser.add_argument("--trials", type=int, default=15_000, help="seeded protocol subset")
    parser.add_argument("--storage", action="append", default=None,
                        help="STRIDE:PRECISION (float32 or int16); repeatable")
    parser.add_argument("--threshold", type=float, default=1e-3,
                        help="relative detection threshold of the second comparison")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    storages = [tuple(s.split(":")) for s in
                (args.storage or ["1:float32", "2:float32", "3:float32", "3:int16"])]
    full = open_wake(args.wake)
    trials = protocol_trials(full).subset(args.trials, seed=args.seed)
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for stride, precision in storages:
            wake = stored(full, int(stride), precision, Path(tmp))
            spacing = float(wake.x[1] - wake.x[0])
            for threshold in (0.0, args.threshold):
                record = survey(wake, trials, readings=("transverse",), offsets=(-0.25,),
                                threshold=threshold, relative_threshold=True, seed=args.seed,
                                progress=False)
                key = f"{spacing:.2f} L {precision}, s_min {threshold:g} max"
                results[key] = {f"{c['strategy'][:2]} {c['quantity']}": c["success_rate"]
                                for c in record["cells"]}
                print(json.dumps({"case": key, "success_rate": results[key],
                                  "machine": machine()}), flush=True)
    columns = list(results)
    rows = list(next(iter(results.values())))
    print("\n| rule | " + " | ".join(columns) + " |")
    print("|" + "---|" * (len(columns) + 1))
    for row in rows:
        print(f"| {row} | " + " | ".join(f"{100 * results[c][row]:.1f}" for c in columns) + " |")
    if args.json:
        args.json.write_text(json.dumps({"wake": args.wake, "trials": args.trials,
                                         "seed": args.seed, "offset_lambda": -0.25,
                                         "reading": "transverse", "success_rate": results},
                                        indent=2))


if __name__ == "__main__":
    main()
