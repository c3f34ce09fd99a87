"""The MPI program of ``trailtrack wake generate NAME --processes N``.

:func:`flows.catalogue.generate_in_parallel` runs it under MPI's launcher (``mpiexec -n N python
-m trailtrack.flows.mpi_generate NAME FILE OVERRIDES PROGRESS``; the ``[cfd]`` extra brings
MPICH) and loads what its first process wrote. pylbm splits the lattice among the processes and
trades the cells along their edges every step (:mod:`flows.cfd.lattice`); the frames are those
of a serial run up to rounding (tests/flows/test_lbm.py). A process that fails ends the job
(:func:`core.mpi.guarded`).
"""

from __future__ import annotations

import json
import sys

from trailtrack.core.mpi import guarded
from trailtrack.flows.catalogue import CATALOGUE


def main(arguments: list[str]) -> None:
    """One MPI process's part: the simulation, and on the first process the file."""
    name, out, overrides, progress = arguments
    wake = CATALOGUE[name].generate(progress=progress == "1", **json.loads(overrides))
    if wake is not None:
        wake.save(out)


if __name__ == "__main__":
    guarded(main, sys.argv[1:])
