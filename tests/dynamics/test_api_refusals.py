"""The evaluator and the fields by name refuse arguments of the wrong kind with a one-line
ParameterError naming the argument and what it takes, before any work (not an AttributeError
from deep inside the rollout)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from trailtrack.core.validation import ParameterError
from trailtrack.dynamics.evaluation import evaluate
from trailtrack.dynamics.protocol import protocol_trials
from trailtrack.flows.named import build_field
from trailtrack.flows.traveling_wave import TravelingWave
from trailtrack.swimmer.agent import make_swimmer
from trailtrack.swimmer.sensors import Sensor

FIELD = TravelingWave()
SWIMMER = make_swimmer("inhibitory", Sensor("speed", offset=0.25))
TRIALS = protocol_trials(FIELD).take(np.arange(4))


@pytest.mark.parametrize(("arguments", "message"), [
    ((FIELD, SWIMMER, list(zip(TRIALS.x, TRIALS.y, strict=True))),
     r"trials must be a dynamics.protocol.Trials, e.g. protocol_trials\(field\) \(got list\)"),
    ((None, SWIMMER, TRIALS), r"field must be a flows.base.Field.* \(got NoneType\)"),
    ((FIELD, "inhibitory", TRIALS),
     r"swimmer must be a swimmer.agent.Swimmer, e.g. swimmer.agent.make_swimmer.* \(got str\)"),
])
def test_evaluate_refuses_arguments_of_the_wrong_kind_naming_them(arguments, message):
    with pytest.raises(ParameterError, match=message) as error:
        evaluate(*arguments, progress=False)
    assert "\n" not in str(error.value)


def test_evaluate_runs_the_arguments_it_refused_when_they_are_of_the_right_kind():
    assert len(evaluate(FIELD, SWIMMER, TRIALS, time_limit=1.0, progress=False).outcome) == 4


@pytest.mark.parametrize("name", [None, 3, b"traveling-wave", ["traveling-wave"]])
def test_build_field_refuses_a_name_that_is_not_a_string_or_a_path(name):
    with pytest.raises(ParameterError, match=r"field name must be a string \(traveling-wave, "
                                             r".*\) or a wake file's path \(got "):
        build_field(name)


def test_build_field_takes_a_wake_file_as_a_path(tmp_path):
    """A path reaches the wake reader, which names the missing file."""
    with pytest.raises(ParameterError, match="does not exist"):
        build_field(Path(tmp_path) / "absent.npz")
