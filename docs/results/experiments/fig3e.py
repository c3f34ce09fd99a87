"""Fig. 3e in the training wake: the speed rules' success against the decision step and the
threshold s_min, from the cells ``trailtrack reproduce --only fig3e`` measured.

    python docs/results/experiments/fig3e.py REPRODUCE_FOLDER FIGURE.png
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(folder: Path, out: Path) -> None:
    figure, (by_dt, by_threshold) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for k, strategy in enumerate(("excitatory", "inhibitory")):
        for protocol, style in (("text", "-"), ("study", "--")):
            for varied, axes in (("dt", by_dt), ("threshold", by_threshold)):
                cell = json.loads((folder / "cells" / "full" /
                                   f"fig3e-{varied}-{strategy}-{protocol}.json").read_text())
                measured = cell.get("measured", cell)
                base = 0.05 if varied == "dt" else 0.0
                points = sorted([(base, measured["base"])] +
                                [(float(x), r) for x, r in measured["rates"].items()])
                x = [p[0] * (1 if varied == "dt" else 100) for p in points]
                axes.plot(x, [p[1] for p in points], style, marker="o", color=f"C{k}",
                          label=f"{strategy}, {protocol} protocol")
    by_dt.set_xlabel("decision step dt (T)")
    by_threshold.set_xlabel("threshold s_min (% of the speed's largest gradient)")
    by_threshold.set_xscale("symlog", linthresh=0.1)
    by_dt.set_ylabel("success (76,500 trials)")
    by_dt.axhline(0.8, color="0.5", linewidth=0.7)
    by_threshold.axhline(0.8, color="0.5", linewidth=0.7)
    by_dt.legend(fontsize=8)
    figure.suptitle("fig. 3e in the training wake: transverse speed at l = -0.25 lambda, "
                    "Omega 3", fontsize=10)
    figure.tight_layout()
    figure.savefig(out, dpi=130)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
