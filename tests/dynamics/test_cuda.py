"""The GPU rollout (device cuda): on numba's CUDA simulator every trial ends exactly as on the
CPU, in the evaluator, a sweep and a survey, since the GPU kernel runs the CPU rollout's own
per-trial code; float32 storage on the GPU is the CPU on the float32-stored field; and clear
errors where no GPU can run the work."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.dynamics.rollout_cuda import check_device
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor

SIMULATED = """
import json, sys
import numpy as np
from trailtrack.analysis.survey import survey
from trailtrack.analysis.sweep import sweep
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.catalogue import DEFAULT_WAKE, open_wake
from trailtrack.flows.gridded import GriddedWake
from trailtrack.flows.laminar_plume import LaminarPlume
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor

COLUMNS = ("outcome", "steps", "arrival_time", "terminal_y", "final_x", "final_y",
           "flow_agreement", "thrust")
wake = open_wake(DEFAULT_WAKE)  # stored as float32
wide = GriddedWake(wake.x, wake.y, wake.t, {k: a.astype(np.float64) for k, a in
                   wake.fields.items()}, wake.metadata)
cases = {  # field, strategy, sensor: delays, noise, thresholds and the flow terms all run
    "wave": (TravelingWave(), "temporal-difference",
             Sensor("speed", "transverse", -0.25, noise=0.3, delay=0.1)),
    "wake": (wake, "excitatory", Sensor("speed", "transverse", -1.134, threshold=0.01)),
    "plume": (LaminarPlume(), "inhibitory", Sensor("odor", "longitudinal", 0.25, noise=0.05)),
}
report = {}
for name, (field, strategy, sensor) in cases.items():
    trials = protocol_trials(field)
    trials = trials.take(np.arange(0, len(trials), 1531))  # 50: the simulator runs each in Python
    swimmer = make_swimmer(strategy, sensor, omega=3.0, speed=0.25)
    cpu = evaluate(field, swimmer, trials, seed=5, progress=False)
    gpu = evaluate(field, swimmer, trials, seed=5, progress=False, device="cuda")
    report[name] = {"trials": len(trials), "success": cpu.success_rate,
                    "outcomes": sorted(set(cpu.outcome.tolist())),
                    "identical": [c for c in COLUMNS if np.array_equal(
                        getattr(cpu, c), getattr(gpu, c), equal_nan=True)],
                    "device": gpu.parameters.get("device")}
swimmer = make_swimmer("excitatory", Sensor("speed", "transverse", -1.134), omega=3.0,
                       speed=0.25)
trials = protocol_trials(wake).take(np.arange(0, 76500, 997))
narrow = evaluate(wide, swimmer, trials, progress=False, device="cuda", precision="float32")
stored = evaluate(wake, swimmer, trials, progress=False)
report["float32"] = [c for c in COLUMNS if np.array_equal(getattr(narrow, c),
                                                          getattr(stored, c), equal_nan=True)]
common = dict(offsets=np.array([-0.25, 0.25]), radii=np.array([0.05, 0.2]), trials=40,
              progress=False)
cells = [sweep("traveling-wave", device=d, **common)["cells"] for d in ("cpu", "cuda")]
report["sweep"] = [[c["success_rate"] for c in run] for run in cells]
surveyed = [survey(TravelingWave(), protocol_trials(TravelingWave()).subset(30, 1), seed=2,
                   progress=False, device=d) for d in ("cpu", "cuda")]
report["survey"] = [[c["success_rate"] for c in s["cells"]] for s in surveyed]
report["survey_device"] = surveyed[1]["parameters"].get("device")
json.dump(report, sys.stdout)
"""


@pytest.fixture(scope="module")
def simulated() -> dict:
    """The CPU-against-simulated-GPU comparisons, run in a process with the simulator on (numba
    reads ``NUMBA_ENABLE_CUDASIM`` when it is imported)."""
    pytest.importorskip("numba.cuda")
    env = {**os.environ, "NUMBA_ENABLE_CUDASIM": "1"}
    done = subprocess.run([sys.executable, "-c", SIMULATED], capture_output=True, text=True,
                          env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


@pytest.mark.parametrize("case", ["wave", "wake", "plume"])
def test_every_trial_ends_on_the_simulated_gpu_exactly_as_on_the_cpu(simulated, case):
    result = simulated[case]
    assert result["identical"] == ["outcome", "steps", "arrival_time", "terminal_y",
                                   "final_x", "final_y", "flow_agreement", "thrust"]
    assert result["device"] == "cuda"
    assert result["trials"] == 50


def test_the_comparison_covers_successes_and_failures(simulated):
    assert any(0.0 < simulated[case]["success"] < 1.0 for case in ("wave", "wake", "plume"))
    assert any(len(simulated[case]["outcomes"]) > 1 for case in ("wave", "wake", "plume"))


def test_float32_storage_on_the_gpu_is_the_cpu_on_the_float32_stored_wake(simulated):
    assert len(simulated["float32"]) == 8


def test_a_sweep_and_a_survey_on_the_simulated_gpu_equal_their_cpu_runs(simulated):
    cpu, gpu = simulated["sweep"]
    assert cpu == gpu and len(cpu) == 8 and len(set(cpu)) > 1
    cpu, gpu = simulated["survey"]
    assert cpu == gpu and len(set(cpu)) > 1
    assert simulated["survey_device"] == "cuda"


def _swimmer():
    return make_swimmer("excitatory", Sensor("speed", "transverse", -0.25))


def test_an_unknown_device_is_refused_with_the_choices():
    trials = protocol_trials(TravelingWave()).take(slice(0, 4))
    with pytest.raises(ParameterError, match="unknown device 'gpu'; choose one of: cpu, cuda"):
        evaluate(TravelingWave(), _swimmer(), trials, device="gpu")


def test_a_python_controller_is_refused_on_the_gpu_before_any_work():
    trials = protocol_trials(TravelingWave()).take(slice(0, 4))
    with pytest.raises(ParameterError, match="compiled rules only"):
        evaluate(TravelingWave(), _swimmer(), trials, device="cuda", compiled=False)


@pytest.mark.skipif(os.environ.get("NUMBA_ENABLE_CUDASIM") == "1", reason="simulator on")
def test_without_a_gpu_device_cuda_says_so_in_one_line():
    from numba import cuda

    if cuda.is_available():
        pytest.skip("a GPU is present")
    with pytest.raises(ParameterError, match="found no usable NVIDIA GPU") as error:
        check_device("cuda")
    assert "\n" not in str(error.value)


def test_precision_other_than_the_two_is_refused():
    trials = protocol_trials(TravelingWave()).take(slice(0, 4))
    with pytest.raises(ParameterError,
                       match="unknown precision 'half'; choose one of: float64, float32"):
        evaluate(TravelingWave(), _swimmer(), trials, precision="half")


def test_a_gpu_sweep_with_several_workers_is_refused():
    from trailtrack.analysis.sweep import sweep

    with pytest.raises(ParameterError, match="one process"):
        sweep("traveling-wave", trials=4, workers=2, device="cuda", progress=False)
