"""Table II's findings: the study's PPO instances per cue trained under each protocol in the
training wake, the share that converges and the rules they learn, and the converged speed
policies beside the rules on the protocol's trials (fig. 3b, the 76,500 trials).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

from trailtrack.analysis.finding import (
    TRAINER,
    TRAINING,
    TRAINING_WAKE,
    Finding,
    Run,
    rate_close,
)

STUDY_ODOR_PECLET = 100.0
"""The odor's Peclet number in the data the study's code loads (diffusivity 0.01 U L)."""

TEXT_ODOR_PECLET = 1e4
"""The odor's Peclet number the study's text gives."""

TABLE2 = (  # cue, sensed quantity, odor's Pe; published instances, converged, ex, in among them
    ("speed", "speed", None, 20, 17, 8, 9),
    ("vorticity", "vorticity", None, 15, 0, None, None),
    ("vorticity-magnitude", "vorticity-magnitude", None, 15, 0, None, None),
    ("pressure", "pressure", None, 11, 9, 0, 9),
    ("odor", "odor", STUDY_ODOR_PECLET, 9, 9, 9, 0),
    ("odor-pe10000", "odor", TEXT_ODOR_PECLET, 9, 9, 9, 0),
)
"""Table II as published; its vorticity row stands for both readings of the cue (the code's
signed vorticity, fig. 8's magnitude), its odor row for both Peclet numbers (the code's, the
text's)."""

TRAINED_TOLERANCE = 0.2
"""A share of instances agrees within this many: two binomial standard deviations of a share
near 85 % among 20 instances."""


def odor_wake(folder: Path, peclet: float) -> str:
    """The training wake with its odor at Peclet number ``peclet``, carried on its frames by
    :func:`flows.cfd.scalar.carry_odor` once into ``folder/fields``; returns the file's
    absolute path, as training records it."""
    from trailtrack.flows.catalogue import open_wake
    from trailtrack.flows.cfd.scalar import carry_odor

    path = (folder / "fields" / f"{TRAINING_WAKE}-odor-pe{peclet:g}.npz").resolve()
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        carry_odor(open_wake(TRAINING_WAKE), peclet).save(path)
    return str(path)


def _trained(cue: str, quantity: str, peclet: float | None) -> Callable[[Run], dict]:
    """A training of table II: ``run.instances`` instances of the study's PPO preset under the
    run's protocol in the training wake (transverse readings at +-0.25 L; odor at ``peclet``),
    kept (and resumed) under ``run.folder/train``; its final and best policies' classes
    (:func:`train.report.report`), measured once per run for the findings that share it."""
    @cache
    def measure(run: Run) -> dict:
        from trailtrack.train.instances import train_run
        from trailtrack.train.report import report

        flow = TRAINING_WAKE if peclet is None else odor_wake(run.folder, peclet)
        folder = run.folder / "train" / f"{run.protocol}-{TRAINER}-e{run.episodes}" / cue
        train_run(folder, instances=run.instances, workers=run.workers, ray=run.ray,
                  progress=False,
                  flow=flow, quantity=quantity,
                  reading="transverse", ppo_preset="study", protocol=run.protocol,
                  episodes=run.episodes)

        def summary(model: str) -> dict:
            r = report(folder, model=model)
            return {"converged": r["convergence_fraction"],
                    "excitatory": r["excitatory_fraction"],
                    "inhibitory": r["inhibitory_fraction"],
                    "ever_converged": r["ever_converged_fraction"],
                    "classes": [i["class"] for i in r["instances"]],
                    "tail_response": [i["tail_response"] for i in r["instances"]],
                    "recent_success": [i["recent_success"] for i in r["instances"]]}

        final = summary("final")
        return {"final": final, "best": summary("best"), "instances": len(final["classes"]),
                "episodes": run.episodes, "flow": flow, "folder": str(folder)}

    return measure


def table2_findings() -> list[Finding]:
    findings = []
    for cue, quantity, peclet, n, converged, excitatory, _ in TABLE2:
        trained = _trained(cue, quantity, peclet)
        label = {"vorticity": "signed vorticity",
                 "vorticity-magnitude": "vorticity magnitude"}.get(cue, quantity)
        if peclet is not None:
            label += f" (Pe {peclet:g})"
        findings.append(Finding(
            key=f"table2-{cue}-converged", group="table2",
            statement=f"table II: share of RL instances on {label} that converge (success over "
                      f"the last 1000 episodes >= 80 %; published {converged}/{n}; the study's "
                      "PPO, training wake)",
            published=converged / n, measure=_value(trained, "final", "converged"),
            agrees=lambda p, m: m is not None and abs(p - m) <= TRAINED_TOLERANCE,
            reason="", explain=_budget_reason, field=TRAINING_WAKE, trains=True))
        if excitatory is not None:
            findings.append(Finding(
                key=f"table2-{cue}-excitatory", group="table2",
                statement=f"table II: share of the converged {label} instances that are "
                          f"excitatory (published {excitatory}/{converged})",
                published=excitatory / converged,
                measure=_value(trained, "final", "excitatory"),
                agrees=lambda p, m: m is not None and abs(p - m) <= TRAINED_TOLERANCE,
                reason="", explain=_budget_reason, field=TRAINING_WAKE, trains=True))
    return findings


POLICY_SUCCESS = {"excitatory": 0.87, "inhibitory": 0.91}
"""The converged speed policies' success on the 76,500 trials of the training wake, by class
(the study's text beside table II)."""


@cache
def _policies(run: Run) -> dict:
    """Table II's converged speed policies (their final ones, as classified) on the run's
    trials in the training wake, each beside the rule of its class (the tail sensor at
    -0.25 L) on the same trials: success and median arrival time (periods T) of each."""
    from trailtrack.analysis.evaluate import evaluate_named
    from trailtrack.train.report import report

    trained = _trained("speed", "speed", None)(run)
    options = {"protocol": run.protocol, "trials": run.trials, "progress": False}

    def measured(record: dict) -> dict:
        return {"success": record["success_rate"],
                "arrival_median": record["summary"]["arrival_time_periods"]["median"]}

    policies = [{"name": i["name"], "class": i["class"],
                 **measured(evaluate_named(TRAINING_WAKE, policy=i["policy"], **options))}
                for i in report(trained["folder"], model="final")["instances"]
                if i["class"] in POLICY_SUCCESS]
    rules = {strategy: measured(evaluate_named(
        TRAINING_WAKE, quantity="speed", reading="transverse", strategy=strategy, offset=-0.25,
        offset_units="L", device=run.device, **options))
        for strategy in sorted({p["class"] for p in policies})}
    return {"policies": policies, "rules": rules, "instances": trained["instances"],
            "episodes": trained["episodes"], "final": trained["final"]}


def _policy_success(strategy: str) -> Callable[[Run], dict]:
    """The mean success of the converged policies of class ``strategy`` (None: none)."""
    def measure(run: Run) -> dict:
        record = _policies(run)
        rates = [p["success"] for p in record["policies"] if p["class"] == strategy]
        return {"value": float(np.mean(rates)) if rates else None, **record}

    return measure


def _policies_slower(run: Run) -> dict:
    """How much later the converged policies arrive than the rule of their class: the mean
    over policies of their median arrival time minus the rule's (T; None: no policy)."""
    record = _policies(run)
    later = [p["arrival_median"] - record["rules"][p["class"]]["arrival_median"]
             for p in record["policies"]
             if p["arrival_median"] is not None
             and record["rules"][p["class"]]["arrival_median"] is not None]
    return {"value": float(np.mean(later)) if later else None, **record}


def policy_findings() -> list[Finding]:
    rows = [Finding(
        key=f"table2-policies-{strategy}-success", group="table2",
        statement=f"the converged {strategy} speed policies reach {100 * published:.0f} % of "
                  "the trials in the training wake (the study: all 76,500; value: their mean "
                  "success, final policies)",
        published=published, measure=_policy_success(strategy),
        agrees=rate_close, reason="", explain=_budget_reason, field=TRAINING_WAKE,
        trains=True) for strategy, published in POLICY_SUCCESS.items()]
    rows.append(Finding(
        key="fig3b-policies-slower", group="table2",
        statement="fig. 3b: learned policies are slower than the rules; value: the converged "
                  "speed policies' median arrival time minus the rule of their class's, on "
                  "the same trials (mean over policies)",
        published=None, measure=_policies_slower,
        agrees=lambda p, m: m is not None and m > 0.0, reason="", explain=_budget_reason,
        field=TRAINING_WAKE, unit="T", trains=True))
    return rows


def _budget_reason(measured: dict[str, dict | None]) -> str:
    """Why a table II row below the study's budget is no verdict, from its trainings: their
    budgets and each instance's final success."""
    runs = []
    for protocol, record in measured.items():
        if record is not None:
            final = record["final"]
            runs.append(f"{protocol}: {record['instances']} x {record['episodes']:,} episodes, "
                        f"{100 * final['converged']:.0f} % converge, success over each one's "
                        "last 1,000 episodes " + ", ".join(
                            f"{100 * s:.0f}" for s in final["recent_success"]) + " %")
    instances, episodes = TRAINING
    return (f"open: trained below the study's {instances} x {episodes:,} episodes ("
            + "; ".join(runs) + "); at 1,000 episodes the last 1,000 hold the learning too. "
            "Settled by the study's budget: about 19 h of 2 cores here per cue and protocol "
            "with the study's trainer (docs/guide/reproduce.md; docs/results.md section 11.6)")


def _value(measure: Callable[[Run], dict], *keys: str) -> Callable[[Run], dict]:
    """``measure``'s record, its value the entry at ``keys``."""
    def keyed(run: Run) -> dict:
        record = measure(run)
        value = record
        for key in keys:
            value = value[key]
        return {"value": value, **record}

    return keyed


