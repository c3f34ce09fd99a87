"""Write the lock: the exact version of every package that ``trailtrack[dev]`` needs,
transitive dependencies included, as installed in this environment (``.ci/run --latest``
calls it once the suite passes with the newest allowed versions).

    python .ci/lock.py .ci/constraints.txt
"""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement


def _name(text: str) -> str:
    return re.sub(r"[-_.]+", "-", text).lower()


def closure(root: str, extras: set[str]) -> dict[str, str]:
    """Every installed distribution ``root[extras]`` needs, by name, with its version."""
    found: dict[str, str] = {}
    todo = [(root, frozenset(extras))]
    seen: set[tuple[str, frozenset]] = set()
    while todo:
        name, wanted = todo.pop()
        if (name, wanted) in seen:
            continue
        seen.add((name, wanted))
        distribution = metadata.distribution(name)
        found[_name(distribution.metadata["Name"])] = distribution.version
        for line in distribution.requires or []:
            requirement = Requirement(line)
            marker = requirement.marker
            environments = [{**default_environment(), "extra": extra} for extra in
                            (wanted or {""})]
            if marker is None or any(marker.evaluate(env) for env in environments):
                todo.append((_name(requirement.name), frozenset(requirement.extras)))
    return found


def main(out: Path) -> None:
    pins = closure("trailtrack", {"dev"})
    del pins["trailtrack"]
    lines = [f"{name}=={version}" for name, version in sorted(pins.items())]
    header = ("# The versions .ci/run installs: every dependency of trailtrack[dev], transitive\n"
              "# included, as last tested together. Rewritten by `.ci/run --latest` when the\n"
              "# suite passes with the newest versions the project allows (README, Test).\n")
    out.write_text(header + "\n".join(lines) + "\n")
    print(f"wrote {len(lines)} pins to {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
