"""Wakes generated on several processes: ``trailtrack wake generate NAME --processes N``.

:func:`generate_in_parallel` runs this module under MPI's launcher (``mpiexec -n N python -m
trailtrack.flows.mpi_generate NAME FILE OVERRIDES PROGRESS``; the ``[cfd]`` extra brings MPICH),
waits for it, and loads what its first process wrote. pylbm splits the lattice among the
processes and trades the cells along their edges every step (:mod:`flows.cfd.lattice`); the
frames are those of a serial run up to rounding (tests/flows/test_lbm.py).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from trailtrack.core.validation import ParameterError
from trailtrack.flows.gridded import GriddedWake


def mpi_launcher() -> str:
    """MPI's ``mpiexec`` beside this Python (where pip puts MPICH's), else on the PATH."""
    for name in ("mpiexec", "mpirun"):
        beside = Path(sys.executable).with_name(name)
        if beside.exists():
            return str(beside)
        found = shutil.which(name)
        if found:
            return found
    raise ParameterError("--processes needs MPI's mpiexec, which is not installed: pip install "
                         "'trailtrack[cfd]' (it brings MPICH)")


def generate_in_parallel(name: str, processes: int, progress: bool,
                         overrides: dict[str, Any]) -> GriddedWake:
    """The catalogued wake ``name`` (with ``overrides``) simulated on ``processes`` MPI
    processes; their output (the first one's progress) goes to this process's."""
    if int(processes) != processes or processes < 1:
        raise ParameterError(f"processes must be a whole number >= 1 (got {processes})")
    launcher = mpi_launcher()
    with tempfile.TemporaryDirectory(prefix="trailtrack-mpi-") as folder:
        out = Path(folder) / f"{name}.npz"
        command = [launcher, "-n", str(int(processes)), sys.executable, "-m", __name__, name,
                   str(out), json.dumps(overrides), "1" if progress else "0"]
        status = subprocess.run(command, check=False).returncode
        if status != 0 or not out.exists():
            raise RuntimeError(f"the {processes}-process run of {name} failed (exit status "
                               f"{status}); its messages are above")
        return GriddedWake.load(out)


def main(arguments: list[str]) -> None:
    """One MPI process's part: the simulation, and on the first process the file."""
    from trailtrack.flows.catalogue import CATALOGUE

    name, out, overrides, progress = arguments
    wake = CATALOGUE[name].generate(progress=progress == "1", **json.loads(overrides))
    if wake is not None:
        wake.save(out)


if __name__ == "__main__":
    main(sys.argv[1:])
