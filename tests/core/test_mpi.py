"""An MPI job ends as a whole: a process that raises aborts the others (which would wait at
their next exchange for ever), a job past its time limit is stopped with every process it
started, and each says what happened in one line."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from trailtrack.core import mpi
from trailtrack.core.validation import ParameterError

pytest.importorskip("mpi4py")

PROGRAM = """
import os, sys, time
from trailtrack.core.mpi import guarded

def main(arguments):
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    with open(os.path.join(arguments[0], f"pid-{comm.rank}"), "w") as file:
        file.write(str(os.getpid()))
    if arguments[1] == "raise" and comm.rank == 1:
        time.sleep(0.5)
        raise ValueError("raised on purpose")
    if arguments[1] == "hang":
        time.sleep(3600)
    comm.barrier()  # the other process never comes: without the abort, this waits for ever
    comm.barrier()

guarded(main, sys.argv[1:])
"""


def _job(tmp_path, mode: str, time_limit_s: float) -> float:
    script = tmp_path / "program.py"
    script.write_text(PROGRAM)
    start = time.perf_counter()
    try:
        mpi.run([str(script), str(tmp_path), mode], 2, time_limit_s, "the test job")
    finally:
        elapsed = time.perf_counter() - start
    return elapsed


def _alive(tmp_path) -> list[int]:
    """The job's processes still running (an ended one may wait a moment as a zombie for
    init to reap it)."""
    alive = []
    for rank in (0, 1):
        pid = int((tmp_path / f"pid-{rank}").read_text())
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except FileNotFoundError:
            continue
        if state not in ("Z", "X"):
            alive.append(pid)
    return alive


def _assert_ended(tmp_path) -> None:
    """Every process of the job ends within seconds (a loaded machine reaps them late)."""
    deadline = time.monotonic() + 20
    while _alive(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _alive(tmp_path) == []


def test_a_process_that_raises_ends_the_whole_job_in_seconds_with_its_error_in_one_line(
        tmp_path):
    start = time.perf_counter()
    with pytest.raises(mpi.JobFailed) as failed:
        _job(tmp_path, "raise", time_limit_s=300)
    assert time.perf_counter() - start < 60  # MPI's start-up and the abort; not the limit
    message = str(failed.value)
    assert "\n" not in message
    assert message == ("the test job failed on 2 processes: process 1 of 2: ValueError: raised "
                       "on purpose")
    _assert_ended(tmp_path)


def test_a_job_past_its_time_limit_is_stopped_with_every_process(tmp_path):
    start = time.perf_counter()
    with pytest.raises(mpi.JobFailed, match=r"^the test job ran past its time limit of 5 s on 2 "
                                            r"processes and was stopped$"):
        _job(tmp_path, "hang", time_limit_s=5)
    assert time.perf_counter() - start < 30
    _assert_ended(tmp_path)


def test_a_job_that_succeeds_returns_quietly(tmp_path):
    _job(tmp_path, "pass", time_limit_s=300)
    _assert_ended(tmp_path)


def test_processes_without_an_mpi_launcher_are_refused_in_one_line(monkeypatch, tmp_path):
    monkeypatch.setattr(sys, "executable", str(tmp_path / "python"))
    monkeypatch.setattr(mpi.shutil, "which", lambda name: None)
    with pytest.raises(ParameterError, match=r"--processes needs MPI's mpiexec.*pip install"):
        mpi.run(["-c", "pass"], 2, 60, "a job")


@pytest.mark.parametrize("processes", [0, 1.5, -2])
def test_a_process_count_that_is_no_whole_number_above_zero_is_refused(processes):
    with pytest.raises(ParameterError, match=r"processes must be a whole number >= 1"):
        mpi.run(["-c", "pass"], processes, 60, "a job")
