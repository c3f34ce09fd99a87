"""The findings measured on success maps over fig. 2f, g's region (:data:`ROBUST_REGION`) in
the training wake, for ``trailtrack reproduce`` (:mod:`analysis.findings` orders them): the
robust region (fig. 2f, g) and every cue read across and along the body (figs. 9 and 10).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np

from trailtrack.analysis.finding import TOLERANCE, TRAINING_WAKE, Finding, Run

ROBUST_REGION = (np.linspace(-0.75, -0.05, 15), np.geomspace(0.025, 0.5, 12))
"""Fig. 2f, g's region: sensor offsets l / L in [-0.75, 0), turning radii V / (Omega L) in
[0.025, 0.5]."""

ROBUST_TRIALS = 1000
"""Trials per cell of the robust region's map, at most, in every mode: a share of cells above
80 % needs no more (at 80 % success the sampling error of a cell is 1.3 points), and the 360
cells of each protocol at 76,500 trials would cost 76 times as much."""


def _difference(first: Callable, second: Callable, names: tuple[str, str],
                key: str = "value") -> Callable:
    """A measurement of ``first``'s ``key`` minus ``second``'s, both kept under ``names``."""
    def measure(run: Run) -> dict:
        a, b = first(run), second(run)
        return {"value": a[key] - b[key], names[0]: a, names[1]: b}

    return measure


def _maps() -> Callable[[Run, str, str], tuple[dict, int]]:
    """The training wake's success maps over :data:`ROBUST_REGION`, both rules, one per run,
    cue and reading, each swept once (the rows that share a map read it again) and plotted
    beside the report: the transverse speed's (fig. 2f, g) as ``robust-PROTOCOL-TRIALS``, the
    others (figs. 9 and 10) as ``map-QUANTITY-READING-PROTOCOL-TRIALS``; returns the sweep and
    its trials per cell."""
    @cache
    def swept(run: Run, quantity: str, reading: str) -> tuple[dict, int]:
        from trailtrack.analysis.sweep import STRATEGIES, plot, sweep

        offsets, radii = ROBUST_REGION
        trials = min(run.trials or ROBUST_TRIALS, ROBUST_TRIALS)
        name = "robust" if (quantity, reading) == ("speed", "transverse") else \
            f"map-{quantity}-{reading}"
        stem = f"{name}-{run.protocol}-{trials}"
        record = sweep(TRAINING_WAKE, quantity=quantity, reading=reading,
                       strategies=STRATEGIES, offsets=offsets, offset_units="L", radii=radii,
                       trials=trials, protocol=run.protocol,
                       path=run.folder / "sweeps" / f"{stem}.json",
                       workers=run.workers if run.device == "cpu" else None, progress=False,
                       device=run.device, ray=run.ray if run.device == "cpu" else None)
        plot(record, run.folder / f"{stem}.png")
        return record, trials

    return swept


def _share(maps: Callable, quantity: str, reading: str, strategy: str) -> Callable[[Run], dict]:
    """A measurement of one rule's map (:func:`_maps`): the share of its cells at 80 % or
    above, with the map's median, smallest success and size."""
    def measure(run: Run) -> dict:
        from trailtrack.analysis.sweep import grid_of

        record, trials = maps(run, quantity, reading)
        grid = grid_of(record, strategy)
        return {"value": float(np.mean(grid >= 0.8)), "cells": int(grid.size),
                "trials_per_cell": trials,
                "success_median": float(np.median(grid)),
                "success_min": float(np.min(grid))}

    return measure


def _robust(maps: Callable) -> list[Finding]:
    return [Finding(
        key=f"robust-{strategy}", group="robust",
        statement=f"fig. 2f, g: the {strategy} rule succeeds in over 80 % of trials over nearly "
                  "all of l / L in [-0.75, 0) and V / (Omega L) in [0.025, 0.5]; value: the "
                  "share of the region's 15 x 12 cells above 80 % (transverse speed, training "
                  "wake; 'nearly all' read as at least 90 %)",
        published=None, measure=_share(maps, "speed", "transverse", strategy),
        agrees=lambda p, m: m >= 0.9,
        reason="not the protocol (52-53 % excitatory, 70-73 % inhibitory under both), nor "
               "how the text's range Omega L / U in [0.5, 10] is sampled (evenly in Omega, 20 "
               "rates: 72-73 % and 54-58 %): the excitatory rule fades at large turning radii "
               "(all offsets fail from 0.22), the inhibitory one circles at small radii with "
               "the sensor far behind (docs/results.md section 11.5)",
        field=TRAINING_WAKE) for strategy in ("excitatory", "inhibitory")]


CUES = ("speed", "pressure", "vorticity", "odor")
"""Fig. 9's cues (signed vorticity, as the study's code reads it), each mapped over
:data:`ROBUST_REGION` with both readings, transverse and longitudinal (fig. 10)."""

REGION = ("over the region of fig. 2f, g (l / L in [-0.75, 0), V / (Omega L) in [0.025, 0.5], "
          "15 x 12 cells, training wake)")
"""Where figs. 9 and 10's rows are measured, in their statements."""


def _cue_maps(maps: Callable) -> list[Finding]:
    """Figs. 9 and 10 over the robust region: every cue works with both rules but odor, which
    works only with the excitatory one; pressure favours the inhibitory rule; vorticity does
    worse than speed; read along the body, speed works as well as across it, the other cues
    worse. The speed's transverse map is the robust rows' own."""
    share = {(q, r, s): _share(maps, q, r, s) for q in CUES
             for r in ("transverse", "longitudinal") for s in ("excitatory", "inhibitory")}
    findings = []
    for cue in CUES[1:]:
        for strategy in ("excitatory", "inhibitory"):
            fails = (cue, strategy) == ("odor", "inhibitory")
            findings.append(Finding(
                key=f"fig9-{cue}-{strategy}", group="robust",
                statement=f"fig. 9: the {strategy} rule with the transverse {cue} gradient "
                          + ("does not work (odor works only with the excitatory rule)"
                             if fails else "succeeds in over 80 % of trials nearly everywhere")
                          + f" {REGION}; value: the share of cells at 80 % or above "
                          + ("('does not work' read as at most 10 %)" if fails else
                             "('nearly all' read as at least 90 %, as the robust rows)"),
                published=None, measure=share[(cue, "transverse", strategy)],
                agrees=(lambda p, m: m <= 0.1) if fails else (lambda p, m: m >= 0.9),
                reason=FIG9_REASONS[(cue, strategy)], field=TRAINING_WAKE))
    findings.append(Finding(
        key="fig9-pressure-favours-inhibitory", group="robust",
        statement=f"fig. 9: pressure favours the inhibitory rule {REGION}; value: the "
                  "inhibitory rule's share of cells at 80 % or above minus the excitatory "
                  "rule's (transverse; 'favours' read as above by more than 10 points)",
        published=None,
        measure=_difference(share[("pressure", "transverse", "inhibitory")],
                            share[("pressure", "transverse", "excitatory")],
                            ("inhibitory", "excitatory")),
        agrees=lambda p, m: m > TOLERANCE, unit="points", field=TRAINING_WAKE,
        reason=FIG9_REASONS["pressure-favours"]))
    for strategy in ("excitatory", "inhibitory"):
        findings.append(Finding(
            key=f"fig9-vorticity-underperforms-{strategy}", group="robust",
            statement=f"fig. 9 and table II: vorticity underperforms speed ({strategy} rule) "
                      f"{REGION}; value: the signed vorticity's share of cells at 80 % or above "
                      "minus the speed's (transverse; 'underperforms' read as below by more "
                      "than 10 points)",
            published=None,
            measure=_difference(share[("vorticity", "transverse", strategy)],
                                share[("speed", "transverse", strategy)],
                                ("vorticity", "speed")),
            agrees=lambda p, m: m < -TOLERANCE, unit="points", field=TRAINING_WAKE,
            reason=FIG9_REASONS[("vorticity-underperforms", strategy)]))
    for cue in CUES:
        for strategy in ("excitatory", "inhibitory"):
            speed = cue == "speed"
            findings.append(Finding(
                key=f"fig10-{cue}-{strategy}", group="robust",
                statement=f"fig. {'7a' if speed else '10'}: the {strategy} rule with the "
                          f"longitudinal {cue} gradient at the tail works "
                          + ("as well as with the transverse one" if speed else
                             "worse than with the transverse one")
                          + f" {REGION}; value: the longitudinal reading's share of cells at "
                          "80 % or above minus the transverse one's ("
                          + ("'as well' read as within 10 points or above)" if speed else
                             "'worse' read as below by more than 10 points)"),
                published=None,
                measure=_difference(share[(cue, "longitudinal", strategy)],
                                    share[(cue, "transverse", strategy)],
                                    ("longitudinal", "transverse")),
                agrees=(lambda p, m: m >= -TOLERANCE) if speed else
                       (lambda p, m: m < -TOLERANCE),
                unit="points", field=TRAINING_WAKE, reason=FIG10_REASONS[(cue, strategy)]))
    return findings


FIG9_REASONS = {
    ("pressure", "excitatory"):
        "open: the excitatory pressure rule passes in 0.6 / 17 % of the cells (text / study; "
        "median 13 / 28 %), only at V / (Omega L) 0.033-0.098 with the sensor at l <= -0.35 L "
        "under the study protocol (one cell under the text's), as at the rules' own point "
        "(7.1 %, docs/results.md section 1.3) and as table II's pressure policies, none of "
        "them excitatory (0/9): 'both signs' and 'favours the inhibitory one' cannot both hold "
        "here; fig. 9's values, not published, would settle which the study means "
        "(docs/results.md section 11.14)",
    ("pressure", "inhibitory"):
        "not the protocol (80 / 67 % of the cells, text / study; median 97 / 90 %): the "
        "inhibitory pressure rule fails at the smallest turning radius with the sensor far "
        "behind (V / (Omega L) 0.025, Omega 10: 12 / 13 of 15 cells) and at the largest (0.5: "
        "every cell), and under the study protocol also at 0.033 and from 0.13 on "
        "with the sensor near the centre, where the inhibitory speed rule fails too "
        "(docs/results.md sections 11.5 and 11.14)",
    **dict.fromkeys((("vorticity", "excitatory"), ("vorticity", "inhibitory")),
        "the signed-vorticity rules pass in 87 / 88 % of the cells under the text protocol "
        "(ex / in) and 72 / 73 % under the study's, the two rules alike (each mirrors the "
        "other across the street: cell by cell within 1 point on average); they fail at the "
        "smallest turning radius (V / (Omega L) 0.025; under the study protocol 0.033 too: 23 "
        "of 30 cells) and at the largest with the sensor nearest the centre (at 0.5 from l = "
        "-0.35 L under the text protocol, -0.55 L under the study's); more cells pass than "
        "the speed rules' (docs/results.md section 11.14)"),
    ("odor", "excitatory"):
        "open: the excitatory odor rule passes in 23 / 32 % of the cells (text / study; median "
        "68 / 75 %), mostly at V / (Omega L) 0.043-0.13 (Omega 1.9-5.8) with the sensor behind "
        "and in none from 0.17 on, where it turns too slowly; the shipped odor is the lattice's "
        "(Pe 1000) stored at 0.12 L, which moves odor rules by up to 14 points "
        "(docs/results.md section 1.6), where the study's loaded data has Pe 100: the map on "
        "that odor would settle it (docs/results.md section 11.14)",
    ("odor", "inhibitory"): "",
    "pressure-favours": "",
    ("vorticity-underperforms", "excitatory"):
        "open: signed vorticity does better than speed here, +34 / +20 points of share (text / "
        "study), passing at the large turning radii where the excitatory speed rule fades (V "
        "/ (Omega L) >= 0.22: 46 / 37 of 60 cells against the speed's 2 / 0), and "
        "trailtrack's signed-vorticity RL instances learn first (docs/results.md section "
        "11.6): neither the rule nor its training underperforms in this wake; the study's "
        "wake, not published, would settle it (docs/results.md section 11.14)",
    ("vorticity-underperforms", "inhibitory"):
        "open: signed vorticity does as well as speed or better here, +18 / 0 points of share "
        "(text / study): it passes at small radii with the sensor far behind, where the "
        "inhibitory speed rule circles, and fails at the smallest radii under the study "
        "protocol (V / (Omega L) <= 0.033: 23 of 30 cells); trailtrack's signed-vorticity RL "
        "instances learn first (docs/results.md section 11.6); the study's wake, not "
        "published, would settle it (docs/results.md section 11.14)",
}
"""What explains each of fig. 9's rows: the maps of docs/results.md section 11.14 (empty:
the row agrees under both protocols)."""

FIG10_REASONS = {
    ("speed", "excitatory"): "",
    ("speed", "inhibitory"):
        "read along the body the two speed rules mirror each other across the street (65 / 63 "
        "% of the cells under the text protocol, 60 / 59 % under the study's; cell by cell "
        "within 2 points on average), so the longitudinal map matches one transverse map: "
        "above the excitatory (+12 / +8 points, the row above), below the inhibitory (-7 / "
        "-14), which holds at the largest radii (V / (Omega L) 0.38-0.5: 19 / 20 of 30 cells) "
        "where the longitudinal rules fade (10 / 2) (docs/results.md section 11.14)",
    ("pressure", "excitatory"):
        "the transverse excitatory pressure rule already fails nearly everywhere (0.6 / 17 % "
        "of the cells, text / study: fig9-pressure-excitatory), leaving little to do worse "
        "than; the longitudinal pressure rules, mirrors of each other (6.1 / 5.0 % text, "
        "6.1 / 5.6 % study), lie 74 / 61 points below the cue's working transverse rule, the "
        "inhibitory one (the next row; docs/results.md section 11.14)",
    ("pressure", "inhibitory"): "",
    ("vorticity", "excitatory"): "",
    ("vorticity", "inhibitory"): "",
    ("odor", "excitatory"): "",
    ("odor", "inhibitory"):
        "the transverse inhibitory odor rule passes in no cell (fig9-odor-inhibitory: it does "
        "not work, as the study says), leaving nothing to do worse than; the longitudinal "
        "odor rules pass in none either, 23 / 32 points below the cue's working transverse "
        "rule, the excitatory one (the row above; docs/results.md section 11.14)",
}
"""What explains each of fig. 10's rows: the maps of docs/results.md section 11.14 (empty:
the row agrees under both protocols)."""
