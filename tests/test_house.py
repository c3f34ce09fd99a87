"""The house rules that keep the code easy to change: small modules, short functions (compiled
kernels aside), and no code citing a document outside the repository."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("trailtrack", "flows", "models", "swimmer", "dynamics", "tasks", "train", "analysis")
SOURCES = sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def _compiled(node: ast.FunctionDef) -> bool:
    return any("njit" in ast.unparse(d) or "numba" in ast.unparse(d)
               for d in node.decorator_list)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_stay_under_600_lines_and_functions_under_100(path):
    text = path.read_text()
    assert text.count("\n") <= 600, f"{path.name}: {text.count(chr(10))} lines; split it"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and not _compiled(node):
            length = node.end_lineno - node.lineno + 1
            assert length <= 100, f"{node.name} is {length} lines; split it"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_code_cites_the_projects_own_science_document(path):
    assert "SPEC" not in path.read_text(), "cite docs/science.md sections, not the SPEC"


def test_the_lock_pins_every_requirement_within_the_range_the_project_allows():
    """``.ci/run`` installs ``.ci/constraints.txt``: a requirement it lacks would be installed at
    whatever version is newest that day, and a pin outside the declared range would fail."""
    tomllib = pytest.importorskip("tomllib")
    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = [Requirement(r) for r in project["dependencies"]]
    requirements += [Requirement(r) for extra in project["optional-dependencies"].values()
                     for r in extra if not r.startswith("trailtrack")]
    pins = {}
    for line in (ROOT / ".ci" / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            pins[name] = version
    for requirement in requirements:
        name = requirement.name.replace("_", "-").lower()
        assert name in pins, f"{name} is not locked: run .ci/run --latest"
        assert requirement.specifier.contains(pins[name], prereleases=True), (
            f"{name}=={pins[name]} is outside {requirement}")
