"""Why the temporal-difference rules find sources where the study says they do not.

The study (appendix C2) reports that ``a = +-Omega sgn(g(x(t), t) - g(x(t - tau), t - tau))``
(tau 1, Omega 2, the raw value at the centre) fails in the laminar plume and in vortical wakes;
trailtrack's rules succeed there. This runs the candidate differences of definition side by side
with swimmers that never turn, 2,000 trials of each protocol's grid per cell:

- ``tau`` in periods T of the field (trailtrack's ``--tau``) or in the study's time unit L/U
  (both rounded to whole decision steps);
- the wake as computed, or frozen in its first frame (no pattern moves past the swimmer), to
  test whether the rule reads the pattern's advection: a comparison across time of a pattern
  moving at c is a comparison across space along x, over (c + V cos theta) tau.

    python docs/results/experiments/temporal_difference.py OUT.json [--trials 2000]
    python docs/results/experiments/temporal_difference.py OUT.json --plot FIGURE.png
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from trailtrack.analysis.evaluate import evaluate_named
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import named_protocol
from trailtrack.flows.gridded import GriddedWake
from trailtrack.flows.named import build_field
from trailtrack.swimmer import Sensor, make_swimmer

FIELDS = {"foil-re5000-st0.25": "speed", "default": "speed", "laminar-plume": "odor",
          "turbulent-plume": "odor"}
STRATEGIES = ("temporal-difference", "temporal-difference-inverse")
OMEGA, TAU = 2.0, 1.0


def frozen(wake: GriddedWake) -> GriddedWake:
    """The wake held at its first frame for every time."""
    still = {name: np.repeat(frames[:1], frames.shape[0], axis=0)
             for name, frames in wake.fields.items()}
    return GriddedWake(wake.x, wake.y, wake.t, still, wake.metadata)


def frozen_rate(flow: str, quantity: str, strategy: str, tau_periods: float, protocol: str,
                trials: int) -> float:
    """Success of a temporal-difference rule in the frozen copy of the wake ``flow``."""
    rules = named_protocol(protocol)
    field = rules.field(frozen(build_field(flow)))
    chosen = rules.trials(field).subset(trials, 0)
    sensor = Sensor(quantity, "raw", 0.0)
    swimmer = make_swimmer(strategy, sensor, omega=OMEGA, tau=tau_periods * field.period)
    return evaluate(field, swimmer, chosen, dt=rules.dt_periods(field),
                    time_limit=rules.time_limit_periods(field), progress=False,
                    hold_when_blank=rules.hold_when_blank).success_rate


def plot(record: dict, path: str) -> None:
    """Bars of each field's success under the text protocol (the study's beside it, hatched)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [("never_turn", "never turn"),
               ("temporal-difference tau 1 T", "TD, tau 1 T"),
               ("temporal-difference-inverse tau 1 T", "inverse, tau 1 T"),
               ("temporal-difference tau 1 L/U", "TD, tau 1 L/U"),
               ("temporal-difference-inverse tau 1 L/U", "inverse, tau 1 L/U"),
               ("temporal-difference tau 1 T, frozen", "TD, tau 1 T, frozen"),
               ("temporal-difference tau 1 L/U, frozen", "TD, tau 1 L/U, frozen")]
    flows = list(dict.fromkeys(row["flow"] for row in record["rows"]))
    figure, axes = plt.subplots(figsize=(11, 4.2))
    width = 0.85 / len(columns)
    for k, (key, label) in enumerate(columns):
        for p, (protocol, hatch) in enumerate((("text", None), ("study", "//"))):
            rates = [next((r.get(key, np.nan) for r in record["rows"]
                           if r["flow"] == f and r["protocol"] == protocol), np.nan)
                     for f in flows]
            x = np.arange(len(flows)) + (k - len(columns) / 2 + 0.5) * width
            axes.bar(x + (p - 0.5) * width / 2, rates, width / 2, color=f"C{k}", hatch=hatch,
                     label=label if p == 0 else None, edgecolor="white", linewidth=0.3)
    axes.axhline(0.8, color="0.4", linewidth=0.8, linestyle="--")
    names = {"foil-re5000-st0.25": "training wake (foil Re 5000)",
             "default": "default (cylinder Re 200)"}
    axes.set_xticks(np.arange(len(flows)), [names.get(f, f) for f in flows])
    axes.set_ylabel("success")
    axes.set_ylim(0, 1.05)
    axes.set_title(f"temporal-difference rules (Omega {record['omega']:g}, raw value at the "
                   f"centre), {record['trials']:,} trials; hatched: the study's protocol; "
                   "dashed: the study's 80 %", fontsize=9)
    axes.legend(fontsize=7, ncol=4, loc="upper left")
    figure.tight_layout()
    figure.savefig(path, dpi=130)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--trials", type=int, default=2000)
    parser.add_argument("--plot", help="draw OUT.json's rows to this PNG instead of running")
    args = parser.parse_args()
    if args.plot:
        with open(args.out) as record:
            plot(json.load(record), args.plot)
        return
    rows, start = [], time.perf_counter()
    for flow, quantity in FIELDS.items():
        field = build_field(flow)
        period = field.period
        for protocol in ("text", "study"):
            common = dict(quantity=quantity, reading="raw", offset=0.0, omega=OMEGA,
                          protocol=protocol, trials=args.trials, progress=False)
            row = {"flow": flow, "quantity": quantity, "protocol": protocol,
                   "period_L_per_U": period,
                   # a reading that is always 0 (below its threshold): a = 0, straight on
                   "never_turn": evaluate_named(flow, strategy="excitatory", threshold=1e300,
                                                **{**common, "reading": "transverse"}
                                                )["success_rate"]}
            step = named_protocol(protocol).dt_periods(field)
            whole = [round(tau / step) * step for tau in (TAU, TAU / period)]  # whole steps
            for strategy in STRATEGIES:
                for unit, tau in zip(("T", "L/U"), whole, strict=True):
                    row[f"{strategy} tau 1 {unit}"] = evaluate_named(
                        flow, strategy=strategy, tau=tau, **common)["success_rate"]
                    if flow in ("foil-re5000-st0.25", "default"):
                        row[f"{strategy} tau 1 {unit}, frozen"] = frozen_rate(
                            flow, quantity, strategy, tau, protocol, args.trials)
            rows.append(row)
            print(json.dumps(row), flush=True)
    with open(args.out, "w") as out:
        json.dump({"trials": args.trials, "omega": OMEGA, "tau": TAU, "rows": rows,
                   "wall_s": time.perf_counter() - start}, out, indent=2)


if __name__ == "__main__":
    main()
