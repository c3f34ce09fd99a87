"""Where parallel work runs: worker processes on this machine, or tasks on a Ray cluster.

Studies (``analysis/cells.py``) and multi-instance training (``train/ppo.py``) hand their work to
a pool with one interface, ``submit(function, *args)`` returning a
:class:`concurrent.futures.Future`, from :func:`worker_pool`: spawned processes of this machine
(the default), or Ray tasks when given a Ray address (``local`` starts a cluster on this machine,
``auto`` joins the one the environment names, anything else is a cluster's address for
:func:`ray.init`). The work is the same module-level function either way, and its results come
back to the caller, which writes them: a task whose worker dies runs again (Ray retries it), and
a caller that is itself restarted resumes from what it wrote. Ray is imported only when asked
for (the ``[ray]`` extra).
"""

from __future__ import annotations

import importlib.util
import os
import socket
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context
from typing import Any, Protocol

from trailtrack.core.validation import ParameterError

RAY_EXTRA = "pip install 'trailtrack[ray]'"
LOCAL, AUTO = "local", "auto"
"""The Ray addresses with a meaning of their own: start a cluster here, or join the one that
``RAY_ADDRESS`` (or a running ``ray start``) names."""
TASK_RETRIES = 3
"""Times Ray runs a task again whose worker died (not one whose function raised)."""
CONNECT_TIMEOUT = 5.0
"""Seconds a cluster's head has to accept a connection before its address is refused."""
FORWARDED = ("TRAILTRACK_CACHE", "MUJOCO_GL")
"""Environment variables the caller's Ray workers get from it where it sets them: the cache
folder (wakes, compiled kernels; on a cluster, one every node sees) and MuJoCo's renderer."""


class Pool(Protocol):
    """Runs module-level functions elsewhere."""

    def submit(self, function: Callable[..., Any], /, *args: Any) -> Future: ...


def check_ray(ray: str | None, workers: int | None = None) -> None:
    """Refuse, in one line and before any work, a Ray address that cannot be used: an empty
    one, Ray not installed, ``workers`` beside a cluster's address (a cluster's own CPUs
    decide how many tasks run at once; ``workers`` sizes a ``local`` one), or a cluster's
    address where nothing answers."""
    if ray is None:
        return
    if not ray.strip():
        raise ParameterError("--ray needs an address: local (a cluster on this machine), auto "
                             "(the one RAY_ADDRESS names) or the cluster's host:port")
    if importlib.util.find_spec("ray") is None:
        raise ParameterError(f"--ray {ray} needs Ray, which is not installed: {RAY_EXTRA}")
    if workers is not None and ray != LOCAL:
        raise ParameterError(f"--workers sizes a local cluster; the cluster at {ray} runs as "
                             "many tasks as it has CPUs: leave out --workers")
    if ray not in (LOCAL, AUTO):
        _check_answers(ray)


def _check_answers(address: str) -> None:
    """Refuse a cluster's address (``host:port`` or ``ray://host:port``) that is no address, or
    where nothing listens: in seconds, where Ray would wait a minute to say so."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    host = host.strip("[]")  # an IPv6 address in brackets
    if not host or not port.isdigit():
        raise ParameterError(f"--ray {address}: expected local, auto, or a cluster head's "
                             "host:port (ray://host:port for Ray Client)")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as error:
        reason = error.strerror or str(error) or type(error).__name__
        raise ParameterError(f"--ray {address}: no Ray head answers there ({reason}); start "
                             "one (ray start --head) or check the address") from None


@contextmanager
def worker_pool(workers: int | None, ray: str | None = None,
                tasks: int | None = None) -> Iterator[Pool]:
    """A pool of ``workers`` spawned processes (None: one per core; no more than the ``tasks``
    calls it will be given), or (``ray`` an address, see :func:`check_ray`) one that runs each
    call as a Ray task of one CPU (``workers``: the CPUs of a ``local`` cluster, None: all);
    work not begun is cancelled on leaving."""
    check_ray(ray, workers)
    if ray is None:
        processes = workers or os.cpu_count() or 1
        if tasks is not None:
            processes = max(1, min(processes, tasks))
        pool = ProcessPoolExecutor(processes, mp_context=get_context("spawn"))
        try:
            yield pool
        finally:
            pool.shutdown(cancel_futures=True)
        return
    pool = _RayPool(ray, workers)
    try:
        yield pool
    finally:
        pool.close()


def parallel_slots(pool: Pool) -> int:
    """How many calls ``pool`` (of :func:`worker_pool`) runs at once: its processes, or the
    Ray cluster's CPUs."""
    if isinstance(pool, _RayPool):
        return pool.cpus
    return pool._max_workers  # the executor keeps no public count


class _RayPool:
    """Calls as Ray tasks of one CPU, each retried if its worker dies."""

    def __init__(self, address: str, workers: int | None) -> None:
        import ray

        self._ray, self._tasks, self._submitted = ray, {}, []
        self._owned = not ray.is_initialized()
        if self._owned:
            where = {"address": LOCAL, "num_cpus": workers} if address == LOCAL else {
                "address": address}
            variables = {name: os.environ[name] for name in FORWARDED if name in os.environ}
            try:
                ray.init(**where, runtime_env={"env_vars": variables} if variables else None,
                         include_dashboard=False, log_to_driver=False, logging_level="warning")
            except Exception as error:  # Ray raises many kinds: say it in one line
                reason = (str(error).strip().splitlines() or [type(error).__name__])[0]
                raise ParameterError(f"could not start or join the Ray cluster at {address}: "
                                     f"{reason}") from None

    @property
    def cpus(self) -> int:
        """The cluster's CPUs."""
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def submit(self, function: Callable[..., Any], /, *args: Any) -> Future:
        task = self._tasks.get(function)
        if task is None:
            task = self._tasks[function] = self._ray.remote(
                num_cpus=1, max_retries=TASK_RETRIES)(function)
        reference = task.remote(*args)
        self._submitted.append(reference)
        return reference.future()

    def close(self) -> None:
        """Cancel what has not finished; shut down the cluster if this pool started it."""
        if self._submitted:
            _, waiting = self._ray.wait(self._submitted, num_returns=len(self._submitted),
                                        timeout=0)
            for reference in waiting:
                self._ray.cancel(reference, force=True)
        if self._owned:
            self._ray.shutdown()
