"""Benchmark: a trained policy over protocol trials, in the compiled rollout (its actor in the
evaluator's lanes: :mod:`swimmer.network`), stepped from Python with the same compiled actor,
and stepped with the actor in numpy's float64 (what ``evaluate --policy`` ran first), in one
run, on the same trials and field.

    python benchmarks/policy.py [--field foil-re5000-st0.25] [--trials 5000] [--seed 0]

The policy is the study's actor (2 -> 64 -> 32 -> 1, tanh, squashed) initialised from
``--seed``: the cost of a decision does not depend on what the network learned, and an
untrained one swims to the time limit, the longest episodes. ``--trials 0`` runs the whole
protocol in the rollout (the stepped runs take 5,000 of them). For scale, the inhibitory rule
on the tail sensor runs the rollout's trials too. Prints agent-steps per second of each, the
rollout's ratio to each, the shares of equal outcomes, and the machine.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from machine import machine

STEPPED = 5000
"""Trials the stepped runs take when the rollout runs the whole protocol."""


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
    from trailtrack.swimmer.controllers import Braitenberg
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
    every = rules.trials(field)
    trials = every.subset(args.trials, args.seed) if args.trials else every
    stepped = trials if args.trials else every.subset(STEPPED, args.seed)
    controller = PolicyController(policy_weights(Population([args.seed]), 0, None, 0.1), 3.0)
    sensors = (Sensor("speed", "transverse", 0.25), Sensor("speed", "transverse", -0.25))
    options = {"dt": rules.dt_periods(field), "time_limit": rules.time_limit_periods(field),
               "progress": False, "hold_when_blank": rules.hold_when_blank}
    runs = {"rollout": (controller, trials, None), "stepped": (controller, stepped, False),
            "numpy": (NumpyPolicy(controller), stepped, False),
            "rule": (Braitenberg(3.0, excitatory=False), trials, None)}
    results, outcomes = {}, {}
    for name, (policy, batch, compiled) in runs.items():
        swimmer = Swimmer(policy, sensors[-policy.n_inputs:])
        evaluate(field, swimmer, batch.subset(64, 1), compiled=compiled,
                 **options)  # compile, warm
        start = time.perf_counter()
        result = evaluate(field, swimmer, batch, compiled=compiled, **options)
        wall = time.perf_counter() - start
        results[name] = {"trials": len(batch), "wall_s": wall, "agent_steps": result.agent_steps,
                         "agent_steps_per_s": result.agent_steps / wall}
        outcomes[name] = result.outcome
    order = np.argsort(trials.trial_id)  # the stepped trials among the rollout's
    first = outcomes["rollout"][order[np.searchsorted(trials.trial_id, stepped.trial_id,
                                                      sorter=order)]]
    speed = {name: r["agent_steps_per_s"] for name, r in results.items()}
    print(json.dumps({"case": "policy over protocol trials", "field": args.field, **results,
                      "ratio_to_stepped": speed["rollout"] / speed["stepped"],
                      "ratio_to_numpy": speed["rollout"] / speed["numpy"],
                      "ratio_to_rule": speed["rollout"] / speed["rule"],
                      "equal_outcomes_stepped": float(np.mean(first == outcomes["stepped"])),
                      "equal_outcomes_numpy": float(np.mean(first == outcomes["numpy"])),
                      "machine": machine()}))


if __name__ == "__main__":
    main()
