"""Every long study, killed after any of its record writes, resumes to the record of a run never
interrupted: the same cells, the same values, in the same order (study records hold no wall
times; only reproduce's measurements note theirs), with nothing recorded before the kill
computed again.

Records are written atomically (``core.records.write_json``), so a kill leaves the files as
some number of completed writes left them (a torn temporary is cleared by the next write:
``tests/core/test_records.py``). :func:`_killed_after` ends a run right after its k-th write,
for k drawn at random from the writes an uninterrupted run makes; a real SIGKILL of the CLI,
workers and all, is the last test.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from trailtrack.core import records


class Killed(BaseException):
    """The kill: a BaseException, so no ``except Exception`` of the code under test stops it."""


def _killed_after(monkeypatch, writes: int | None, folder: Path) -> list[int]:
    """Count the records written under ``folder`` (and end the run with :class:`Killed` after
    the ``writes``-th, unless None); returns the counter. Files written elsewhere (kernels
    generated into a cold cache) are not the study's."""
    real, count = records.atomic_path, [0]

    @contextmanager
    def counted(path, suffix=".tmp"):
        with real(path, suffix) as tmp:
            yield tmp
        if Path(path).is_relative_to(folder):
            count[0] += 1
            if count[0] == writes:
                raise Killed

    monkeypatch.setattr(records, "atomic_path", counted)
    return count


def _without_times(value):
    """``value`` (a record) without the wall times it measured."""
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if k != "wall_time_s"}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def _outputs(folder: Path, name: str) -> dict[str, object]:
    """Every JSON record under ``folder``, by its path there (the study ``name``'s: reproduce's
    without the wall times its report sets aside)."""
    read = _without_times if name == "reproduce" else (lambda record: record)
    return {str(p.relative_to(folder)): read(json.loads(p.read_text()))
            for p in sorted(folder.rglob("*.json"))}


def _sweep(folder: Path) -> None:
    from trailtrack.analysis.sweep import sweep

    sweep("traveling-wave", offsets=np.array([-0.25, 0.25]), radii=np.array([0.1, 0.3]),
          trials=60, workers=1, path=folder / "sweep.json", progress=False)


def _temporal(folder: Path) -> None:
    from trailtrack.analysis.temporal import temporal_study

    temporal_study("traveling-wave", strategies=("temporal-difference", "excitatory"),
                   taus=(0.1, 0.2), omegas=(1.0, 3.0), trials=60, time_limit=40.0, workers=1,
                   path=folder / "temporal.json", progress=False)


def _robustness(folder: Path) -> None:
    from trailtrack.analysis.robustness import robustness

    robustness("traveling-wave", dts=(0.1, 0.2), thresholds=(0.0, 1e-2), trials=60,
               workers=1, path=folder / "robustness.json", progress=False)


def _stats(folder: Path) -> None:
    from trailtrack.analysis.stats import trajectory_statistics

    trajectory_statistics("traveling-wave", trials=60, path_trials=10, time_limit=40.0,
                          path=folder / "stats.json", progress=False)


def _survey(folder: Path) -> None:
    from trailtrack.analysis.survey import survey_named

    survey_named("traveling-wave", trials=60, workers=1, path=folder / "survey.json",
                 progress=False)


def _stability(folder: Path) -> None:
    from trailtrack.analysis.stability import basin_map

    basin_map(np.array([-0.25, 0.25]), np.array([1.0, 3.0]), starts=20, duration=40.0,
              trials=20, workers=1, path=folder / "stability.json", progress=False)


def _fish_design(folder: Path) -> None:
    from trailtrack.analysis.fish_design import fish_design

    fish_design(gains=(0.4, 0.8), amplitudes=(0.3,), frequencies=(1.0,), offsets=(-0.25, 0.25),
                trials=2, time_limit=4.0, workers=1, path=folder / "fish-design.json",
                progress=False)


def _reproduce(folder: Path) -> None:
    from trailtrack.analysis.reproduce import reproduce

    reproduce(folder, quick=True, trials=60,
              only=("table3-cylinder-re200-ex", "table3-cylinder-re200-in"), progress=False)


STUDIES = {"sweep": _sweep, "temporal": _temporal, "robustness": _robustness,
           "stats": _stats, "survey": _survey, "stability": _stability,
           "fish design": _fish_design, "reproduce": _reproduce}


@pytest.mark.parametrize("name", list(STUDIES))
def test_a_study_killed_after_any_record_write_resumes_to_the_uninterrupted_record(
        tmp_path, monkeypatch, name):
    study = STUDIES[name]
    with monkeypatch.context() as patch:
        count = _killed_after(patch, None, tmp_path / "whole")
        study(tmp_path / "whole")
    writes = count[0]
    assert writes >= 2, "the study writes its record once: nothing to interrupt"
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # a fixed draw per study
    for k in sorted(rng.choice(np.arange(1, writes), size=min(2, writes - 1), replace=False)):
        folder = tmp_path / f"killed-{k}"
        with monkeypatch.context() as patch, pytest.raises(Killed):
            _killed_after(patch, int(k), folder)
            study(folder)
        with monkeypatch.context() as patch:
            resumed = _killed_after(patch, None, folder)
            study(folder)
        assert _outputs(folder, name) == _outputs(tmp_path / "whole", name), \
            f"killed after write {k}"
        assert resumed[0] == writes - k  # what was written is not computed again


RADII = "0.05,0.1,0.15,0.25,0.4,0.5"
"""One batch of cells per radius: enough batches, each slow enough (3,000 trials a cell),
that the kill after the first lands mid-sweep."""


def _sweep_command(out: Path) -> list[str]:
    return [sys.executable, "-m", "trailtrack.cli", "sweep", "--field", "traveling-wave",
            "--strategy", "excitatory", "--offsets", "-0.5,0,0.5", "--radii", RADII,
            "--trials", "3000", "--workers", "2", "--no-progress", "--out", str(out)]


def test_a_sweep_killed_with_sigkill_workers_and_all_resumes_to_the_uninterrupted_record(
        tmp_path):
    from trailtrack.analysis.sweep import sweep

    whole = sweep("traveling-wave", strategies=("excitatory",),
                  offsets=np.array([-0.5, 0.0, 0.5]),
                  radii=np.array([float(r) for r in RADII.split(",")]),
                  trials=3000, workers=1, progress=False)  # in this process, one worker
    record = tmp_path / "sweep.json"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    killed = subprocess.Popen(_sweep_command(tmp_path), env=env, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not (record.exists() and json.loads(record.read_text())["cells"]):
        assert killed.poll() is None and time.monotonic() < deadline, "no cell was recorded"
        time.sleep(0.05)
    os.killpg(killed.pid, signal.SIGKILL)  # the command and its worker processes
    killed.wait()
    partial = len(json.loads(record.read_text())["cells"])
    subprocess.run(_sweep_command(tmp_path), check=True, env=env, capture_output=True)
    assert 0 < partial < len(whole["cells"])  # killed mid-sweep
    assert json.loads(record.read_text()) == whole
