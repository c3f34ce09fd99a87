"""The study's findings that ``trailtrack reproduce`` measures (:mod:`analysis.reproduce`):
what each published, how trailtrack measures it under a protocol (:class:`Run`), and how close
counts as agreeing; grouped as table III, table II, the robust region, the temporal rules, the
vorticity statement and the text's other statements (:data:`GROUPS`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from trailtrack.train.settings import STUDY_PPO

TOLERANCE = 0.10
"""A success rate agrees with the published one within this many (absolute), 10 points: the
published rates are given to the percent, and a seeded subset of 5,000 trials has a sampling
error under one point."""

GROUPS = ("table3", "table2", "robust", "temporal", "vorticity", "text")
"""The groups of findings, in report order."""

TRAINING_WAKE = "foil-re5000-st0.25"
"""The study's training wake, where its figures 2, 3 and 7 are measured (shipped)."""

TRAINING = (20, 30_000)
"""Table II's training budget: instances per cue, episodes per instance (the study's)."""

TRAINER = STUDY_PPO.trainer
"""The trainer table II's runs use (the study preset's, :data:`train.settings.STUDY_PPO`):
it names their folders and cached cells, so that runs of another trainer are never mixed in."""

STUDY_ODOR_PECLET = 100.0
"""The odor's Peclet number in the data the study's code loads (diffusivity 0.01 U L)."""

TEXT_ODOR_PECLET = 1e4
"""The odor's Peclet number the study's text gives."""

ROBUST_REGION = (np.linspace(-0.75, -0.05, 15), np.geomspace(0.025, 0.5, 12))
"""Fig. 2f, g's region: sensor offsets l / L in [-0.75, 0), turning radii V / (Omega L) in
[0.025, 0.5]."""

ROBUST_TRIALS = 1000
"""Trials per cell of the robust region's map, at most, in every mode: a share of cells above
80 % needs no more (at 80 % success the sampling error of a cell is 1.3 points), and the 360
cells of each protocol at 76,500 trials would cost 76 times as much."""


@dataclass(frozen=True)
class Run:
    """What one measurement runs under: the ``protocol``'s name, ``trials`` per evaluation
    (None: all), the ``folder`` it keeps its work in (trained policies, sweeps, fields), the
    training budget (``instances`` per cue, ``episodes`` each), the worker processes of
    sweeps and trainings (None: one per core), the ``device`` the rules run on (``cuda``:
    evaluations and sweeps on the GPU; training stays on the CPU), and the Ray address
    ``ray`` that runs sweeps' cells and trainings' instances as Ray tasks (None: processes
    here)."""

    protocol: str
    trials: int | None
    folder: Path
    instances: int = TRAINING[0]
    episodes: int = TRAINING[1]
    workers: int | None = None
    device: str = "cpu"
    ray: str | None = None


@dataclass(frozen=True)
class Finding:
    """One published finding.

    ``measure(run)`` (a :class:`Run`) returns the measured value (None where there is none,
    e.g. the classes when no instance converged) and the details that explain it; ``unit``
    says what the value is (``rate``: a success rate or a share; ``points``: a difference of
    success rates; ``L``: a distance; ``T``: a time in the field's periods);
    ``agrees(published, measured)`` is the verdict;
    ``reason`` says, for a difference, what explains it and where the evidence is, or
    ``explain(measured)`` does from the measurements (protocol -> record, None where not
    measured) where they are the evidence; ``field`` is the wake it needs (None: an analytic
    field); ``trains``: it trains policies, which ``quick`` never does.
    """

    key: str
    group: str
    statement: str
    published: float | None
    measure: Callable[[Run], dict] | None
    agrees: Callable[[float | None, float | None], bool]
    reason: str
    field: str | None = None
    unit: str = "rate"
    trains: bool = False
    explain: Callable[[dict[str, dict | None]], str] | None = None


def _rate_close(published: float | None, measured: float | None) -> bool:
    return published is not None and measured is not None and \
        abs(published - measured) <= TOLERANCE


def _rule(flow: str, quantity: str, reading: str, strategy: str, **options) -> Callable:
    """A measurement of one Braitenberg (or temporal) rule: its success rate and outcomes."""
    from trailtrack.analysis.evaluate import evaluate_named

    def measure(run: Run) -> dict:
        record = evaluate_named(flow, quantity=quantity, reading=reading, strategy=strategy,
                                protocol=run.protocol, trials=run.trials, progress=False,
                                device=run.device,
                                **options)
        s = record["summary"]
        return {"value": record["success_rate"], "outcomes": s["outcomes"],
                "terminal_y_median": s["terminal_y"]["median"],
                "terminal_abs_y_mean": s["terminal_abs_y_mean"],
                "arrival_time_periods_mean": s["arrival_time_periods"]["mean"],
                "n_trials": record["n_trials"]}

    return measure


def _difference(first: Callable, second: Callable, names: tuple[str, str],
                key: str = "value") -> Callable:
    """A measurement of ``first``'s ``key`` minus ``second``'s, both kept under ``names``."""
    def measure(run: Run) -> dict:
        a, b = first(run), second(run)
        return {"value": a[key] - b[key], names[0]: a, names[1]: b}

    return measure


TABLE3 = (  # catalogue name, published excitatory and inhibitory success (table III)
    ("foil-re5000-st0.25", 0.88, 1.00), ("foil-re500-st0.25", 0.88, 1.00),
    ("foil-re5000-st0.1", 1.00, 1.00), ("foil-re500-st0.1", 1.00, 1.00),
    ("foil-re1000-intermittent", 1.00, 0.55), ("foil-re1000-curved", 0.91, 0.05),
    ("default", 0.99, 0.99), ("cylinder-re300", 0.80, 0.80),
    ("cylinder-re400", 0.85, 0.84), ("cylinder-re500", 1.00, 1.00),
)
"""Table III as published: the speed rules at the tail sensor in each CFD wake."""

TABLE3_DEFAULT = next(row for row in TABLE3 if row[0] == "default")
"""Table III's Re 200 cylinder row, which its rows on the second solver share."""

SIDE_CUES = {"vorticity": "signed vorticity", "cross-stream-velocity": "cross-stream velocity"}
"""The cues whose sign flips from one side of a street to the other, which give excitatory =
inhibitory as every published cylinder row has it: table III's drag wakes are measured with
them too (their own rows, beside the speed's)."""


def _table3_side_cues() -> list[Finding]:
    """Table III's drag wakes (the cylinders, the Re 500 foils) read with the cues whose sign
    flips with the side, beside the published speed rates: which cue the published rows look
    like."""
    findings = []
    for name, ex, inh in TABLE3:
        if not (name == "default" or name.startswith("cylinder") or "re500-" in name):
            continue
        label = "cylinder-re200" if name == "default" else name
        for cue, words in SIDE_CUES.items():
            for strategy, published in (("excitatory", ex), ("inhibitory", inh)):
                findings.append(Finding(
                    key=f"table3-{label}-{cue}-{strategy[:2]}", group="table3",
                    statement=f"table III read with the {words}: {strategy} rule, transverse "
                              f"{words} at l = -0.25 lambda, in the {label} wake (the study's "
                              "rows are the speed's)",
                    published=published,
                    measure=_rule(name, cue, "transverse", strategy, offset=-0.25,
                                  offset_units="lambda"),
                    agrees=_rate_close,
                    reason=f"a control, not a published row: the published speed rate set "
                           f"beside the {words}'s, whose excitatory and inhibitory rules "
                           "mirror each other across the street, to show which cue the "
                           "published rows (excitatory = inhibitory in every cylinder) look "
                           "like",
                    field=name))
    return findings


def _table3_speed(label: str, field: str, strategy: str, published: float, where: str,
                  reason: str, prefix: str = "table III") -> Finding:
    """A table III row: ``strategy``'s rule with the transverse speed at l = -0.25 lambda in
    ``field`` (``where`` in its statement), keyed ``table3-LABEL-ex|in``."""
    return Finding(
        key=f"table3-{label}-{strategy[:2]}", group="table3",
        statement=f"{prefix}: {strategy} rule, transverse speed at l = -0.25 lambda, in {where}",
        published=published,
        measure=_rule(field, "speed", "transverse", strategy, offset=-0.25,
                      offset_units="lambda"),
        agrees=_rate_close, reason=reason, field=field)


def _table3() -> list[Finding]:
    balanced = ("trailtrack's foil wake at Re 500, St 0.25 is a drag wake on its centre line "
                "(mean downstream speed 0.99 U at 2 L, 0.62 U at 8 L; the study's table calls it "
                "balanced) with a mean drag on the foil (C_D 0.20, docs/validation.md; the "
                "second solver, XLB, gives the same drag and deficit in the near-wake box: C_T "
                "-0.206 against pylbm's -0.204 there), where the training wake is a jet "
                "(1.4-1.5 U)")
    reasons = {
        ("foil-re500-st0.25", "excitatory"): f"open: {balanced}; the excitatory rule gains 12 "
                                             "points there (docs/results.md section 11.10); "
                                             "the published rates equal the training wake's",
        ("foil-re500-st0.25", "inhibitory"): f"{balanced}; the inhibitory speed rule fails in "
                                             "every drag wake here (the cylinders, 0.3-6.7 %) "
                                             "and loses 15 points in this one (docs/results.md "
                                             "section 11.10)",
        ("foil-re500-st0.1", "inhibitory"):
            "trailtrack's foil wake at Re 500, St 0.1 is a drag wake, as the study's table "
            "calls it: a mean drag on the foil (C_D 0.196, lift amplitude 0.80 about a zero "
            "mean) and a deficit behind it (0.92 U over 1-5 chords; docs/validation.md); the "
            "second solver, XLB, gives the Re 500 foil's drag and deficit as pylbm does (St "
            "0.25, the near-wake box: C_T -0.206 against -0.204, 0.878 U against 0.876 U); the "
            "inhibitory speed rule fails in every drag wake here (the cylinders 0.3-6.7 %, "
            "this one 55 % / 0.9 %, the Re 500 St 0.25 foil 84-85 %) and succeeds in the jets "
            "(docs/results.md section 11.10); open: the study reports it succeeding in its "
            "drag wakes, whose CFD is not published",
        ("foil-re1000-intermittent", "excitatory"):
            "open: in trailtrack's burst-and-coast wake (pitching 3 of every 5 periods) the "
            "excitatory rule steers out of the street into the still water beside it (|y| 3-4 "
            "L) and circles there until the time limit (72-73 % time out, none leaves the "
            "domain; docs/results.md section 11.10, docs/figures/intermittent-excitatory.png); "
            "the study's intermittent CFD is not published, and its wake would settle it",
        ("cylinder", "inhibitory"):
            "the inhibitory speed rule fails in every trailtrack cylinder wake, Re 200-500, "
            "under either protocol (0.3-6.7 %); the Re 200 wake is validated (docs/"
            "validation.md): its Strouhal number, mean drag and lift amplitude lie 2.2, 4.0 "
            "and 6.0 % from published 2D values (Qu et al. 2013; Linnick and Fasel 2005), and "
            "0.4, 1.0 and 8.4 % in a box twice as wide, where the rule fails too (0.3 % / "
            "2.4 %); also at 40 cells per diameter, with thicker sponges and at half the Mach "
            "number (docs/results.md section 11.1): not the numerics of this solver; the Re "
            "300-500 wakes lie within 1.0-1.3 % of the published 2D Strouhal numbers and "
            "0.1-4.1 % of the 2D drag (Williamson and Brown 1998; Henderson 1995); a second, "
            "independent solver (XLB: KBC collision, a staircase body, regularized edges, single "
            "precision) gives the Re 200 wake St 0.193 (-1.3 %), lift amplitude +5.3 % and drag "
            "+11 % (its staircase body), the same mean flow (recirculation 0.90 D, centreline "
            "deficit 0.235 against pylbm's 0.231), and the inhibitory rule fails in it too "
            "(0.4 % text, 2.2 % study; docs/validation.md): not the numerics of either solver; "
            "open: the deficit of both solvers lies below the 0.38 of Qu et al.'s abstract, "
            "whose definition is unconfirmed",
        ("cylinder", "excitatory"):
            "open: the excitatory speed rule succeeds in 96-100 % of trials in every trailtrack "
            "cylinder wake, Re 200-500, under either protocol, in wakes within 1.0-2.2 % of the "
            "published 2D Strouhal numbers and 0.1-4.1 % of the 2D drag (docs/validation.md), "
            "and in the second solver's Re 200 wake too (XLB: 100 % text, 95.9 % study); the "
            "published 80-85 % at Re 300-400 lie between 99-100 % at Re 200 and 500 (docs/"
            "results.md section 11.9); the study's cylinder CFD is not published, and its "
            "wakes would settle it",
    }
    findings = []
    for name, ex, inh in TABLE3:
        label = "cylinder-re200" if name == "default" else name
        for strategy, published in (("excitatory", ex), ("inhibitory", inh)):
            kind = "cylinder" if label.startswith("cylinder") else label
            findings.append(_table3_speed(
                label, name, strategy, published, f"the {label} wake",
                reasons.get((kind, strategy),
                            "differs by more than the tolerance; not yet explained")))
    second = "cylinder-re200--solver-xlb"
    published = {"excitatory": TABLE3_DEFAULT[1], "inhibitory": TABLE3_DEFAULT[2]}
    for strategy in ("excitatory", "inhibitory"):
        findings.append(_table3_speed(
            "cylinder-re200-xlb", second, strategy, published[strategy],
            f"XLB's Re 200 cylinder wake ({second})",
            "the second solver's wake (KBC collision, a staircase body, regularized edges, "
            "single precision; St 0.193, recirculation 0.90 D, centreline deficit 0.235, as "
            "pylbm's: docs/validation.md) gives the inhibitory speed rule's failure as "
            "pylbm's does (the cylinder-re200 rows): not the numerics of either solver",
            prefix="table III on the second solver"))
    findings.append(Finding(
        key="table3-fish-3d", group="table3",
        statement="table III: both rules in the wake of a 3D undulating fish (100 % / 76 %)",
        published=None, measure=None, agrees=lambda p, m: False,
        reason="open: trailtrack has no 3D fish wake (CFD of an undulating body); the 3D agent "
               "runs in a constructed field only (docs/science.md section 3.4)"))
    return findings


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


def _table2() -> list[Finding]:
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


def _policies_findings() -> list[Finding]:
    rows = [Finding(
        key=f"table2-policies-{strategy}-success", group="table2",
        statement=f"the converged {strategy} speed policies reach {100 * published:.0f} % of "
                  "the trials in the training wake (the study: all 76,500; value: their mean "
                  "success, final policies)",
        published=published, measure=_policy_success(strategy),
        agrees=_rate_close, reason="", explain=_budget_reason, field=TRAINING_WAKE,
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


def _robust() -> list[Finding]:
    @cache
    def swept(run: Run) -> tuple[dict, int]:  # one map of both rules per run, drawn once
        from trailtrack.analysis.sweep import STRATEGIES, plot, sweep

        offsets, radii = ROBUST_REGION
        trials = min(run.trials or ROBUST_TRIALS, ROBUST_TRIALS)
        stem = f"robust-{run.protocol}-{trials}"
        record = sweep(TRAINING_WAKE, strategies=STRATEGIES, offsets=offsets, offset_units="L",
                       radii=radii, trials=trials, protocol=run.protocol,
                       path=run.folder / "sweeps" / f"{stem}.json",
                       workers=run.workers if run.device == "cpu" else None, progress=False,
                       device=run.device, ray=run.ray if run.device == "cpu" else None)
        plot(record, run.folder / f"{stem}.png")
        return record, trials

    def share(strategy: str) -> Callable[[Run], dict]:
        def measure(run: Run) -> dict:
            from trailtrack.analysis.sweep import grid_of

            record, trials = swept(run)
            grid = grid_of(record, strategy)
            return {"value": float(np.mean(grid >= 0.8)), "cells": int(grid.size),
                    "trials_per_cell": trials,
                    "success_median": float(np.median(grid)),
                    "success_min": float(np.min(grid))}

        return measure

    return [Finding(
        key=f"robust-{strategy}", group="robust",
        statement=f"fig. 2f, g: the {strategy} rule succeeds in over 80 % of trials over nearly "
                  "all of l / L in [-0.75, 0) and V / (Omega L) in [0.025, 0.5]; value: the "
                  "share of the region's 15 x 12 cells above 80 % (transverse speed, training "
                  "wake; 'nearly all' read as at least 90 %)",
        published=None, measure=share(strategy), agrees=lambda p, m: m >= 0.9,
        reason="not the protocol (52-53 % excitatory, 70-73 % inhibitory under both): the "
               "excitatory rule fades at large turning radii (all offsets fail from 0.22), the "
               "inhibitory one circles at small radii with the sensor far behind; open: which "
               "turning rates the study swept (docs/results.md section 11.5)",
        field=TRAINING_WAKE) for strategy in ("excitatory", "inhibitory")]


def _temporal() -> list[Finding]:
    findings = []
    for flow in ("turbulent-plume", "turbulent-plume-plumetracknets"):
        for strategy in ("temporal-difference", "temporal-difference-inverse"):
            findings.append(Finding(
                key=f"temporal-{flow}-{strategy}", group="temporal",
                statement=f"fig. 7c: {strategy} (tau = 1, Omega = 2) succeeds in over 80 % "
                          f"of trials in the turbulent plume ({flow})",
                published=0.80,
                measure=_rule(flow, "odor", "raw", strategy, offset=0.0, omega=2.0, tau=1.0),
                agrees=lambda p, m: m >= 0.80 - TOLERANCE,
                reason="the plume model decides it: the cited simulator's plume doubles the "
                       "success of swimmers that never turn, the Farrell-style plume barely "
                       "beats them (docs/results.md section 11.4)"))
    return findings


def _vorticity() -> list[Finding]:
    def misses(run: Run) -> dict:
        ex = _rule(TRAINING_WAKE, "vorticity", "transverse", "excitatory", offset=-0.25,
                   offset_units="lambda")(run)
        inh = _rule(TRAINING_WAKE, "vorticity", "transverse", "inhibitory", offset=-0.25,
                    offset_units="lambda")(run)
        return {"value": min(abs(ex["terminal_y_median"]), abs(inh["terminal_y_median"])),
                "excitatory": ex, "inhibitory": inh}

    return [Finding(
        key="vorticity-misses-sideways", group="vorticity",
        statement="fig. 2e and text: swimmers following (signed) vorticity move upstream but "
                  "miss the source sideways; value: the smaller median distance from the "
                  "centreline where the two rules cross the goal line, in L (published: no "
                  "number; 'misses' read as at least 1 L)",
        published=None, measure=misses, agrees=lambda p, m: m >= 1.0, unit="L",
        field=TRAINING_WAKE,
        reason="open: in trailtrack's training wake the signed-vorticity rules cross the goal "
               "line within 0.4 L of the centreline; in its cylinder wake they miss it by "
               "1.2-2.9 L (docs/results.md sections 1.7 and 11.1)")]


def _text() -> list[Finding]:
    longitudinal = _rule(TRAINING_WAKE, "speed", "longitudinal", "excitatory", offset=-0.25,
                         offset_units="lambda")
    transverse = _rule(TRAINING_WAKE, "speed", "transverse", "excitatory", offset=-0.25,
                       offset_units="lambda")

    def delayed(reading: str) -> Callable:
        def measure(run: Run) -> dict:
            from trailtrack.flows.named import build_field

            # tau = 0.1 in the protocol's time unit: periods T (text) or L/U (the study's code)
            tau = 0.1 / build_field(TRAINING_WAKE).period if run.protocol == "study" else 0.1
            return _rule(TRAINING_WAKE, "speed", reading, "excitatory", offset=0.0,
                         delay=tau)(run)

        return measure

    tail_reading = _difference(longitudinal, transverse, ("longitudinal", "transverse"))
    centre_delay = _difference(delayed("transverse"), transverse, ("delayed_centre", "tail"))
    centre_delay_along = _difference(delayed("longitudinal"), longitudinal,
                                     ("delayed_centre", "tail"))
    ex, inh = ({q: _rule(TRAINING_WAKE, q, "transverse", s, offset=-0.25, offset_units="lambda")
                for q in ("odor", "pressure", "speed")} for s in ("excitatory", "inhibitory"))
    names = ("excitatory", "inhibitory")

    return [
        Finding(key="text-longitudinal-speed", group="text",
                statement="fig. 7a: longitudinal speed gradients at the tail work as well as "
                          "transverse ones; value: longitudinal minus transverse success "
                          "(excitatory, training wake)",
                published=0.0, measure=tail_reading, agrees=lambda p, m: m >= -TOLERANCE,
                unit="points", field=TRAINING_WAKE,
                reason="open: in the cylinder wake the longitudinal reading reaches about half "
                       "as often as the transverse one (docs/results.md section 1.1)"),
        Finding(key="text-centre-delay", group="text",
                statement="fig. 7b: a centre sensor read with a delay tau = 0.1 works nearly as "
                          "well as the tail sensor; value: its success minus the tail's "
                          "(excitatory, transverse speed, training wake)",
                published=0.0, measure=centre_delay, agrees=lambda p, m: m >= -TOLERANCE,
                unit="points", field=TRAINING_WAKE,
                reason="a definition: read across the body (as the text has it) the delayed "
                       "centre sensor loses 20-26 points; the study's delay script reads the "
                       "speed difference along the body (delta_umag_b1), and so read it is "
                       "within 2-4 points of the tail (next row; docs/results.md section 11.7)"),
        Finding(key="text-centre-delay-longitudinal", group="text",
                statement="fig. 7b as the study's delay script reads it (the speed difference "
                          "along the body, its delta_umag_b1): a centre sensor read with a "
                          "delay tau = 0.1 works nearly as well as the tail sensor read the "
                          "same way; value: its success minus the tail's (excitatory, "
                          "training wake)",
                published=0.0, measure=centre_delay_along,
                agrees=lambda p, m: m >= -TOLERANCE, unit="points", field=TRAINING_WAKE,
                reason="differs by more than the tolerance; not yet explained"),
        Finding(key="text-odor-excitatory-only", group="text",
                statement="fig. 9: odor works only with the excitatory rule; value: excitatory "
                          "minus inhibitory success (transverse, training wake)",
                published=None, measure=_difference(ex["odor"], inh["odor"], names),
                agrees=lambda p, m: m > TOLERANCE, unit="points", field=TRAINING_WAKE,
                reason="the shipped training wake's odor is the lattice's (Pe 1000) stored at "
                       "0.12 L, which moves odor rules by up to 14 points (docs/results.md "
                       "section 1.6)"),
        Finding(key="text-pressure-inhibitory", group="text",
                statement="fig. 9: pressure favours the inhibitory rule; value: inhibitory "
                          "minus excitatory success (transverse, training wake)",
                published=None,
                measure=_difference(inh["pressure"], ex["pressure"], names[::-1]),
                agrees=lambda p, m: m > TOLERANCE, unit="points", field=TRAINING_WAKE,
                reason="open: not measured apart from this row"),
        Finding(key="text-excitatory-ends-central", group="text",
                statement="fig. 3: the excitatory rule's successes end closer to the centre line "
                          "than the inhibitory rule's; value: inhibitory minus excitatory mean "
                          "distance from it (transverse speed, training wake)",
                published=None,
                measure=_difference(inh["speed"], ex["speed"], names[::-1],
                                    key="terminal_abs_y_mean"),
                agrees=lambda p, m: m > 0.0, unit="L", field=TRAINING_WAKE,
                reason="open: over the protocol's trials the excitatory successes end 0.6-0.9 "
                       "L farther out; from the study's five published starts they end nearer "
                       "(mean 0.17 against 0.35 L here, 0.22 against 0.33 L in its files), and "
                       "over every phase of those starts farther (0.37 against 0.30 L): which "
                       "trials fig. 3 shows would settle it (docs/results.md section 11.8)"),
    ]


def findings() -> list[Finding]:
    """Every finding of the study trailtrack measures, in report order."""
    return [*_table3(), *_table3_side_cues(), *_table2(), *_policies_findings(), *_robust(),
            *_temporal(),
            *_vorticity(), *_text()]
