"""Benchmark: a trained policy over protocol trials, its actor compiled (single precision, the
rational tanh: :mod:`swimmer.network`) against the same actor in numpy's float64 (what
``evaluate --policy`` ran before), in one run, on the same trials and field.

    python benchmarks/policy.py [--field foil-re5000-st0.25] [--trials 5000] [--seed 0]

The policy is the study's actor (2 -> 64 -> 32 -> 1, tanh, squashed) initialised from
``--seed``: the cost of a decision does not depend on what the network learned, and an
untrained one swims to the time limit, the longest episodes. Prints agent-steps per second of
both, their ratio, the share of equal outcomes, and the machine.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from machine import machine


class NumpyPolicy:
    """The actor in numpy's float64 (``PolicyWeights.mean_action``), times Omega."""

    def __init__(self, controller):
        self.weights, self.omega = controller.weights, controller.omega
        self.n_inputs = controller.n_inputs

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        mean = self.weights.mean_action(np.asarray(readings, np.float32)).reshape(-1)
        return self.omega * np.clip(mean, -1.0, 1.0)


def main() -> None:
    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import named_protocol
    from trailtrack.flows.named import build_field
    from trailtrack.swimmer import Sensor, Swimmer
    from trailtrack.train.policy import PolicyController
    from trailtrack.train.population import Population
    from trailtrack.train.population_run import policy_weights

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", default="foil-re5000-st0.25")
    parser.add_argument("--trials", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rules = named_protocol("study")
    field = rules.field(build_field(args.field))
    trials = rules.trials(field).subset(args.trials, args.seed)
    compiled = PolicyController(policy_weights(Population([args.seed]), 0, None, 0.1), 3.0)
    sensors = (Sensor("speed", "transverse", 0.25), Sensor("speed", "transverse", -0.25))
    results = {}
    for name, controller in (("compiled", compiled), ("numpy", NumpyPolicy(compiled))):
        swimmer = Swimmer(controller, sensors)
        evaluate(field, swimmer, trials.subset(64, 1), dt=rules.dt_periods(field),
                 time_limit=rules.time_limit_periods(field), progress=False)  # compile, warm
        start = time.perf_counter()
        result = evaluate(field, swimmer, trials, dt=rules.dt_periods(field),
                          time_limit=rules.time_limit_periods(field), progress=False,
                          hold_when_blank=rules.hold_when_blank)
        wall = time.perf_counter() - start
        results[name] = {"wall_s": wall, "agent_steps": result.agent_steps,
                         "agent_steps_per_s": result.agent_steps / wall,
                         "outcome": result.outcome}
    same = float(np.mean(results["compiled"].pop("outcome") == results["numpy"].pop("outcome")))
    print(json.dumps({"case": "policy over protocol trials", "field": args.field,
                      "trials": args.trials, **results,
                      "ratio": results["compiled"]["agent_steps_per_s"]
                      / results["numpy"]["agent_steps_per_s"],
                      "equal_outcomes": same, "machine": machine()}))


if __name__ == "__main__":
    main()
