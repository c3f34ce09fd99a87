"""Programs on several MPI processes: the launcher's side (:func:`run`) and the program's
(:func:`guarded`).

A process of an MPI job that raises must end the whole job: the others would otherwise wait at
their next exchange, spinning, for ever. :func:`guarded` runs a program's ``main`` so that the
first process to fail writes its error where the launcher looks (``TRAILTRACK_MPI_ERROR``) and
aborts the job (``MPI_Abort``, which MPICH's launcher turns into the end of every process);
:func:`run` starts the job under a time limit, ends the whole process group when the limit
passes, and raises :class:`JobFailed` with the first error in one line.

MPICH waits for messages by polling, and on a machine with fewer free cores than processes a
waiting process takes the core a working one needs. :data:`YIELDING` makes a waiting process
give its core up early (docs/notes/cfd.md, "Under load"); :func:`free_cores` says how many
cores are idle, so a launcher can warn before it starts.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from trailtrack.core.validation import ParameterError

__all__ = ["ERROR_ENV", "YIELDING", "JobFailed", "free_cores", "guarded", "launcher", "run"]

ERROR_ENV = "TRAILTRACK_MPI_ERROR"
"""The file the first failing process writes its error to (set by :func:`run`)."""

YIELDING = {"MPIR_CVAR_CH4_PROGRESS_THROTTLE": "1",
            "MPIR_CVAR_CH4_PROGRESS_THROTTLE_NO_PROGRESS_COUNT": "64"}
"""MPICH's settings for a waiting process: sleep after a few polls that find nothing (MPICH
otherwise spins, and under load the spinning takes a working process's core)."""


class JobFailed(RuntimeError):
    """An MPI job failed or ran past its time limit; the message is one line."""


def launcher() -> str:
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


def free_cores(window_s: float = 0.5) -> float:
    """About how many of the cores this process may use are idle now: the machine's idle share
    over ``window_s`` (``/proc/stat``) times its cores, at most those this process may use;
    elsewhere, those cores less the last minute's load."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    usable = float(usable or 1)
    try:
        first = _cpu_times()
        time.sleep(window_s)
        second = _cpu_times()
    except (OSError, ValueError, IndexError):
        try:
            return max(0.0, usable - os.getloadavg()[0])
        except OSError:  # pragma: no cover - no load average on this system
            return usable
    spent = [b - a for a, b in zip(first, second, strict=True)]
    idle = (spent[3] + spent[4]) / max(sum(spent), 1)  # idle and iowait
    return min(usable, idle * (os.cpu_count() or 1))


def _cpu_times() -> list[int]:
    """The machine's CPU time so far, by kind (``/proc/stat``'s first line)."""
    with open("/proc/stat") as stat:
        return [int(v) for v in stat.readline().split()[1:9]]


def run(program: Sequence[str], processes: int, time_limit_s: float, what: str) -> None:
    """Run ``python *program`` (``-m module args...`` or ``script args...``) on ``processes``
    MPI processes; its output goes to this process's. Raises :class:`JobFailed` naming ``what``
    if a process failed (with the first process's error) or the job ran longer than
    ``time_limit_s`` (every process is then ended)."""
    if int(processes) != processes or processes < 1:
        raise ParameterError(f"processes must be a whole number >= 1 (got {processes})")
    command = [launcher(), "-n", str(int(processes)), sys.executable, *program]
    with tempfile.TemporaryDirectory(prefix="trailtrack-mpi-") as folder:
        error = Path(folder) / "error.txt"
        env = {**YIELDING, **os.environ, ERROR_ENV: str(error)}
        job = subprocess.Popen(command, env=env, start_new_session=True)
        try:
            with _stopped_by_signals():
                status = job.wait(timeout=time_limit_s)
        except subprocess.TimeoutExpired:
            _end(job)
            raise JobFailed(f"{what} ran past its time limit of {time_limit_s:.0f} s on "
                            f"{processes} processes and was stopped") from None
        except BaseException:  # Ctrl-C, SIGTERM: end the processes, not only the launcher
            _end(job)
            raise
        if error.exists():
            raise JobFailed(f"{what} failed on {processes} processes: {error.read_text()}")
        if status != 0:
            raise JobFailed(f"{what} failed on {processes} processes (exit status {status}); "
                            "its messages are above")


@contextmanager
def _stopped_by_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise ``SystemExit`` here meanwhile (they would end this process at
    once, leaving the job's processes, in a session of their own, running)."""
    def stop(number, frame):
        raise SystemExit(128 + number)

    handled = (signal.SIGTERM, signal.SIGHUP)
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach the main thread only
        return
    before = {number: signal.signal(number, stop) for number in handled}
    try:
        yield
    finally:
        for number, handler in before.items():
            signal.signal(number, handler)


def _end(job: subprocess.Popen) -> None:
    """End the launcher and every process it started (they share its session)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(job.pid, sig)
        except ProcessLookupError:
            return
        try:
            job.wait(timeout=5)
            return
        except subprocess.TimeoutExpired:
            continue


def guarded(main: Callable[[list[str]], None], arguments: list[str]) -> None:
    """Run one MPI process's ``main(arguments)``; if it raises, record the error in one line
    for :func:`run` (the first process to fail wins) and abort the whole job."""
    try:
        main(arguments)
    except BaseException as failure:
        from mpi4py import MPI

        rank, size = MPI.COMM_WORLD.rank, MPI.COMM_WORLD.size
        line = traceback.format_exception_only(type(failure), failure)[-1].strip()
        message = f"process {rank} of {size}: {line}"
        path = os.environ.get(ERROR_ENV)
        if path:
            try:
                descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                pass  # another process failed first
            else:
                with os.fdopen(descriptor, "w") as file:
                    file.write(message)
        else:
            print(message, file=sys.stderr, flush=True)
        MPI.COMM_WORLD.Abort(1)
