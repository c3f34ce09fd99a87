"""Swimmers and what they carry: the batched kinematic unicycle, body sensors and controllers."""

from trailtrack.swimmer.agent import STRATEGIES, Swimmer, make_swimmer
from trailtrack.swimmer.controllers import Braitenberg, Controller, Proportional, TemporalDifference
from trailtrack.swimmer.sensors import READINGS, Sensor
from trailtrack.swimmer.unicycle import arc_step, arc_steps

__all__ = [
    "READINGS",
    "STRATEGIES",
    "Braitenberg",
    "Controller",
    "Proportional",
    "Sensor",
    "Swimmer",
    "TemporalDifference",
    "arc_step",
    "arc_steps",
    "make_swimmer",
]
