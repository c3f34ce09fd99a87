"""The survey of Braitenberg rules: its table, and resuming without rerunning cells."""

from __future__ import annotations

import json

import numpy as np
import pytest

from trailtrack.analysis.survey import markdown_table, survey
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.traveling_wave import TravelingWave


def test_survey_of_the_traveling_wave_resumes_from_its_record(tmp_path, monkeypatch):
    wave = TravelingWave()
    trials = protocol_trials(wave).subset(300, 0)
    path = tmp_path / "survey.json"
    record = survey(wave, trials, readings=("transverse",), path=path, progress=False)
    assert len(record["cells"]) == len(wave.quantities) * 1 * 2 * 2
    rates = {(c["quantity"], c["offset_lambda"], c["strategy"]): c["success_rate"]
             for c in record["cells"]}
    for strategy in ("excitatory", "inhibitory"):  # docs/science.md section 6, every quantity alike
        assert rates[("pressure", -0.25, strategy)] > 0.95
        assert rates[("pressure", 0.25, strategy)] < 0.1
    assert json.loads(path.read_text()) == json.loads(json.dumps(record))

    calls = []
    monkeypatch.setattr("trailtrack.analysis.survey.evaluate", lambda *a, **k: calls.append(a))
    again = survey(wave, trials, readings=("transverse",), path=path, progress=False)
    assert calls == [] and again == json.loads(json.dumps(record))

    table = markdown_table(record).splitlines()
    assert len(table) == 2 + len(wave.quantities) and "l = -0.25 lambda, ex" in table[0]


def test_relative_thresholds_scale_with_each_quantitys_largest_gradient():
    wave = TravelingWave(amplitude=2.0, wavelength=0.5)
    assert wave.gradient_scale("odor") == pytest.approx(2.0 * 2 * np.pi / 0.5, rel=1e-3)
    trials = protocol_trials(wave).subset(100, 0)
    record = survey(wave, trials, readings=("transverse",), offsets=(-0.25,), threshold=0.5,
                    relative_threshold=True, progress=False)
    for cell in record["cells"]:
        assert cell["threshold"] == pytest.approx(0.5 * 8 * np.pi, rel=1e-3)


def test_atomic_files_get_the_usual_permissions(tmp_path):
    import os
    import stat

    from trailtrack.core.records import write_json

    umask = os.umask(0o022)
    try:
        write_json(tmp_path / "result.json", {"a": 1})
    finally:
        os.umask(umask)
    mode = stat.S_IMODE((tmp_path / "result.json").stat().st_mode)
    assert mode == 0o644
