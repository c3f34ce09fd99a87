"""The default wake's convergence in box size, sponge thickness and Mach number (results 11.1).

Each variant of ``cylinder-re200`` (20 cells per diameter) is generated with pylbm, cropped to
the recipe's stored box and packed as the shipped copy (stride 3, int16), so that its evaluation
domain and storage are the shipped wake's; then its Strouhal number, the mean centreline deficit
``1 - |u| / U`` at 2-22 diameters behind the cylinder's axis, and the transverse speed rules
under both protocols (76,500 trials each) are recorded in ``OUT/VARIANT.json``.

    python docs/results/experiments/cylinder_convergence.py OUT [VARIANT ...]

About 30 min of CFD per variant on one core, then a minute per evaluation; a rerun skips what
is done.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from trailtrack.flows.catalogue import CATALOGUE, open_wake
from trailtrack.flows.gridded import GriddedWake

STORED = (-24.0, 8.0, -8.0, 8.0)
"""The recipe's stored box, to which every variant is cropped."""

VARIANTS = {
    # 4 L more upstream and to each side, 8 L more downstream
    "box": {"box": (-32.0, 12.0, -12.0, 12.0)},
    "sponge": {"sponge": (2.0, 6.0, 3.0)},  # twice the absorbing layers
    "mach": {"mach": 0.025},  # half the lattice Mach number
}
CUES = ("speed",)


def wake_metrics(wake: GriddedWake) -> dict:
    """Strouhal number, wavelength, the mean centreline deficit and the rms transverse velocity
    on the centreline at 2, 3, ... 22 diameters behind the axis (the axis is at x = 0.5)."""
    behind = np.arange(2.0, 23.0)
    points = np.column_stack([0.5 - behind, np.zeros_like(behind)])
    velocity = np.array([wake.velocity(points, t).velocity for t in wake.t])
    return {"strouhal": wake.metadata["strouhal"], "wavelength": wake.wavelength,
            "behind_axis": behind.tolist(),
            "mean_deficit": (1.0 + velocity[:, :, 0].mean(axis=0)).tolist(),
            "rms_v": velocity[:, :, 1].std(axis=0).tolist(),
            "periodicity_error_u": wake.metadata["periodicity_error"]["u"],
            "wall_time_s": wake.metadata.get("wall_time_s")}


def main(out: Path, names: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        packed = out / f"{name}-packed.npz"
        if not packed.exists():
            full = out / f"{name}-full.npz"
            CATALOGUE["cylinder-re200"].generate(**VARIANTS[name]).save(full)
            GriddedWake.load(full).cropped(STORED, stride=3).save(packed, precision="int16")
        record = {"variant": name, "options": VARIANTS[name],
                  **wake_metrics(open_wake(str(packed)))}
        for protocol in ("text", "study"):
            for cue in CUES:
                for strategy in ("excitatory", "inhibitory"):
                    target = out / f"{name}-{protocol}-{cue}-{strategy}.json"
                    if not target.exists():
                        subprocess.run(["trailtrack", "evaluate", "--field", str(packed),
                                        "--protocol", protocol, "--sensor", cue, "--strategy",
                                        strategy, "--no-progress", "--json", str(target)],
                                       check=True, capture_output=True)
                    rate = json.loads(target.read_text())["success_rate"]
                    record[f"{protocol}-{cue}-{strategy}"] = rate
                    print(name, protocol, cue, strategy, f"{100 * rate:.1f} %", flush=True)
        (out / f"{name}.json").write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:] or list(VARIANTS))
