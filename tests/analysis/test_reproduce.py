"""``trailtrack reproduce`` end to end on a few findings and trials: the report, its verdicts
against its own measurements, resuming from the cache, and never generating a wake in
``--quick``."""

from __future__ import annotations

import json
from functools import cache

import pytest
from click.testing import CliRunner

from trailtrack.analysis.finding import TOLERANCE
from trailtrack.analysis.reproduce import reproduce
from trailtrack.cli import main


def test_a_tiny_reproduce_writes_its_report_and_resumes_from_its_cache(tmp_path):
    out = tmp_path / "results"
    result = CliRunner().invoke(main, ["reproduce", "--out", str(out), "--quick", "--trials",
                                       "150", "--only", "vorticity", "--no-progress"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "report.json").read_text())
    (row,) = [r for r in report["rows"] if r["group"] == "vorticity"]
    values = [row["measured"][p]["value"] for p in ("text", "study")]
    # signed vorticity swimmers cross the goal line beside the source: 'misses' if >= 1 L
    assert row["verdict"] == ("agrees" if min(values) >= 1.0 else "differs")
    assert all(row["measured"][p]["excitatory"]["n_trials"] == 150 for p in ("text", "study"))
    assert "signed" in (out / "report.md").read_text()
    cells = sorted((out / "cells").rglob("*.json"))
    stamps = [c.stat().st_mtime_ns for c in cells]
    again = reproduce(out, quick=True, trials=150, only=("vorticity",), progress=False)
    assert next(r for r in again["rows"] if r["key"] == row["key"])["measured"] == row["measured"]
    # the report holds every finding; those not asked for say how to measure them
    rest = {r["key"]: r for r in again["rows"] if r["group"] != "vorticity"}
    assert {r["verdict"] for r in rest.values()} <= {"not run", "open"}
    assert "reproduce --only text" in rest["text-centre-delay"]["reason"]
    assert [c.stat().st_mtime_ns for c in cells] == stamps  # nothing measured twice


def test_quick_runs_the_shipped_wakes_only_and_says_what_the_rest_need(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAILTRACK_CACHE", str(tmp_path / "empty-cache"))
    report = reproduce(tmp_path / "results", quick=True, trials=100, only=("table3",),
                       progress=False)
    rows = {r["key"]: r for r in report["rows"]}
    cylinder = rows["table3-cylinder-re200-ex"]
    assert cylinder["verdict"] in ("agrees", "differs")
    published, measured = cylinder["published"], cylinder["measured"]["text"]["value"]
    assert (cylinder["verdict"] == "agrees") == (abs(published - measured) <= TOLERANCE)
    assert rows["table3-cylinder-re300-in"]["verdict"] == "not run"
    assert "trailtrack wake generate cylinder-re300" in rows["table3-cylinder-re300-in"]["reason"]
    for rule in ("ex", "in"):  # the 3D fish's wake is not shipped: generated, not in --quick
        assert rows[f"table3-fish3d-{rule}"]["verdict"] == "not run"
        assert "trailtrack wake generate fish3d-re2400-st0.42" in \
            rows[f"table3-fish3d-{rule}"]["reason"]
    assert (tmp_path / "results" / "table3.png").read_bytes()[:4] == b"\x89PNG"
    # no wake was generated (compiled kernels may be kept there, when not in memory already)
    assert not list((tmp_path / "empty-cache").glob("**/*.npz"))


def test_a_full_run_without_generating_measures_the_wakes_it_has(tmp_path, monkeypatch):
    monkeypatch.setenv("TRAILTRACK_CACHE", str(tmp_path / "empty-cache"))
    result = CliRunner().invoke(main, ["reproduce", "--out", str(tmp_path / "r"), "--only",
                                       "table3", "--protocols", "text", "--trials", "50",
                                       "--no-generate", "--no-progress"])
    assert result.exit_code == 0, result.output
    rows = {r["key"]: r for r in json.loads((tmp_path / "r" / "report.json").read_text())["rows"]}
    assert rows["table3-cylinder-re200-in"]["measured"]["text"]["n_trials"] == 50
    assert rows["table3-cylinder-re200-in"]["measured"]["study"] is None  # not asked for
    assert "--no-generate" in rows["table3-cylinder-re500-ex"]["reason"]
    assert not (tmp_path / "empty-cache").exists()


def test_an_unknown_group_is_refused_before_any_work_and_a_key_start_chooses_findings(
        tmp_path):
    from trailtrack.core.validation import ParameterError

    with pytest.raises(ParameterError, match="choose from: table3, table2, robust"):
        reproduce(tmp_path, only=("table9",))
    report = reproduce(tmp_path, quick=True, trials=60, only=("table3-cylinder-re200-vort",),
                       progress=False)
    measured = {r["key"] for r in report["rows"] if r["verdict"] not in ("not run", "open")}
    assert {k for k in measured if k.startswith("table3")} == {
        "table3-cylinder-re200-vorticity-ex", "table3-cylinder-re200-vorticity-in"}


def test_quick_trains_nothing_and_says_how_table_two_is_measured(tmp_path):
    report = reproduce(tmp_path, quick=True, only=("table2",), progress=False)
    rows = {r["key"]: r for r in report["rows"] if r["group"] == "table2"}
    assert {r["verdict"] for r in rows.values()} == {"not run"}
    assert "trailtrack reproduce --only table2" in rows["table2-speed-converged"]["reason"]
    # published table II: 17 of 20 speed instances converge, 8 of the 17 excitatory
    assert rows["table2-speed-converged"]["published"] == pytest.approx(0.85)
    assert rows["table2-speed-excitatory"]["published"] == pytest.approx(8 / 17)
    assert not (tmp_path / "train").exists()


def test_a_training_row_reports_what_its_instances_did_and_resumes(tmp_path, monkeypatch):
    import trailtrack.analysis.table2 as module

    monkeypatch.setattr(module, "TABLE2", (("speed", "speed", None, 20, 17, 8, 9),))
    report = reproduce(tmp_path, only=("table2",), protocols=("study",), training=(1, 1),
                       workers=1, progress=False)
    rows = {r["key"]: r for r in report["rows"]}
    assert rows["table2-speed-converged"]["verdict"] == "reduced budget"  # not the study's
    measured = rows["table2-speed-converged"]["measured"]["study"]
    assert rows["table2-speed-converged"]["measured"]["text"] is None  # not asked for
    final = measured["final"]
    assert measured["instances"] == 1 and measured["episodes"] == 1
    # converged: success over the last (up to) 1000 episodes at least 80 %
    assert final["converged"] == float(final["recent_success"][0] >= 0.8)
    assert (final["classes"][0] == "unconverged") == (final["converged"] == 0.0)
    models = sorted((tmp_path / "train").rglob("model.npz"))  # the study's trainer's
    stamps = [m.stat().st_mtime_ns for m in models]
    assert len(models) == 1
    (cell,) = (tmp_path / "cells").rglob("table2-speed-converged-*.json")
    assert cell.name == "table2-speed-converged-study-study-1x1.json"  # protocol, trainer
    cell.unlink()  # measured again: the finished instance is reported, not retrained
    again = reproduce(tmp_path, only=("table2",), protocols=("study",), training=(1, 1),
                      workers=1, progress=False)
    rows = {r["key"]: r for r in again["rows"]}
    assert rows["table2-speed-converged"]["measured"]["study"]["final"] == final
    assert [m.stat().st_mtime_ns for m in models] == stamps


def test_the_robust_region_counts_the_cells_its_sweep_measured(tmp_path, monkeypatch):
    import numpy as np

    import trailtrack.analysis.map_findings as module
    from trailtrack.analysis.evaluate import evaluate_named

    # one cell: the rules' own point (l = -0.25 L, V / (Omega L) = 0.25 / 3)
    monkeypatch.setattr(module, "ROBUST_REGION", (np.array([-0.25]), np.array([0.25 / 3.0])))
    report = reproduce(tmp_path, only=("robust",), protocols=("study",), trials=60,
                       workers=1, progress=False)
    for row in (r for r in report["rows"] if r["key"].startswith("robust-")):
        strategy = row["key"].removeprefix("robust-")
        measured = row["measured"]["study"]
        single = evaluate_named(module.TRAINING_WAKE, quantity="speed", reading="transverse",
                                strategy=strategy, offset=-0.25, protocol="study", trials=60,
                                progress=False)["success_rate"]
        # the sweep's cell and the evaluator agree on the same seeded trials
        assert measured["success_min"] == pytest.approx(single, abs=1 / 60)
        assert measured["value"] == float(measured["success_min"] >= 0.8)
    assert (tmp_path / "robust-study-60.png").read_bytes()[:4] == b"\x89PNG"



def test_the_cue_maps_count_the_cells_each_rule_reaches_on_the_evaluators_trials(
        tmp_path, monkeypatch):
    """Figs. 9 and 10 on one cell of the region: each share is its cell's success against
    80 %, the cell is the evaluator's on the same seeded trials, each difference is of those
    shares, and the transverse speed's map is the robust rows' (not swept again)."""
    import numpy as np

    import trailtrack.analysis.map_findings as module
    from trailtrack.analysis.evaluate import evaluate_named

    monkeypatch.setattr(module, "ROBUST_REGION", (np.array([-0.25]), np.array([0.25 / 3.0])))
    report = reproduce(tmp_path, only=("fig9", "fig10"), protocols=("study",), trials=60,
                       workers=1, progress=False)
    rows = {r["key"]: r["measured"]["study"] for r in report["rows"]
            if r["key"].startswith(("fig9-", "fig10-"))}
    assert len(rows) == 17

    @cache
    def passes(quantity: str, reading: str, strategy: str) -> tuple[float, float]:
        rate = evaluate_named(module.TRAINING_WAKE, quantity=quantity, reading=reading,
                              strategy=strategy, offset=-0.25, protocol="study", trials=60,
                              progress=False)["success_rate"]
        return rate, float(rate >= 0.8)

    for cue in ("pressure", "vorticity", "odor"):
        for strategy in ("excitatory", "inhibitory"):
            measured = rows[f"fig9-{cue}-{strategy}"]
            rate, passed = passes(cue, "transverse", strategy)
            assert measured["success_min"] == rate and measured["value"] == passed
            assert measured["cells"] == 1 and measured["trials_per_cell"] == 60
    for cue in module.CUES:
        for strategy in ("excitatory", "inhibitory"):
            measured = rows[f"fig10-{cue}-{strategy}"]
            along, across = passes(cue, "longitudinal", strategy), \
                passes(cue, "transverse", strategy)
            assert measured["longitudinal"]["success_min"] == along[0]
            assert measured["transverse"]["success_min"] == across[0]
            assert measured["value"] == along[1] - across[1]
    for strategy in ("excitatory", "inhibitory"):
        assert rows[f"fig9-vorticity-underperforms-{strategy}"]["value"] == \
            passes("vorticity", "transverse", strategy)[1] - \
            passes("speed", "transverse", strategy)[1]
    # at the rules' own point the inhibitory pressure rule passes and the excitatory one fails
    assert rows["fig9-pressure-favours-inhibitory"]["value"] == 1.0
    for name in ("robust-study-60", "map-odor-longitudinal-study-60"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.rglob("map-speed-transverse-*"))  # the robust rows' map

def _hand_made_instance():
    """tests/train/test_train.py's hand-made training instance (a saturated rule as PPO's
    actor, with the learning curve given)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "train" / "test_train.py"
    spec = importlib.util.spec_from_file_location("hand_made_training", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._hand_made_instance


def test_the_policy_rows_measure_each_converged_policy_beside_the_rule_of_its_class(
        tmp_path, monkeypatch):
    import numpy as np

    import trailtrack.analysis.table2 as module

    made = _hand_made_instance()
    learned = np.ones(1000, bool)
    for k, sign in enumerate((+1.0, -1.0, +1.0)):  # the third never converges
        made(tmp_path / "run" / f"instance-0{k}", sign, learned if k < 2 else ~learned)
    training = {"folder": str(tmp_path / "run"), "instances": 3, "episodes": 1000,
                "final": {"converged": 2 / 3, "recent_success": [1.0, 1.0, 0.0]}}
    monkeypatch.setattr(module, "_trained", lambda *cue: lambda run: training)
    module._policies.cache_clear()
    report = reproduce(tmp_path / "out", only=("table2-policies", "fig3b"),
                       protocols=("study",), trials=60, progress=False)
    module._policies.cache_clear()
    rows = {r["key"]: r for r in report["rows"]}
    assert {k for k, r in rows.items() if r["measured"]["study"]} == {
        "table2-policies-excitatory-success", "table2-policies-inhibitory-success",
        "fig3b-policies-slower"}
    measured = rows["fig3b-policies-slower"]["measured"]["study"]
    policies, rules = measured["policies"], measured["rules"]
    assert [(p["name"], p["class"]) for p in policies] == [
        ("instance-00", "excitatory"), ("instance-01", "inhibitory")]
    assert set(rules) == {"excitatory", "inhibitory"}
    for p in policies:
        row = rows[f"table2-policies-{p['class']}-success"]
        assert row["measured"]["study"]["value"] == p["success"]
        assert row["published"] == module.POLICY_SUCCESS[p["class"]]
        assert row["verdict"] == "reduced budget"  # 3 instances of 1,000 episodes
    later = [p["arrival_median"] - rules[p["class"]]["arrival_median"] for p in policies]
    assert measured["value"] == pytest.approx(np.mean(later))
    assert all(p["arrival_median"] is not None for p in policies)  # each reaches the source
    assert f"{measured['value']:+.2f} T" in (tmp_path / "out" / "report.md").read_text()


def test_swimmers_that_read_below_their_threshold_everywhere_swim_straight_lines():
    """The never-turn baseline of the temporal rows: every reading is under the threshold, so
    the rule reads 0 and does not turn; a trial that times out has swum V t along its start
    heading."""
    import numpy as np

    from trailtrack.dynamics.evaluation import evaluate
    from trailtrack.dynamics.protocol import protocol_trials
    from trailtrack.dynamics.rules import TIMEOUT
    from trailtrack.flows.laminar_plume import LaminarPlume
    from trailtrack.swimmer import Sensor, make_swimmer

    plume = LaminarPlume()
    trials = protocol_trials(plume).subset(200, 0)
    swimmer = make_swimmer("excitatory", Sensor("odor", "transverse", 0.0, threshold=1e300))
    result = evaluate(plume, swimmer, trials, time_limit=4.0, progress=False)
    ran = result.outcome == TIMEOUT  # never crossed the goal line or an edge
    assert ran.sum() > 50
    dx, dy = result.final_x[ran] - trials.x[ran], result.final_y[ran] - trials.y[ran]
    travelled = swimmer.speed * result.steps[ran] * 0.05 * plume.period
    np.testing.assert_allclose(np.hypot(dx, dy), travelled, rtol=1e-9)
    np.testing.assert_allclose(np.arctan2(dy, dx), np.angle(np.exp(1j * trials.heading[ran])),
                               atol=1e-9)


def test_a_temporal_failure_row_measures_the_rule_beside_swimmers_that_never_turn(tmp_path):
    from trailtrack.analysis.finding import Run
    from trailtrack.analysis.findings import findings

    row = next(f for f in findings()
               if f.key == "temporal-fails-laminar-plume-temporal-difference")
    measured = row.measure(Run(protocol="text", trials=400, folder=tmp_path))
    rule, still = measured["rule"]["value"], measured["never_turn"]["value"]
    assert measured["value"] == pytest.approx(rule - still)
    assert still < 0.4 < rule  # comparing the odor now and tau ago finds this plume's source
    assert not row.agrees(row.published, measured["value"])


def test_the_decision_step_row_finds_the_inhibitory_rule_lost_at_half_a_period(tmp_path):
    """Fig. 3e in the training wake: the value is the largest fall from the protocol's step;
    deciding every half period (the street's transverse gradient alternates each half period),
    the inhibitory rule that reaches every start at 0.05 T reaches almost none."""
    from trailtrack.analysis.finding import Run
    from trailtrack.analysis.findings import FIG3E_DTS, findings

    row = next(f for f in findings() if f.key == "fig3e-dt-inhibitory")
    measured = row.measure(Run(protocol="text", trials=300, folder=tmp_path))
    drops = [measured["rates"][str(dt)] - measured["base"] for dt in FIG3E_DTS]
    assert measured["value"] == pytest.approx(min(drops))
    assert measured["base"] > 0.95 and measured["rates"]["0.4"] > 0.9
    assert measured["rates"]["0.5"] < 0.3
    assert not row.agrees(row.published, measured["value"])
