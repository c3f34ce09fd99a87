"""``trailtrack reproduce``: every finding of the study, measured under both protocols, beside
its published value, with a verdict and, for every difference, its reason and evidence.

A finding (:class:`Finding`) says what the study published, how trailtrack measures it (one
measurement per protocol of :data:`dynamics.protocol.PROTOCOLS`, or none where trailtrack
cannot yet), and how close counts as agreeing. Measurements are cached one file per finding and
protocol under ``out/cells/``, written atomically, so an interrupted run resumes and a finished
one is not run again; what they build on the way (trained policies, sweeps, computed odor
fields) is kept under ``out/`` too. ``report.md``, ``report.json`` and ``table3.png`` are
rewritten from the cache at the end. ``quick`` runs the findings whose fields ship with the
package or are generated already (:func:`flows.catalogue.is_available`) and that need no
training, on ``QUICK_TRIALS`` trials each; the full run uses all 76,500 trials and the
catalogue, generating a wake on first use (about an hour each), and trains table II's policies
(:data:`analysis.finding.TRAINING`); the findings themselves are in :mod:`analysis.findings`
and :mod:`analysis.table2`.
"""

from __future__ import annotations

import time
from pathlib import Path

from tqdm.auto import tqdm

from trailtrack.analysis.finding import (
    GROUPS,
    TOLERANCE,
    TRAINER,
    TRAINING,
    Finding,
    Run,
)
from trailtrack.analysis.findings import SIDE_CUES, findings
from trailtrack.core.pool import check_ray
from trailtrack.core.records import read_record, write_json
from trailtrack.core.validation import ParameterError

QUICK_TRIALS = 5000
"""Trials per measurement with ``quick`` (drawn from each protocol's grid, seeded)."""


def _available(field: str | None) -> bool:
    from trailtrack.flows.catalogue import is_available

    return field is None or is_available(field)


def _cell(out: Path, mode: str, finding: Finding, run: Run) -> Path:
    """The cache file of ``finding`` under ``run`` (a training's names its trainer and
    budget: cells of the preset's earlier stable-baselines3 form, named by budget alone, are
    never read as the study trainer's)."""
    budget = f"-{TRAINER}-{run.instances}x{run.episodes}" if finding.trains else ""
    return out / "cells" / mode / f"{finding.key}-{run.protocol}{budget}.json"


def _reported(out: Path, mode: str, finding: Finding, run: Run) -> dict | None:
    """The measurement of ``finding`` the report shows: ``run``'s, or for a training not run
    at ``run``'s budget, the one cached at the largest budget (most episodes, then
    instances), so that a cue trained further is shown at its best-informed."""

    path = _cell(out, mode, finding, run)
    if not path.exists() and finding.trains:
        def budget(cached: Path) -> tuple[int, int]:
            instances, episodes = cached.stem.rsplit("-", 1)[1].split("x")
            return int(episodes), int(instances)

        cached = sorted(path.parent.glob(f"{finding.key}-{run.protocol}-{TRAINER}-*x*.json"),
                        key=budget)
        path = cached[-1] if cached else path
    return read_record(path, "delete it to run that finding again") if path.exists() else None


def reproduce(out: str | Path, *, quick: bool = False, only: tuple[str, ...] | None = None,
              trials: int | None = None, training: tuple[int, int] = TRAINING,
              protocols: tuple[str, ...] | None = None, workers: int | None = None,
              generate: bool | None = None, restart: bool = False,
              progress: bool = True, device: str = "cpu", ray: str | None = None) -> dict:
    """Measure the findings (``only``: those of these :data:`GROUPS`, or whose keys begin with
    these names: ``table2-speed``) under both protocols into ``out``, resuming from its cache
    (``restart``: the cache of this mode, the sweeps and the trainings are deleted first; the
    carried odor fields, which depend on the wake alone, are kept), and write the report
    there; returns ``report.json``.
    ``trials``: per measurement (default: :data:`QUICK_TRIALS` with ``quick``, else all);
    ``training``: table II's instances per cue and episodes each; ``protocols``: measure
    under these only (default: all of :data:`dynamics.protocol.PROTOCOLS`; the report shows
    the others' cached measurements, if any); ``workers``: processes of the sweeps and
    trainings (None: one per core); ``generate``: generate the wakes not yet available
    (default: unless ``quick``); ``device``: where the rules' evaluations and sweeps run
    (``cuda``: on the GPU; sweeps' cells then run there, trainings on ``ray`` if given);
    ``ray``: a Ray address to run the sweeps' cells and the trainings' instances as Ray tasks.
    The report holds every finding, measured by this run or an earlier
    one of the same mode, or not run."""
    from trailtrack.dynamics.protocol import PROTOCOLS
    from trailtrack.dynamics.rollout_cuda import check_device

    check_device(device)
    check_ray(ray, workers)
    every = findings()
    for name in only or ():
        if name not in GROUPS and not any(f.key.startswith(name) for f in every):
            raise ParameterError(f"{name!r} is neither a group nor the start of a finding's "
                                 f"key; choose from: {', '.join(GROUPS)}, or a key such as "
                                 f"table2-speed (report.json lists them)")
    for protocol in protocols or ():
        if protocol not in PROTOCOLS:
            raise ParameterError(f"unknown protocol {protocol!r}; choose from: "
                                 f"{', '.join(PROTOCOLS)}")
    instances, episodes = training
    if instances < 1 or episodes < 1:
        raise ParameterError(f"training needs at least 1 instance of 1 episode (got "
                             f"{instances} x {episodes})")
    out = Path(out)
    chosen = [f for f in every if only is None or f.group in only
              or any(f.key.startswith(name) for name in only)]
    trials = trials or (QUICK_TRIALS if quick else None)
    mode = ("quick" if quick else "full") + ("" if trials in (None, QUICK_TRIALS) else
                                             f"-{trials}")
    generate = not quick if generate is None else generate
    if restart:
        import shutil

        for folder in (out / "cells" / mode, out / "sweeps", out / "train"):
            shutil.rmtree(folder, ignore_errors=True)
    runs = {p: Run(p, trials, out, instances, episodes, workers, device, ray)
            for p in PROTOCOLS}
    jobs = [(f, runs[p]) for f in chosen for p in protocols or PROTOCOLS
            if f.measure is not None]
    with tqdm(total=len(jobs), desc="reproduce", unit="run", disable=not progress) as bar:
        for finding, run in jobs:
            path = _cell(out, mode, finding, run)
            if not path.exists() and (generate or _available(finding.field)) and \
                    not (quick and finding.trains):
                began = time.perf_counter()
                measured = finding.measure(run)
                write_json(path, {"key": finding.key, "protocol": run.protocol,
                                  "trials": trials, "wall_time_s": time.perf_counter() - began,
                                  **measured})
            bar.update()
    report = _report(out, every, mode, runs)
    write_json(out / "report.json", report)
    (out / "report.md").write_text(markdown_report(report))
    _plot_table3(report, out / "table3.png")
    return report


def _report(out: Path, every: list[Finding], mode: str, runs: dict[str, Run]) -> dict:
    shared = next(iter(runs.values()))  # trials and training budget, the same in every run
    rows = []
    for f in every:
        measured = {protocol: _reported(out, mode, f, run) for protocol, run in runs.items()}
        values = [m["value"] for m in measured.values() if m is not None]
        if f.measure is None:
            verdict = "open"
        elif not values:
            verdict = "not run"
        elif f.trains and any(m["instances"] < TRAINING[0] or m["episodes"] < TRAINING[1]
                              for m in measured.values() if m is not None):
            verdict = "reduced budget"  # a share of a few short runs is no verdict on table II
        else:
            verdict = "agrees" if all(f.agrees(f.published, v) for v in values) else "differs"
        if verdict == "agrees":
            reason = ""
        elif verdict == "not run":
            reason = _not_run(f)
        else:
            reason = f.explain(measured) if f.explain is not None else f.reason
        rows.append({"key": f.key, "group": f.group, "statement": f.statement, "unit": f.unit,
                     "published": f.published, "measured": measured, "verdict": verdict,
                     "reason": reason})
    wall = sum(m.get("wall_time_s", 0.0) for row in rows for m in row["measured"].values()
               if m is not None)
    return {"mode": mode, "trials": shared.trials or "full", "tolerance": TOLERANCE,
            "training": {"instances": shared.instances, "episodes": shared.episodes},
            "wall_time_s": wall, "rows": rows}


def _not_run(finding: Finding) -> str:
    if not _available(finding.field):
        return (f"needs the wake {finding.field} (trailtrack wake generate {finding.field}), "
                "which --quick and --no-generate do not generate")
    if finding.trains:
        return ("needs training (the study's PPO, each protocol), which --quick does not do: "
                "trailtrack reproduce --only table2 [--train-instances N --train-episodes E]")
    return f"not measured yet in this mode: trailtrack reproduce --only {finding.group}"


def markdown_report(report: dict) -> str:
    """The report as Markdown: one row per finding."""
    def shown(value: float | None, unit: str) -> str:
        if value is None:
            return "-"
        if unit == "rate":
            return f"{100 * value:.1f} %"
        if unit == "T":
            return f"{value:+.2f} T"
        return f"{100 * value:+.1f} points" if unit == "points" else f"{value:.2f} L"

    instances, episodes = TRAINING
    lines = [
        "# The study's findings, reproduced",
        "",
        f"Mode: {report['mode']} ({report['trials']} trials per measurement); a success rate "
        f"agrees within {100 * report['tolerance']:.0f} points. `text` and `study` are the two "
        "protocols (docs/science.md sections 5 and 5.7). Regenerate with `trailtrack "
        f"reproduce{' --quick' if report['mode'].startswith('quick') else ''}` (its "
        f"measurements took {report['wall_time_s']:.0f} s). Table II's rows give their "
        "training budget in the reason; trained below the study's "
        f"({instances} instances of {episodes:,} episodes per cue) they say \"reduced "
        "budget\", not a verdict.",
        "",
        "| finding | published | text | study | verdict | reason for a difference |",
        "|---|---|---|---|---|---|",
    ]
    for row in report["rows"]:
        unit = row["unit"]
        measured = [shown((row["measured"][p] or {}).get("value"), unit)
                    for p in ("text", "study")]
        lines.append(f"| {row['statement']} | {shown(row['published'], unit)} | "
                     f"{measured[0]} | {measured[1]} | {row['verdict']} | {row['reason']} |")
    return "\n".join(lines) + "\n"


def _plot_table3(report: dict, path: Path) -> None:
    """Published and measured success of the table III rows, side by side: the published
    speed rows above, the side cues' control rows (beside the published speed rates) below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = [r for r in report["rows"] if r["group"] == "table3" and r["published"] is not None]
    if not rows:
        return
    side = [r for r in rows if any(f"-{cue}-" in r["key"] for cue in SIDE_CUES)]
    panels = [(f"Table III: the transverse speed rules ({report['mode']})",
               [r for r in rows if r not in side]),
              ("read with the cues whose sign flips with the side (controls, beside the "
               "published speed rates)", side)]
    panels = [(title, chosen) for title, chosen in panels if chosen]
    width = max(6.0, 0.6 * max(len(chosen) for _, chosen in panels))
    fig, axes = plt.subplots(len(panels), 1, figsize=(width, 4.0 * len(panels)), squeeze=False)
    for ax, (title, chosen) in zip(axes[:, 0], panels, strict=True):
        x = np.arange(len(chosen))
        for shift, name in ((-0.27, "published"), (0.0, "text"), (0.27, "study")):
            heights = np.array([100 * (r["published"] if name == "published" else
                                       (r["measured"][name] or {"value": np.nan})["value"])
                                for r in chosen])
            ax.bar(x + shift, heights, 0.27, label=name)
            for i in np.flatnonzero(np.isnan(heights)):  # not measured: say so, not a zero bar
                ax.text(x[i] + shift, 2.0, "not run", rotation=90, fontsize=6, color="0.5",
                        ha="center", va="bottom")
        ax.set_xticks(x, [r["key"].removeprefix("table3-") for r in chosen], rotation=60,
                      ha="right", fontsize=8)
        ax.set_ylabel("success (%)")
        ax.set_ylim(0, 105)
        ax.set_title(title)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))  # beside the bars, not over them
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
