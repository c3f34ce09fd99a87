"""The study's findings that ``trailtrack reproduce`` measures (:mod:`analysis.reproduce`),
but table II's (:mod:`analysis.table2`) and the maps' (:mod:`analysis.map_findings`): table
III, the temporal rules, the vorticity statement and the text's other statements, and
:func:`findings`, all of them in report order (:data:`analysis.finding.GROUPS`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from trailtrack.analysis.finding import (
    TOLERANCE,
    TRAINING_WAKE,
    Finding,
    Run,
    rate_close,
)
from trailtrack.analysis.map_findings import _cue_maps, _difference, _maps, _robust
from trailtrack.analysis.table2 import policy_findings, table2_findings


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


@cache
def _shared_rule(run: Run, flow: str, quantity: str, reading: str, strategy: str,
                 options: tuple[tuple[str, float | str], ...] = ()) -> dict:
    """:func:`_rule`'s measurement under ``run``, made once: the rows that share it (a
    baseline) read it again."""
    return _rule(flow, quantity, reading, strategy, **dict(options))(run)


TABLE3 = (  # catalogue name, published excitatory and inhibitory success (table III)
    ("foil-re5000-st0.25", 0.88, 1.00), ("foil-re500-st0.25", 0.88, 1.00),
    ("foil-re5000-st0.1", 1.00, 1.00), ("foil-re500-st0.1", 1.00, 1.00),
    ("foil-re1000-intermittent", 1.00, 0.55), ("foil-re1000-curved", 0.91, 0.05),
    ("default", 0.99, 0.99), ("cylinder-re300", 0.80, 0.80),
    ("cylinder-re400", 0.85, 0.84), ("cylinder-re500", 1.00, 1.00),
)
"""Table III as published: the speed rules at the tail sensor in each CFD wake."""

TABLE3_FISH = ("fish3d-re2400-st0.42", 1.00, 0.76)
"""Table III's last row: the 3D agent's rules in the wake of a 3D undulating fish."""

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
                    agrees=rate_close,
                    reason=f"a control, not a published row: the published speed rate set "
                           f"beside the {words}'s, whose excitatory and inhibitory rules "
                           "mirror each other across the street, to show which cue the "
                           "published rows (excitatory = inhibitory in every cylinder) look "
                           "like",
                    field=name))
    return findings


def _volume_rule(flow: str, strategy: str) -> Callable:
    """A measurement of the 3D agent's rule in the volume ``flow`` (random starts, 90,000 in
    all), the decision step and time limit in the protocol's unit."""
    def measure(run: Run) -> dict:
        from trailtrack.analysis.evaluate import evaluate_volume
        from trailtrack.dynamics.evaluation3d import FULL_TRIALS_3D
        from trailtrack.dynamics.protocol import named_protocol
        from trailtrack.flows.named import open_volume

        protocol = named_protocol(run.protocol)
        field = open_volume(flow)
        record = evaluate_volume(flow, strategy=strategy, offset=-0.25, offset_units="lambda",
                                 dt=protocol.dt_periods(field),
                                 time_limit=protocol.time_limit_periods(field),
                                 trials=run.trials or FULL_TRIALS_3D, progress=False)
        s = record["summary"]
        return {"value": record["success_rate"], "outcomes": s["outcomes"],
                "terminal_radius_mean": s["terminal_radius_mean"],
                "arrival_time_periods_mean": s["arrival_time_periods"]["mean"],
                "n_trials": record["n_trials"]}

    return measure


_FISH3D_WAKE = ("trailtrack's 3D fish wake is stored within 2.5 L of the axis (the 2D wakes: 8 L), "
                "and 60-79 % of the trials leave it; at 16 cells per L its one-cell fin sheds "
                "too little (the lateral velocity on the axis falls from 1.25 U at the tail to "
                "0.016 U 0.75 L behind) and the towed fish feels a net drag (C_T -0.054) where "
                "the study's table calls its wake balanced (docs/validation.md, docs/results.md "
                "section 11.15); open: a resolved fin (32-48 cells per L) in a wider box, GPU "
                "work, would settle it")
FISH3D_REASONS = {"excitatory": _FISH3D_WAKE, "inhibitory": _FISH3D_WAKE}
"""Why the 3D rows differ, from the measurements of docs/results.md section 11.15."""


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
        agrees=rate_close, reason=reason, field=field)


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
    name, *published_3d = TABLE3_FISH
    for strategy, published in zip(("excitatory", "inhibitory"), published_3d, strict=True):
        findings.append(Finding(
            key=f"table3-fish3d-{strategy[:2]}", group="table3",
            statement=f"table III: the 3D agent's {strategy} rule (yaw and pitch by the speed's "
                      "transverse gradients at l = -0.25 lambda) in the wake of a 3D "
                      f"undulating fish ({name}, Re 2400, St 0.42)",
            published=published, measure=_volume_rule(name, strategy), agrees=rate_close,
            reason=FISH3D_REASONS[strategy], field=name))
    return findings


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
    for flow, quantity, where in TEMPORAL_FAILS:
        for strategy in ("temporal-difference", "temporal-difference-inverse"):
            findings.append(Finding(
                key=f"temporal-fails-{flow}-{strategy}", group="temporal",
                statement=f"appendix C2: {strategy} (tau = 1, Omega = 2, the raw {quantity} at "
                          f"the centre) fails in {where} ({flow}); value: its success minus "
                          "that of swimmers that never turn ('fails' read as within 10 points "
                          "of them)",
                published=0.0, measure=_beside_never_turn(flow, quantity, strategy),
                agrees=lambda p, m: m <= TOLERANCE, unit="points", field=_wake(flow),
                reason="open: the rule succeeds here with the study's definitions (the raw "
                       "value at the centre, tau 1 in T or in L/U, Omega 2), far above "
                       "swimmers that never turn, both signs alike; " + (
                           "in this steady plume it turns where the odor changes along its "
                           "path" if _wake(flow) is None else
                           "it reads the pattern moving past it: in the wake frozen in one "
                           "frame it loses much of it") +
                       " (docs/results.md section 11.12); the study's test of the claim is "
                       "not in its code"))
    return findings


TEMPORAL_FAILS = (("laminar-plume", "odor", "the laminar plume"),
                  ("default", "speed", "the vortical wake of a cylinder at Re 200"),
                  (TRAINING_WAKE, "speed", "the vortical training wake"))
"""Where the study says the temporal-difference rules fail: field, cue, description."""


def _wake(flow: str) -> str | None:
    """The catalogued wake a finding in ``flow`` needs (None: an analytic field)."""
    from trailtrack.flows.named import ANALYTIC_FIELDS

    return None if flow in ANALYTIC_FIELDS else flow


def _beside_never_turn(flow: str, quantity: str, strategy: str) -> Callable:
    """A temporal-difference rule's success minus that of swimmers that never turn (a reading
    below its threshold everywhere), both kept; tau 1 in the protocol's time unit (periods T
    under the text's protocol, L/U under the study's)."""
    def measure(run: Run) -> dict:
        from trailtrack.flows.named import build_field

        tau = 1.0 / build_field(flow).period if run.protocol == "study" else 1.0
        rule = _rule(flow, quantity, "raw", strategy, offset=0.0, omega=2.0, tau=tau)(run)
        still = _shared_rule(run, flow, quantity, "transverse", "excitatory",
                             (("offset", 0.0), ("threshold", 1e300)))
        return {"value": rule["value"] - still["value"], "rule": rule, "never_turn": still}

    return measure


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
                reason="over fig. 2f, g's region the inhibitory pressure rule passes 80 % in "
                       "80 / 67 % of the cells (text / study), the excitatory one in 0.6 / 17 % "
                       "(the fig9-pressure rows; docs/results.md section 11.14)"),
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


FIG3E_DTS = (0.1, 0.2, 0.3, 0.4, 0.5)
"""Fig. 3e's decision steps beside the protocol's 0.05, in periods T: up to 0.5 T."""
FIG3E_THRESHOLDS = (0.001, 0.01)
"""Fig. 3e's thresholds s_min beside none, as fractions of the speed's largest gradient in the
training wake (``Field.gradient_scale``; the values of the study's axis are not given)."""


def _fig3e() -> list[Finding]:
    """Fig. 3e: the rules' success is robust to the decision step and to the threshold."""
    def worst(strategy: str, varied: str) -> Callable:
        def measure(run: Run) -> dict:
            from trailtrack.flows.named import build_field

            def rate(**options) -> dict:  # the base rate is the dt and threshold rows' both
                return _shared_rule(run, TRAINING_WAKE, "speed", "transverse", strategy,
                                    (("offset", -0.25), ("offset_units", "lambda"),
                                     *options.items()))

            base = rate()
            if varied == "dt":
                others = {dt: rate(dt=dt) for dt in FIG3E_DTS}
            else:
                scale = build_field(TRAINING_WAKE).gradient_scale("speed")
                others = {f: rate(threshold=f * scale) for f in FIG3E_THRESHOLDS}
            drops = {k: r["value"] - base["value"] for k, r in others.items()}
            return {"value": min(drops.values()), "base": base["value"],
                    "rates": {str(k): r["value"] for k, r in others.items()}}

        return measure

    varied = {"dt": "the decision step (0.1 to 0.5 T against the protocol's)",
              "threshold": "the sensing threshold s_min (0.1 % and 1 % of the speed's largest "
                           "gradient against none)"}
    return [Finding(
        key=f"fig3e-{name}-{strategy}", group="robust",
        statement=f"fig. 3e: the {strategy} rule's success is robust to {what}; value: its "
                  "largest fall in success (transverse speed at l = -0.25 lambda, training "
                  "wake; 'robust' read as within 10 points)",
        published=0.0, measure=worst(strategy, name), agrees=lambda p, m: m >= -TOLERANCE,
        unit="points", field=TRAINING_WAKE,
        reason=FIG3E_REASONS[name])
        for name, what in varied.items() for strategy in ("excitatory", "inhibitory")]


FIG3E_REASONS = {
    "dt": "it holds up to 0.4 T (the inhibitory rule within 6 points, the excitatory within 23, "
          "its dip at 0.3 T) and breaks at 0.5 T: deciding once every half period, the swimmer "
          "reads the street, whose transverse gradient alternates each half period, at the "
          "same two phases, and each decision turns it 1.5 rad (Omega 3); the inhibitory rule "
          "falls from 85 % at 0.45 T to 9 % at 0.5 T and 0 at 0.55 T (docs/results.md section "
          "11.13)",
    "threshold": "open: a threshold of 0.1 % of the speed's largest gradient costs the rules "
                 "4-21 points and 1 % 16-26 points in the training wake (the excitatory rule in "
                 "the cylinder wake loses none: docs/results.md sections 1.5 and 11.13); the "
                 "study's values of s_min are not given"}
"""What explains each of fig. 3e's rows: the measurements of docs/results.md section 11.13."""


def _gradient_bias() -> list[Finding]:
    """Fig. 1e / 2h: the gradient the successful swimmers sense points across the stream more
    often than the wake's gradient does."""
    def measure(run: Run) -> dict:
        from trailtrack.analysis.stats import part, trajectory_statistics

        record = trajectory_statistics(
            TRAINING_WAKE, quantity="speed", reading="transverse", strategy="excitatory",
            offset=-0.25, offset_units="lambda", protocol=run.protocol, trials=run.trials,
            path_trials=min(run.trials or 1000, 1000), progress=False)
        directions = part(record, "directions")
        grid = directions["grid"]["cross_stream_fraction"]
        paths = directions["successful_paths"]["cross_stream_fraction"]
        return {"value": paths - grid, "grid": grid, "successful_paths": paths,
                "success": part(record, "outcomes")["success_rate"]}

    return [Finding(
        key="fig1e-gradient-bias", group="text",
        statement="fig. 1e / 2h: along successful paths the sensed gradient is biased across "
                  "the stream; value: the share of across-stream speed gradients along the "
                  "excitatory rule's successful paths minus on a grid of the training wake "
                  "(published: no number; 'biased' read as above 0)",
        published=None, measure=measure, agrees=lambda p, m: m > 0.0, unit="points",
        field=TRAINING_WAKE, reason="")]


def findings() -> list[Finding]:
    """Every finding of the study trailtrack measures, in report order."""
    maps = _maps()
    return [*_table3(), *_table3_side_cues(), *table2_findings(), *policy_findings(),
            *_robust(maps), *_cue_maps(maps), *_fig3e(), *_gradient_bias(), *_temporal(),
            *_vorticity(), *_text()]
