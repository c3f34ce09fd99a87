"""One namespace: every importable name lives under ``trailtrack``, so a user's own folders
named like the project's layers cannot shadow it."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata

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
