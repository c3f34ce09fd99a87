"""One namespace: every importable name lives under ``trailtrack``, so a user's own folders
named like the project's layers cannot shadow it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

LAYERS = ("models", "tasks", "train", "flows", "swimmer", "analysis", "dynamics", "core", "cli")


@pytest.fixture
def decoys(tmp_path):
    """A working folder holding packages named like the layers, each raising on import."""
    for name in LAYERS:
        package = tmp_path / name
        package.mkdir()
        (package / "__init__.py").write_text(f"raise ImportError('decoy {name} imported')\n")
    return tmp_path


def _run(cwd, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_the_suite_loads_beside_decoy_packages(decoys):
    script = ("from trailtrack.tasks import load\n"
              "env = load('unicycle', 'traveling_wave')\n"
              "print(env.reset().observation['sensors'].shape)")
    result = _run(decoys, "-c", script)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(2,)"


def test_the_main_job_runs_beside_decoy_packages(decoys):
    result = _run(decoys, "-m", "trailtrack.cli", "evaluate", "--trials", "300", "--no-progress")
    assert result.returncode == 0, result.stderr
    assert "success" in result.stdout


def test_the_distribution_installs_one_top_level_name():
    distribution = metadata.distribution("trailtrack")
    top_level = (distribution.read_text("top_level.txt") or "").split()
    assert top_level in ([], ["trailtrack"]), top_level  # editable installs may omit the file
    for name in LAYERS[:7]:
        result = _run("/", "-c", f"import importlib.util as u; print(u.find_spec({name!r}))")
        assert result.stdout.strip() == "None", (name, result.stdout)


def test_a_wheel_installs_the_namespace_with_its_data(tmp_path, decoys):
    """Built and installed as a user gets it (not the editable mapping): one top-level package,
    and the MJCF models, the shipped wake and the design map inside it."""
    pytest.importorskip("setuptools")
    source = tmp_path / "source"  # a clean copy: no build/ output of earlier builds slips in
    shutil.copytree(Path(__file__).resolve().parents[1], source, ignore=shutil.ignore_patterns(
        ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".ruff_cache"))
    target = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                            "--no-build-isolation", "--target", str(target), str(source)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    packages = [p.name for p in target.iterdir() if p.name != "bin"  # the console script
                and not p.name.endswith(".dist-info")]
    assert packages == ["trailtrack"]
    script = ("from trailtrack.flows.catalogue import open_wake\n"
              "from trailtrack.models import read_model\n"
              "from trailtrack.analysis.design import load_sweep\n"
              "import trailtrack.flows as flows\n"
              "print(open_wake('default').period > 0, len(read_model('unicycle.xml')) > 0,"
              f" bool(load_sweep()), flows.__file__.startswith({str(target)!r}))")
    result = subprocess.run([sys.executable, "-c", script], cwd=decoys, capture_output=True,
                            text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(target),
                                                         "PYTHONNOUSERSITE": "1"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["True", "True", "True", "True"]
