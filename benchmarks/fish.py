"""Benchmark: physics steps of the three-link fish, with and without the water's forces.

One fish, and a school of 64 fish in one model (the batched evaluator's layout), each stepped
with the per-link forces of the flow (water sampled from the shipped cylinder wake, forces by
:class:`swimmer.fish.LinkForces`, applied through ``xfrc_applied``) and without (the same model,
no forces), in the same run. Prints JSON: microseconds per fish-step and the forcing's cost.

    python benchmarks/fish.py [--fish 64] [--seconds 2] [--field default]
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np
from machine import machine

from trailtrack.flows.named import build_field
from trailtrack.models import school_model
from trailtrack.swimmer.fish import FlowForcing, Gait, LinkForces


def run(field, n_fish: int, seconds: float, forced: bool) -> float:
    """Microseconds per fish-step of a school of ``n_fish`` swimming the default gait."""
    model = mujoco.MjModel.from_xml_string(
        school_model(n_fish, (), field.bounds.as_tuple(), field.source))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for i in range(n_fish):
        adr = model.joint(f"fish{i}/x").qposadr[0]
        data.qpos[adr:adr + 3] = -8.0 + 6.0 * rng.random(), -1.5 + 3.0 * rng.random(), 0.0
    mujoco.mj_forward(model, data)
    forcing = FlowForcing(LinkForces(model), field)
    gait = Gait()
    steps = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        data.ctrl[:] = np.tile(gait.targets(data.time), n_fish)
        if forced:
            forcing.apply(data, data.time)
        mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)
    return 1e6 * (time.perf_counter() - start) / (steps * n_fish)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fish", type=int, default=64, help="fish in the batched model")
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time per run")
    parser.add_argument("--field", "--flow", dest="flow", default="default",
                        help="field that pushes the fish")
    args = parser.parse_args()
    field = build_field(args.flow)
    run(field, 2, 0.02, True)  # compiles the force kernels
    figures = {}
    for label, n in (("one_fish", 1), (f"school_of_{args.fish}", args.fish)):
        unforced = run(field, n, args.seconds, False)
        forced = run(field, n, args.seconds, True)
        figures[label] = {"unforced_us_per_fish_step": unforced,
                          "forced_us_per_fish_step": forced,
                          "forcing_cost_ratio": forced / unforced}
    print(json.dumps({"benchmark": "fish", "flow": args.flow, "seconds": args.seconds,
                      **figures, "machine": machine()}))


if __name__ == "__main__":
    main()
