"""Files from elsewhere are read within bounds: only regular files (a device is read without
end, a FIFO blocks for ever), JSON of bounded size and nesting, and ``.npz`` archives counted
at what loading them allocates."""

from __future__ import annotations

import os

import numpy as np
import pytest

from trailtrack.core.archives import declared_bytes, write_arrays
from trailtrack.core.records import (
    MAX_JSON_DEPTH,
    parse_json,
    read_json,
    read_record,
    regular_file,
)
from trailtrack.core.validation import ParameterError


def _specials(tmp_path) -> dict[str, str]:
    """A device, a symlink named like a wake to a device, a FIFO and a folder."""
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    link = tmp_path / "zeros.npz"
    link.symlink_to("/dev/zero")
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    return {"device": "/dev/urandom", "symlink": str(link), "fifo": str(fifo),
            "folder": str(folder)}


@pytest.mark.parametrize("kind", ["device", "symlink", "fifo", "folder"])
def test_only_regular_files_are_read(tmp_path, kind):
    path = _specials(tmp_path)[kind]
    with pytest.raises(ValueError, match=r"is (a folder|not a regular file)"):
        regular_file(path)
    with pytest.raises(ValueError):
        declared_bytes(path)  # before any byte is read: a FIFO would block here
    with pytest.raises(ParameterError, match=r"is damaged \(.*\); delete it"):
        read_record(path, "delete it")


def test_a_regular_file_through_a_symlink_is_read(tmp_path):
    target = tmp_path / "record.json"
    target.write_text('{"a": [1, 2]}')
    (tmp_path / "link.json").symlink_to(target)
    assert read_json(tmp_path / "link.json") == {"a": [1, 2]}


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 1000, 200_000])
def test_json_nested_deeper_than_the_bound_is_one_line_not_a_recursion_error(depth):
    for text in ("[" * depth + "]" * depth, '{"a":' * depth + "1" + "}" * depth):
        with pytest.raises(ValueError, match=f"nested deeper than {MAX_JSON_DEPTH} levels"):
            parse_json(text)


def test_json_at_the_bound_is_read():
    depth = MAX_JSON_DEPTH
    assert parse_json("[" * depth + "]" * depth) is not None


def test_a_json_record_larger_than_the_bound_is_refused_unread(tmp_path, monkeypatch):
    from trailtrack.core import records

    monkeypatch.setattr(records, "MAX_JSON_BYTES", 100)
    path = tmp_path / "big.json"
    path.write_text("[" + "1, " * 100 + "1]")
    with pytest.raises(ParameterError, match=r"more than 100 of JSON"):
        read_record(path)


def test_a_widened_dtype_counts_at_its_loaded_width_and_once_more_as_read(tmp_path):
    """An int16 wake field is decoded to float32: 2 bytes in the file, 4 once loaded, and the
    int16 array itself while it is decoded."""
    path = tmp_path / "a.npz"
    write_arrays(path, {"u": np.zeros((10, 20), np.int16), "v": np.zeros((5, 20), np.int16),
                        "x": np.zeros(20)})
    assert declared_bytes(path) == 10 * 20 * 2 + 5 * 20 * 2 + 20 * 8 + 3 * 128  # .npy headers
    assert declared_bytes(path, {"int16": 4}) == 15 * 20 * 4 + 20 * 8 + 10 * 20 * 2
