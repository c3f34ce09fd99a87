"""The catalogued wakes beside the published flow, and which setting moves them
(docs/validation.md).

Each variant of a catalogued recipe is generated (with pylbm, or XLB for the ``xlb``
settings), validated (a cylinder's Strouhal
number of the lift, mean drag, lift amplitude, recirculation length and centreline deficit; a
foil's thrust and wake type: :mod:`flows.cfd.validate`) and packed as the shipped copies are
(about 0.13 L, int16) for later evaluations; ``OUT/VARIANT.json`` records the variant's options
and its validation. A recipe's own wake, and its XLB wake, also go into the cache (as
``trailtrack wake generate RECIPE [--solver xlb]`` would put them).

    python docs/results/experiments/wake_validation.py OUT [VARIANT ...]

A variant is ``RECIPE`` (as catalogued) or ``RECIPE:SETTING`` with a setting of
:data:`SETTINGS`. A rerun skips what is done; the variants run one after another.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from trailtrack.flows.catalogue import CATALOGUE, cached_path
from trailtrack.flows.cfd.validate import validate
from trailtrack.flows.gridded import GriddedWake

SETTINGS = {
    "upstream": {"box": (-24.0, 16.0, -8.0, 8.0)},  # the inflow 8 L further upstream
    "sides": {"box": (-24.0, 8.0, -16.0, 16.0)},  # the side walls twice as far: blockage / 2
    "wide": {"box": (-24.0, 16.0, -16.0, 16.0)},  # both
    "fine": {"cells_per_length": 30},
    "mach": {"mach": 0.025},  # half the lattice Mach number
    "coarse": {"cells_per_length": 40},  # the foil at 40 cells per chord instead of 50
    "xlb": {"solver": "xlb"},  # the second solver (flows/cfd/xlb_lattice.py)
    "xlb-fine": {"solver": "xlb", "cells_per_length": 30},
    # the near wake only (12 x 8 L): the foil on both solvers, in an affordable box
    "near": {"box": (-8.0, 4.0, -4.0, 4.0)},
    "xlb-near": {"solver": "xlb", "box": (-8.0, 4.0, -4.0, 4.0)},
}
"""What a variant changes in its recipe."""

STORED = (-24.0, 8.0, -8.0, 8.0)
"""The recipes' stored box, to which every variant's packed copy is cropped."""


def main(out: Path, variants: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for variant in variants:
        target = out / f"{variant.replace(':', '--')}.json"
        if target.exists():
            continue
        recipe, _, setting = variant.partition(":")
        overrides = SETTINGS[setting] if setting else {}
        start = time.perf_counter()
        wake = CATALOGUE[recipe].generate(progress=False, **overrides)
        record = {"variant": variant, "recipe": recipe, "overrides": overrides,
                  "wall_time_s": time.perf_counter() - start,
                  "validation": validate(wake, variant)}
        packed = out / f"{variant.replace(':', '--')}-packed.npz"
        stride = max(1, round(0.13 / float(wake.x[1] - wake.x[0])))
        wake.cropped(STORED, stride=stride).save(packed, precision="int16")
        entry = cached_path(recipe, **overrides)
        if (not setting or "solver" in overrides) and not entry.exists():  # a recipe's wake
            wake.save(entry)
        del wake
        GriddedWake.load(packed)  # the packed copy loads
        partial = target.with_suffix(".json.partial")
        partial.write_text(json.dumps(record, indent=1))
        partial.replace(target)
        q = record["validation"]["quantities"]
        print(variant, f"{record['wall_time_s']:.0f} s",
              *(f"{k} {e['value']:.4g}" if isinstance(e["value"], float) else f"{k} {e['value']}"
                for k, e in q.items()), flush=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
