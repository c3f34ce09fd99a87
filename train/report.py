"""The report of a training run: which instances converged and to which rule, as a table
(JSON and Markdown), the learning curves and the policy maps (PNG)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from trailtrack.core.records import read_record
from trailtrack.core.validation import ParameterError, choice
from trailtrack.flows.catalogue import WakeNotGeneratedError
from trailtrack.flows.named import build_field
from trailtrack.train.classify import classify, policy_map
from trailtrack.train.policy import load_controller
from trailtrack.train.ppo import DAMAGED, MODELS, TrainConfig

CONVERGED = 0.8
"""Success over an instance's last 1000 training episodes that counts as converged."""

COLOURS = {"excitatory": "tab:red", "inhibitory": "tab:blue", "neither": "tab:green",
           "unconverged": "tab:gray"}


def _training_field(folder: Path, config: TrainConfig):
    """The field an instance trained in, as its config names it: a catalogued wake only if it
    is generated already (a run from elsewhere starts no CFD), else a one-line error naming
    the command that generates it."""
    try:
        return build_field(config.flow, seed=config.seed, duration=10.0, generate=False)
    except WakeNotGeneratedError as error:
        raise WakeNotGeneratedError(f"{folder} was trained in {config.flow}, and reading a "
                                    f"run generates no wake: {error}") from None


def _progress(folder: Path) -> np.ndarray:
    """``(return, success)`` of each episode of ``progress.csv``; damaged, a one-line error."""
    path = folder / "progress.csv"
    if not path.exists():
        raise ParameterError(f"{folder} has no progress.csv: it is not a training instance")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    try:
        return np.array([[float(r["return"]), float(r["success"])] for r in rows]).reshape(-1, 2)
    except (KeyError, TypeError, ValueError) as error:
        raise ParameterError(f"{path} is damaged ({error!r}); {DAMAGED}") from None


def _recent_and_peak(success: np.ndarray, window: int = 1000) -> tuple[float, float]:
    """Success over the last ``window`` episodes, and the best over any ``window`` in a row
    (a policy can learn and then lose a rule: PPO's progress is not monotone)."""
    if success.size == 0:
        return 0.0, 0.0
    window = min(window, success.size)
    moving = np.convolve(success, np.ones(window) / window, mode="valid")
    return float(success[-window:].mean()), float(moving.max())


def _policy(folder: Path, model: str) -> tuple[Path, float | None]:
    """The policy file of ``folder`` to classify, with the recent success it was saved at
    (None for the final policy: its recent success is the learning curve's end)."""
    if model == "final":
        return folder, None
    state = folder / "state.json"
    best = read_record(state, DAMAGED).get("best_success") if state.exists() else None
    if best is None or not any((folder / f"best.{suffix}").exists() for suffix in ("npz", "zip")):
        raise ParameterError(f"{folder} keeps no best policy (best.npz; trained before "
                             "'trailtrack train' kept them); report its final one with "
                             "--model final")
    return folder / "best", float(best)


def report(run: str | Path, converged: float = CONVERGED, model: str = "final") -> dict:
    """Classify the ``model`` policy (see :data:`MODELS`) of every instance of ``run`` (a
    folder of ``instance-NN`` folders). An instance counts as converged when its success over
    the last 1000 episodes before that policy reached ``converged``."""
    choice("model", model, MODELS)
    run = Path(run)
    folders = sorted(p for p in run.glob("instance-*") if p.is_dir())
    if not folders:
        raise ParameterError(f"{run} holds no instance-NN folders of 'trailtrack train'")
    instances = []
    scales: dict[tuple[str, str], float] = {}  # one per flow and cue: a run's maps share axes
    for folder in folders:
        policy, recent_before = _policy(folder, model)
        config, controller = load_controller(policy)
        if config.agent != "unicycle":
            raise ParameterError(f"{folder} trained the {config.agent}: the report classifies "
                                 "the unicycle's turn-rate policies (a fish run's learning "
                                 "curve is its progress.csv)")
        progress = _progress(folder)
        recent, peak = _recent_and_peak(progress[:, 1])
        at_policy = recent if recent_before is None else recent_before
        key = (config.flow, config.quantity)
        if key not in scales:
            scales[key] = _training_field(folder, config).gradient_scale(config.quantity)
        scale = scales[key]
        mapped = policy_map(controller, scale)
        label = classify(mapped.tail_response, at_policy >= converged)
        instances.append({"name": folder.name, "policy": str(policy), "seed": config.seed,
                          "episodes": int(progress.shape[0]), "recent_success": recent,
                          "peak_success": peak, "policy_success": at_policy,
                          "tail_response": mapped.tail_response, "class": label,
                          "quantity": config.quantity, "flow": config.flow,
                          "signal_scale": scale})
    done = [i for i in instances if i["class"] != "unconverged"]

    def among_converged(label: str) -> float | None:  # None: no instance converged
        return sum(i["class"] == label for i in done) / len(done) if done else None

    return {
        "run": str(run),
        "model": model,
        "converged_threshold": converged,
        "convergence_fraction": len(done) / len(instances),
        "ever_converged_fraction": sum(i["peak_success"] >= converged for i in instances)
        / len(instances),
        "excitatory_fraction": among_converged("excitatory"),
        "inhibitory_fraction": among_converged("inhibitory"),
        "instances": instances,
    }


def report_runs(runs: list[str | Path], converged: float = CONVERGED, model: str = "final",
                on_figure=None) -> list[dict]:
    """:func:`report` of every run, each drawn (:func:`plot`) to ``RUN/report.png`` (or
    ``RUN/report-MODEL.png``); ``on_figure(path)`` is told of each figure once written."""
    reports = []
    for run in runs:
        result = report(run, converged, model)
        figure = Path(run) / ("report.png" if model == "final" else f"report-{model}.png")
        plot(run, result, figure)
        if on_figure is not None:
            on_figure(figure)
        reports.append(result)
    return reports


def markdown(reports: list[dict]) -> str:
    """One row per run (per sensory cue): instances, convergence and class fractions, and the
    success over the last 1000 training episodes before each classified policy."""
    lines = ["| cue | flow | policy | instances | converged | excitatory | inhibitory | "
             "training success at the policy, min / median / max | ever converged |",
             "|---" * 9 + "|"]
    for r in reports:
        first = r["instances"][0]
        recent = np.array([i["policy_success"] for i in r["instances"]])
        ex, inh = ("-" if f is None else f"{f:.0%}"
                   for f in (r["excitatory_fraction"], r["inhibitory_fraction"]))
        lines.append(f"| {first['quantity']} | {first['flow']} | {r['model']} | "
                     f"{len(r['instances'])} | "
                     f"{r['convergence_fraction']:.0%} | {ex} | {inh} | "
                     f"{100 * recent.min():.0f} / "
                     f"{100 * np.median(recent):.0f} / {100 * recent.max():.0f} % | "
                     f"{r['ever_converged_fraction']:.0%} |")
    return "\n".join(lines)


def plot(run: str | Path, result: dict, out: str | Path, window: int = 200) -> None:
    """Learning curves (moving success, coloured by class) and policy maps, one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run)
    n = len(result["instances"])
    cols = min(n, 5)
    rows = -(-n // cols)
    fig = plt.figure(figsize=(3.2 * cols, 3.6 + 2.8 * rows), constrained_layout=True)
    grid = fig.add_gridspec(rows + 1, cols)
    curves = fig.add_subplot(grid[0, :])
    for entry in result["instances"]:
        success = _progress(run / entry["name"])[:, 1]
        span = max(1, min(window, success.size // 5))  # short runs get a shorter window
        moving = np.convolve(success, np.ones(span) / span, mode="valid")
        curves.plot(np.arange(moving.size) + span, moving, lw=1, color=COLOURS[entry["class"]])
    for label, colour in COLOURS.items():
        curves.plot([], [], color=colour, label=label)
    curves.set(xlabel="episode", ylabel="success (moving mean)", ylim=(0, 1))
    curves.legend(loc="lower right", fontsize=8)
    for k, entry in enumerate(result["instances"]):
        ax = fig.add_subplot(grid[1 + k // cols, k % cols])
        _, controller = load_controller(entry["policy"])
        mapped = policy_map(controller, entry["signal_scale"])
        image = ax.imshow(mapped.action.T, origin="lower", extent=(-1, 1, -1, 1),
                          cmap="RdBu_r", vmin=-1, vmax=1)
        ax.set(title=f"{entry['name']}: {entry['class']}", xlabel="s_tail / max",
               ylabel="s_head / max")
    fig.colorbar(image, ax=fig.axes[1:], shrink=0.6, label="action / Omega")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def write(reports: list[dict], path: str | Path) -> None:
    """One run's report at the top level, several under ``runs``, with the Markdown table."""
    from trailtrack.core.records import write_json

    data = dict(reports[0]) if len(reports) == 1 else {"runs": reports}
    data["table"] = markdown(reports)
    write_json(path, json.loads(json.dumps(data)))
