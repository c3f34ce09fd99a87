"""Kernels bound to a field: one copy per field, compiled once and loaded from disk after."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba as nb
import numpy as np
import pytest

from trailtrack.core.compiled import bound_module

LOAD_TWICE = """
import json, numpy as np
from trailtrack.flows import TravelingWave
from trailtrack.flows.base import point_samplers
wave = TravelingWave()
k = wave.kernel
sample_points, _ = point_samplers(k.sample, k.velocity, False)
value, gradient = sample_points(k.params, k.data, np.linspace(-2, 0, 5), np.zeros(5),
                                np.zeros(5), 0)
print(json.dumps({"value": value.tolist(), "hits": sum(sample_points.stats.cache_hits.values()),
                  "misses": sum(sample_points.stats.cache_misses.values())}))
"""


def test_a_bound_kernel_compiles_in_the_first_process_and_loads_from_disk_in_the_next(tmp_path):
    env = {**os.environ, "TRAILTRACK_CACHE": str(tmp_path)}
    runs = [json.loads(subprocess.run([sys.executable, "-c", LOAD_TWICE], env=env, check=True,
                                      capture_output=True, text=True).stdout)
            for _ in range(2)]
    assert (runs[0]["hits"], runs[0]["misses"]) == (0, 1)  # compiled, and written
    assert (runs[1]["hits"], runs[1]["misses"]) == (1, 0)  # read back
    assert runs[0]["value"] == runs[1]["value"]
    assert len(list((tmp_path / "kernels").glob("*.py"))) == 1


def test_each_field_gets_its_own_copy_and_its_own_physics():
    """numba names its cache after the kernel's file: two fields must never share one."""
    from trailtrack.flows import TravelingWave, UniformFlow

    x, y, t = np.linspace(-2.0, 0.0, 7), np.full(7, 0.3), np.full(7, 0.1)
    for field in (TravelingWave(), UniformFlow(free_stream=0.7)):
        k = field.kernel
        kernels = bound_module("trailtrack.flows.point_kernels", sample=k.sample,
                               velocity=k.velocity)
        value, gradient = kernels.sample_points_serial(k.params, k.data, x, y, t, 0)
        expected = [k.sample.py_func(k.params, k.data, *point, 0)
                    for point in zip(x, y, t, strict=True)]
        assert np.array_equal(np.column_stack([value, gradient]), np.array(expected))
    wave, uniform = (TravelingWave().kernel, UniformFlow().kernel)
    first = bound_module("trailtrack.flows.point_kernels", sample=wave.sample,
                         velocity=wave.velocity)
    second = bound_module("trailtrack.flows.point_kernels", sample=uniform.sample,
                          velocity=uniform.velocity)
    assert first is not second and first.__file__ != second.__file__


def test_a_field_function_that_is_not_module_level_is_refused():
    def make():
        @nb.njit
        def sample(params, data, x, y, t, q):
            return 0.0, 0.0, 0.0

        return sample

    with pytest.raises(ValueError, match="is not a module-level function"):
        bound_module("trailtrack.flows.point_kernels", sample=make(),
                     velocity=make())


def test_no_two_compiled_functions_of_a_module_share_a_name():
    """numba names compiled code by its qualified name and a count kept per process: two
    functions of one name in a module (closures made by one factory), each cached by another
    process, can share a symbol, and a process loading both runs one in place of the other (a
    trained policy ran as the rule whose kernel loaded first)."""
    import importlib
    import pkgutil

    from numba.core.dispatcher import Dispatcher

    from trailtrack.core.compiled import _PACKAGES

    names = {}
    for package in _PACKAGES:
        root = importlib.import_module(package)
        for info in pkgutil.walk_packages(root.__path__, f"{package}."):
            module = importlib.import_module(info.name)
            for value in vars(module).values():
                if isinstance(value, Dispatcher) and value.py_func.__module__ == info.name:
                    names.setdefault((info.name, value.py_func.__qualname__), set()).add(
                        id(value))
    assert len(names) > 50  # the kernels were found
    shared = sorted(f"{module}.{name}" for (module, name), ids in names.items() if len(ids) > 1)
    assert not shared, shared
