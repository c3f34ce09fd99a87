"""Compiled kernels bound to a field's functions and cached on disk, so that a process loads
them instead of compiling them.

numba inlines a field's ``sample`` into the loops that call it only when the loop finds it as a
global or a closure variable, and it caches no closure on disk: kernels made around a field's
functions in a closure compile afresh in every process (seconds each). Here a kernel module is
written once as ordinary code, a *template* whose field functions are imported under fixed
names (``sample``, ``velocity``) from a real field, and :func:`bound_module` writes a copy of
its source per field, importing that field's functions under those names instead, to the
cache folder, and imports it: its ``cache=True`` kernels then compile once per machine and
field kind and load in milliseconds after.

numba keys its cache by the kernel's own file, not by what it inlines, so a copy's name carries
a hash of every module the kernels can reach (the whole of trailtrack's source) and of numba's
and Python's versions: any change makes new copies rather than loading stale machine code.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from trailtrack.core.records import atomic_path

CACHE_ENV = "TRAILTRACK_CACHE"
"""The environment variable naming trailtrack's cache folder (wakes, kernels)."""

_PACKAGES = ("trailtrack.core", "trailtrack.flows", "trailtrack.swimmer", "trailtrack.dynamics")
"""The packages whose code compiled kernels can reach."""


def cache_root() -> Path:
    """``$TRAILTRACK_CACHE``, or the user's cache folder for trailtrack."""
    folder = os.environ.get(CACHE_ENV)
    if folder:
        return Path(folder)
    import platformdirs

    return platformdirs.user_cache_path("trailtrack")


@functools.cache
def source_hash() -> str:
    """A hash of the source of every package kernels can reach, numba's version and
    Python's."""
    import numba

    digest = hashlib.sha256(f"{numba.__version__} {sys.version}".encode())
    for package in _PACKAGES:
        folder = Path(importlib.util.find_spec(package).origin).parent
        for path in sorted(folder.rglob("*.py")):
            digest.update(str(path.relative_to(folder)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _binding(name: str, function: Callable) -> str:
    """The import line that gives the compiled ``function`` the name ``name``."""
    python = getattr(function, "py_func", function)
    module, qualname = python.__module__, python.__qualname__
    if "." in qualname or getattr(sys.modules.get(module), qualname, None) is not function:
        raise ValueError(f"{module}.{qualname} is not a module-level function")
    return f"from {module} import {qualname} as {name}"


@functools.cache
def bound_module(template: str, **bindings: Callable) -> ModuleType:
    """The module ``template`` (a dotted name) with each import of a name in ``bindings``
    (``from M import F as NAME``, one line each) replaced by an import of that binding, written
    to the cache folder and imported (once per process). A binding that is not a module-level
    function is a ``ValueError``: its kernels cannot be cached."""
    spec = importlib.util.find_spec(template)
    source = Path(spec.origin).read_text()
    lines = {name: _binding(name, function) for name, function in bindings.items()}
    for name, line in lines.items():
        pattern = re.compile(rf"^from \S+ import \S+ as {name}$", re.MULTILINE)
        if len(pattern.findall(source)) != 1:
            raise ValueError(f"template {template} must import {name} once, on its own line")
        source = pattern.sub(line, source)
    key = hashlib.sha256(source.encode()).hexdigest()[:16]
    name = f"trailtrack_kernels_{template.replace('.', '_')}_{key}_{source_hash()}"
    if name in sys.modules:
        return sys.modules[name]
    text = f"# written by trailtrack from {template}: do not edit\n{source}"
    path = cache_root() / "kernels" / f"{name}.py"
    try:
        _write_once(path, text)
    except OSError:  # a cache folder it may not write to: this user's temporary folder
        import tempfile

        path = Path(tempfile.gettempdir()) / f"trailtrack-kernels-{os.getuid()}" / path.name
        _write_once(path, text)
    module_spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _write_once(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` unless it holds it already (atomically: processes that
    start together write the same text)."""
    if not (path.exists() and path.read_text() == text):
        with atomic_path(path, suffix=".py") as tmp:
            tmp.write_text(text)
