"""``.npz`` archives: the same arrays make the same file, and it reads as ``np.savez``'s."""

from __future__ import annotations

import time

import numpy as np
import pytest

from trailtrack.core.archives import declared_bytes, write_arrays


@pytest.mark.parametrize("compress", [False, True])
def test_the_same_arrays_give_the_same_bytes_and_read_back_as_savez_writes_them(tmp_path,
                                                                                compress):
    arrays = {"weights": np.linspace(-1, 1, 12).reshape(3, 4).astype(np.float32),
              "steps": np.arange(5), "header": np.array('{"format": "x"}'),
              "scale": np.float64(0.5)}
    write_arrays(tmp_path / "a.npz", arrays, compress=compress)
    time.sleep(2.1)  # a zip's dates have a resolution of two seconds
    write_arrays(tmp_path / "b.npz", arrays, compress=compress)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    (np.savez_compressed if compress else np.savez)(tmp_path / "c.npz", **arrays)
    with np.load(tmp_path / "a.npz", allow_pickle=False) as ours, \
            np.load(tmp_path / "c.npz", allow_pickle=False) as theirs:
        assert ours.files == theirs.files
        for name in ours.files:
            assert ours[name].dtype == theirs[name].dtype
            assert np.array_equal(ours[name], theirs[name])
    assert declared_bytes(tmp_path / "a.npz") == declared_bytes(tmp_path / "c.npz")
