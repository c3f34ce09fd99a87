"""Figs. 9 and 10 in the training wake: each cue's success over the robust region (l / L by
V / (Omega L)), read across the body and along it, for both rules, from the maps ``trailtrack
reproduce --only fig9,fig10`` swept into its folder's ``sweeps/`` (not committed: 16 records
of 0.24 MB); the grids, the part the figure needs, are kept in OUT.json.

    python docs/results/experiments/cue_maps.py OUT.json --from REPRODUCE_FOLDER
    python docs/results/experiments/cue_maps.py OUT.json --plot FIGURE.png [--protocol text]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from trailtrack.analysis.findings import CUES
from trailtrack.analysis.sweep import STRATEGIES, grid_of

READINGS = ("transverse", "longitudinal")
TICKS = (0.025, 0.05, 0.1, 0.2, 0.5)
TRIALS = 1000


def extract(folder: Path) -> dict:
    """Every map's success grid (radii x offsets), per protocol, cue, reading and rule."""
    maps, axes = {}, None
    for protocol in ("text", "study"):
        for cue in CUES:
            for reading in READINGS:
                name = "robust" if (cue, reading) == ("speed", "transverse") else \
                    f"map-{cue}-{reading}"
                record = json.loads((folder / "sweeps" /
                                     f"{name}-{protocol}-{TRIALS}.json").read_text())
                p = record["parameters"]
                axes = {"offsets_L": (np.array(p["offsets_lambda"]) * p["wavelength"]).tolist(),
                        "radii": p["radii"]}
                for strategy in STRATEGIES:
                    maps[f"{protocol} {cue} {reading} {strategy}"] = \
                        grid_of(record, strategy).round(4).tolist()
    return {"flow": p["flow"], "trials_per_cell": TRIALS, **axes, "maps": maps}


def plot(record: dict, protocol: str, path: str) -> None:
    """A heatmap per cue (rows) and reading and rule (columns), the 80 % contour drawn and
    the share of cells at 80 % or above written in each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    offsets, radii = np.array(record["offsets_L"]), np.array(record["radii"])
    columns = [(r, s) for r in READINGS for s in STRATEGIES]
    figure, axes = plt.subplots(len(CUES), len(columns), figsize=(13, 11), sharex=True,
                                sharey=True, constrained_layout=True)
    for i, cue in enumerate(CUES):
        for j, (reading, strategy) in enumerate(columns):
            grid = np.array(record["maps"][f"{protocol} {cue} {reading} {strategy}"])
            ax = axes[i, j]
            image = ax.pcolormesh(offsets, radii, grid, vmin=0, vmax=1, cmap="viridis",
                                  shading="nearest")
            if grid.min() < 0.8 <= grid.max():
                ax.contour(offsets, radii, grid, levels=[0.8], colors="white", linewidths=1.2)
            ax.set_yscale("log")
            ax.set_yticks(TICKS, [f"{t:g}" for t in TICKS])
            ax.minorticks_off()
            ax.text(0.03, 0.96, f"{np.mean(grid >= 0.8):.0%} of cells >= 80 %", fontsize=8,
                    transform=ax.transAxes, va="top", bbox={"fc": "white", "alpha": 0.8})
            if i == 0:
                ax.set_title(f"{reading}, {strategy}", fontsize=10)
            if i == len(CUES) - 1:
                ax.set_xlabel("l / L")
            if j == 0:
                ax.set_ylabel(f"{cue}\nV / (Omega L)")
    figure.colorbar(image, ax=axes, label="success rate", shrink=0.6)
    figure.suptitle(f"figs. 9 and 10 in the training wake ({record['flow']}), {protocol} "
                    f"protocol, {record['trials_per_cell']:,} trials per cell; white: 80 %")
    figure.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--from", dest="folder", type=Path,
                        help="the reproduce folder whose sweeps to read into OUT.json")
    parser.add_argument("--plot", help="draw OUT.json's maps to this PNG instead")
    parser.add_argument("--protocol", default="text", choices=("text", "study"))
    args = parser.parse_args()
    if args.plot:
        plot(json.loads(Path(args.out).read_text()), args.protocol, args.plot)
    elif args.folder:
        Path(args.out).write_text(json.dumps(extract(args.folder)))
    else:
        parser.error("give --from REPRODUCE_FOLDER or --plot FIGURE.png")


if __name__ == "__main__":
    main()
