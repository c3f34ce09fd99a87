"""Sensor-placement design: interpolation of a success map, recommendations in the wave, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from trailtrack.analysis.design import (
    Body,
    load_sweep,
    offset_ranges,
    organisms,
    plot_map,
    predict,
    recommend,
)
from trailtrack.analysis.sweep import sweep
from trailtrack.cli import main
from trailtrack.core.validation import ParameterError


def _record(rows: list[list[float]], offsets=(0.0, 1.0, 2.0, 3.0), radii=(0.1, 0.4)) -> dict:
    cells = [{"strategy": "excitatory", "offset_lambda": o, "radius": r, "success_rate": v}
             for r, row in zip(radii, rows, strict=True) for o, v in zip(offsets, row,
                                                                         strict=True)]
    return {"parameters": {"flow": "synthetic", "quantity": "speed", "reading": "transverse",
                           "strategies": ["excitatory"], "offsets_lambda": list(offsets),
                           "radii": list(radii), "wavelength": 1.0, "speed": 0.25,
                           "trials": 1}, "cells": cells}


def test_the_map_is_bilinear_in_offset_and_log_radius():
    record = _record([[0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 1.0]])
    assert predict(record, "excitatory", 1.0, 0.1) == 1.0  # a node
    assert predict(record, "excitatory", 0.5, 0.1) == pytest.approx(0.5)
    assert predict(record, "excitatory", 1.0, 0.2) == pytest.approx(0.5)  # halfway in log r
    assert predict(record, "excitatory", 4.0, 0.2) is None  # outside the offsets swept
    assert offset_ranges(record, "excitatory", 0.1, target=0.5) == [(0.5, 2.5)]
    assert offset_ranges(record, "excitatory", 0.4, target=0.5) == [(1.5, 3.0)]
    assert offset_ranges(record, "excitatory", 1.0) == []


def test_in_the_wave_it_recommends_sensors_behind_the_centre(tmp_path):
    """The wave's stability result (docs/science.md section 6): behind the centre upstream motion is
    stable, ahead of it downstream; a delay of tau acts as a sensor V tau behind."""
    path = tmp_path / "sweep.json"
    sweep("traveling-wave", offsets=np.array([-0.5, -0.25, 0.0, 0.25, 0.5]), offset_units="L",
          radii=np.array([0.05, 0.2]), trials=300, workers=1, path=path, progress=False)
    record = load_sweep(path)
    body = Body(length=0.5, speed=0.25, turn_radius=0.05, delay=0.5)  # l = -0.25 L, r = 0.1 L
    advice = recommend(body, record)
    assert advice["offset_L"] == pytest.approx(-0.25) and advice["radius"] == pytest.approx(0.1)
    assert advice["predicted_success"] >= 0.97
    lo, hi = advice["recommended_offset_range"]
    assert lo == pytest.approx(-0.5) and -0.25 < hi < 0.0
    ahead = recommend(Body(0.5, 0.25, 0.05, offset=0.125), record, "inhibitory")
    assert ahead["predicted_success"] < 0.1  # l = +0.25 L: downstream is stable
    plot_map(record, tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 10_000

    out = tmp_path / "design.json"
    result = CliRunner().invoke(main, ["design", "--length", "0.5", "--speed", "0.25",
                                       "--turn-radius", "0.05", "--delay", "0.5", "--sweep",
                                       str(path), "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "predicted success" in result.output
    saved = json.loads(out.read_text())
    assert saved["predicted_success"] == advice["predicted_success"]
    assert saved["recommended_offset_range"] == advice["recommended_offset_range"]


def test_the_shipped_map_and_organisms_load_and_bad_input_is_refused(tmp_path):
    rows = organisms()
    assert len(rows) == 15 and {r["group"] for r in rows} == {"animal", "robot"}
    record = load_sweep()
    assert record["parameters"]["flow"] == "foil-re5000-st0.25"
    advice = recommend(Body(0.45, 0.25, 0.09), record)
    assert 0.0 <= advice["predicted_success"] <= 1.0
    with pytest.raises(ParameterError, match="not both"):
        Body(1.0, 1.0, 0.1, delay=0.1, offset=0.1)
    with pytest.raises(ParameterError, match="turning radius"):
        Body(1.0, 1.0, -0.1)
    bad = tmp_path / "bad.json"
    bad.write_text('{"cells": []}')
    with pytest.raises(ParameterError, match="not a sweep record"):
        load_sweep(bad)
    result = CliRunner().invoke(main, ["design", "--length", "0.45"])
    assert result.exit_code != 0 and "--turn-radius" in result.output
