"""The evaluator's rollout on an NVIDIA GPU: one GPU thread per trial, running the CPU's own
per-trial code.

The kernel calls :func:`dynamics.rollout_kernels.run_trial` of the field's bound kernel module,
the function the CPU's per-trial kernel runs (and its lane kernel matches, trial for trial);
numba-cuda compiles it and everything it calls (sampling, sensing, the rule, the exact-arc
step) for the GPU from the same Python source, so the two backends cannot drift apart. The
field's arrays (a gridded wake's frames) are copied to device memory once per field and kept
there.

Every array goes to the kernel inside a tuple: numba's CUDA simulator, which runs kernels as
Python for the tests, hands top-level arrays to the kernel as its own wrappers, which compiled
functions cannot take, but passes tuples through as they are.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable

import numpy as np

from trailtrack.core.validation import ParameterError, choice
from trailtrack.flows.base import Field

DEVICES = ("cpu", "cuda")
"""Where the compiled rollout runs: the CPU's cores, or an NVIDIA GPU through numba-cuda."""
PRECISIONS = ("float64", "float32")
"""How a field's arrays are held in device memory (every computation is float64)."""
THREADS_PER_BLOCK = 128
"""GPU threads per block: one trial each."""

_resident: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Each field's kernel arrays in device memory, per precision."""


def check_device(device: str) -> str:
    """``device``, refused unless it is one of :data:`DEVICES` and, for ``cuda``, numba-cuda
    is installed and finds a GPU (or runs its simulator)."""
    choice("device", device, DEVICES)
    if device == "cuda":
        cuda = _cuda()
        if not (_simulated() or cuda.is_available()):
            raise ParameterError("device cuda found no usable NVIDIA GPU "
                                 "(numba.cuda.is_available() is false); run where one is, or "
                                 "use device cpu")
    return device


def _cuda():
    try:
        from numba import cuda
    except ImportError as error:  # pragma: no cover - numba without its CUDA target
        raise ParameterError("device cuda needs numba-cuda: pip install 'trailtrack[cuda]'"
                             ) from error
    return cuda


def _simulated() -> bool:
    """Whether numba runs CUDA kernels in its simulator (``NUMBA_ENABLE_CUDASIM=1``)."""
    from numba import config

    return bool(config.ENABLE_CUDASIM)


def _on_device(cuda, array: np.ndarray):
    # The simulator runs the kernel's Python, so its arrays stay numpy arrays there.
    return array if _simulated() else cuda.to_device(array)


def _field_arrays(cuda, field: Field, precision: str) -> tuple:
    """The field kernel's ``(params, data)`` in device memory, copied once per precision."""
    kernel = field.kernel
    held = _resident.setdefault(field, {})
    if precision not in held:
        narrow = precision == "float32"
        data = tuple(_on_device(cuda, np.ascontiguousarray(
            a, dtype=np.float32 if narrow and a.dtype.kind == "f" else a.dtype))
            for a in kernel.data)
        held[precision] = (_on_device(cuda, kernel.params), data)
    return held[precision]


def rollout_cuda(run_trial: Callable, field: Field, has_velocity: bool, start: tuple,
                 sensors: tuple, rule: tuple, speed: float, omega: float, dt: float,
                 max_steps: int, geometry: tuple, seed: int,
                 precision: str = "float64") -> tuple:
    """What the CPU rollout returns, computed on the GPU: the same per-trial columns
    (``precision`` one of :data:`PRECISIONS`, as :func:`dynamics.evaluation.evaluate` checks)."""
    from trailtrack.dynamics.cuda_kernel import rollout_kernel

    cuda = _cuda()
    n, channels = start[0].size, sensors[0].size
    depth = int(sensors[5].max()) + 1
    empty = np.empty if _simulated() else cuda.device_array
    out = (empty(n, np.int8), empty(n, np.int64), *(empty(n, np.float64) for _ in range(5)))
    scratch = (empty((n, depth, channels), np.float64), empty((n, channels), np.float64))
    device_start = tuple(_on_device(cuda, np.ascontiguousarray(a)) for a in start)
    device_sensors = tuple(_on_device(cuda, a) for a in sensors)
    device_rule = (rule[0], _on_device(cuda, rule[1]))
    blocks = math.ceil(n / THREADS_PER_BLOCK)
    rollout_kernel(run_trial)[blocks, THREADS_PER_BLOCK](
        has_velocity, _field_arrays(cuda, field, precision), device_start, device_sensors,
        device_rule, speed, omega, dt, max_steps, geometry, seed, scratch, out)
    if _simulated():
        return out
    cuda.synchronize()
    return tuple(column.copy_to_host() for column in out)
