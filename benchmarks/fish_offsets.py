"""Success against the sensor offset: the three-link fish beside the unicycle, same starts.

Both Braitenberg rules on the transverse gradient of the traveling wave, the sensor at each
offset ``l`` (in L) along the body axis, on the same seeded protocol subset; the unicycle with
the protocol's defaults (V = 0.25, Omega = 3), the fish with its default gait and gain. Prints
a Markdown table and, with ``--json``, writes it with every parameter.

    python benchmarks/fish_offsets.py [--trials 500] [--offsets -0.5 -0.25 0 0.25 0.5]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from machine import machine

from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.dynamics.school import evaluate_fish
from trailtrack.flows import TravelingWave
from trailtrack.swimmer import Sensor, make_swimmer
from trailtrack.swimmer.fish import BraitenbergGait


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--offsets", type=float, nargs="+", default=[-0.5, -0.25, 0.0, 0.25,
                                                                      0.5])
    parser.add_argument("--time-limit", type=float, default=200.0, help="in periods T")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    wave = TravelingWave()
    trials = protocol_trials(wave).subset(args.trials, seed=args.seed)
    rows = []
    for offset in args.offsets:
        sensor = Sensor("speed", "transverse", offset)
        row = {"offset_L": offset}
        for strategy, sign in (("excitatory", 1), ("inhibitory", -1)):
            unicycle = evaluate(wave, make_swimmer(strategy, sensor), trials,
                                time_limit=args.time_limit, seed=args.seed, progress=False)
            fish = evaluate_fish(wave, sensor, BraitenbergGait(sign), trials,
                                 time_limit=args.time_limit, seed=args.seed, progress=False)
            row[f"unicycle_{strategy}"] = unicycle.success_rate
            row[f"fish_{strategy}"] = fish.success_rate
            row[f"fish_{strategy}_arrival_T"] = fish.summary()["arrival_time_periods"]["mean"]
        rows.append(row)
        print(json.dumps({**row, "machine": machine()}), flush=True)
    print("\n| l (L) | unicycle ex | unicycle in | fish ex | fish in |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['offset_L']:+.2f} | {100 * r['unicycle_excitatory']:.1f} % | "
              f"{100 * r['unicycle_inhibitory']:.1f} % | {100 * r['fish_excitatory']:.1f} % | "
              f"{100 * r['fish_inhibitory']:.1f} % |")
    if args.json:
        args.json.write_text(json.dumps({"trials": args.trials, "seed": args.seed,
                                         "time_limit_periods": args.time_limit,
                                         "field": wave.describe(), "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
