"""Records on disk: written whole or not at all, and a killed writer's leftovers cleared."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from trailtrack.core.records import atomic_path, read_record, resumed_record, write_json
from trailtrack.core.validation import ParameterError

WRITE_AND_HANG = """
import sys, time
from trailtrack.core.records import atomic_path
with atomic_path(sys.argv[1], suffix=".npz") as tmp:
    tmp.write_bytes(b"half a wake")
    print("ready", flush=True)
    time.sleep(600)  # killed here, mid-write
"""


def test_a_writer_killed_mid_write_leaves_the_target_untouched_and_its_leftover_cleared(
        tmp_path):
    target = tmp_path / "wake.npz"
    target.write_bytes(b"the old wake")
    writer = subprocess.Popen([sys.executable, "-c", WRITE_AND_HANG, str(target)],
                              stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline().strip() == "ready"
    writer.send_signal(signal.SIGKILL)
    writer.wait(30)
    (leftover,) = [p for p in tmp_path.iterdir() if p != target]
    assert leftover.name.startswith(".wake.npz.") and target.read_bytes() == b"the old wake"
    # the next write clears the orphan; a live writer's temporary (this process's) is kept
    busy = tmp_path / f".wake.npz.{os.getpid()}.another-writer.npz"
    busy.write_bytes(b"being written")
    with atomic_path(target, suffix=".npz") as tmp:
        tmp.write_bytes(b"the new wake")
        assert not leftover.exists() and busy.exists()
    assert target.read_bytes() == b"the new wake"
    assert sorted(tmp_path.iterdir()) == sorted([target, busy])


def test_a_damaged_record_names_itself_and_the_recovery(tmp_path):
    path = tmp_path / "sweep.json"
    write_json(path, {"cells": [1, 2]})
    assert read_record(path) == {"cells": [1, 2]}
    path.write_text('{"cells": [1,')
    with pytest.raises(ParameterError, match=r"sweep\.json is damaged .*; delete it"):
        read_record(path)


def test_a_study_record_of_other_parameters_is_refused_naming_what_differs_and_kept(tmp_path):
    path = tmp_path / "sweep.json"
    record = resumed_record(path, {"trials": 100, "seed": 0})
    assert record == {"parameters": {"trials": 100, "seed": 0}, "cells": []}
    record["cells"].append({"success_rate": 0.5})
    write_json(path, record)
    assert resumed_record(path, {"trials": 100, "seed": 0}) == record  # resumed
    with pytest.raises(ParameterError, match=r"other parameters \(they differ in seed, trials"
                                             r"\); choose another output, or --restart"):
        resumed_record(path, {"trials": 200, "seed": 1})
    write_json(tmp_path / "other.json", [1, 2])
    with pytest.raises(ParameterError, match="is not a study record"):
        resumed_record(tmp_path / "other.json", {"trials": 100})
    assert read_record(path) == record  # nothing overwritten
