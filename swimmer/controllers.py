"""Controllers: maps from sensor readings to turn rates (docs/science.md section 4).

A controller is any callable that takes the readings of its sensors, an ``(N, n_inputs)`` array,
and returns ``N`` turn rates in ``[-omega, omega]``. The rules here also carry a compiled form
(``code``, ``params``) that the batched evaluator runs inside its kernel, as does a trained
actor (:data:`POLICY`); a controller without one is called from Python once per decision step
instead.

Controllers are memoryless: the temporal-difference rule compares the same sensor read now and
``tau`` ago, which are two sensor channels, the second delayed (see :mod:`swimmer.sensors`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numba as nb
import numpy as np

from trailtrack.core.selection import clamp
from trailtrack.core.validation import ParameterError, choice, turn_rate

BRAITENBERG, TEMPORAL_DIFFERENCE, PROPORTIONAL, POLICY = 0, 1, 2, 3
"""The compiled forms' codes: the three rules of :func:`control`, and a trained actor, which the
evaluator's lanes run on all their readings at once (:func:`swimmer.network.policy_params`)."""


@runtime_checkable
class Controller(Protocol):
    """Readings ``(N, n_inputs)`` -> turn rates ``(N,)`` bounded by ``omega``."""

    n_inputs: int
    omega: float

    def __call__(self, readings: np.ndarray) -> np.ndarray: ...


@nb.njit(cache=True, inline="always")
def _sign(value):
    # selections, not bool arithmetic: a float result keeps loops over agents vectorised
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


@nb.njit(cache=True, error_model="numpy", inline="always")
def control(code, params, first, second):
    """The compiled rules of the (at most two) readings ``first`` and ``second``;
    ``params = (omega, sign or gain)``."""
    omega, k = params[0], params[1]
    if code == BRAITENBERG:
        return k * omega * _sign(first)
    if code == TEMPORAL_DIFFERENCE:
        return k * omega * _sign(first - second)
    return clamp(k * first, -omega, omega)


@nb.njit(cache=True, inline="always")
def turn_levels(code):
    """Whether rule ``code`` turns at one of three rates only (``k Omega`` times -1, 0 or 1):
    the Braitenberg and temporal-difference rules."""
    return code == BRAITENBERG or code == TEMPORAL_DIFFERENCE


@nb.njit(cache=True)
def _control_many(code, params, readings):
    out = np.empty(readings.shape[0])
    two = readings.shape[1] > 1
    for i in range(readings.shape[0]):
        out[i] = control(code, params, readings[i, 0], readings[i, 1] if two else 0.0)
    return out


class CompiledRule:
    """A rule with a compiled form; calling it from Python runs the same compiled code."""

    name: str
    n_inputs: int
    code: int

    def __init__(self, omega: float, k: float) -> None:
        self.omega = turn_rate(omega)
        self.params = np.array([self.omega, k], dtype=np.float64)

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        readings = np.asarray(readings, dtype=np.float64)
        if readings.ndim != 2 or readings.shape[1] != self.n_inputs:
            raise ParameterError(
                f"{self.name} takes readings of shape (N, {self.n_inputs}) "
                f"(got {readings.shape})"
            )
        return _control_many(self.code, self.params, readings)

    def describe(self) -> dict:
        return {"name": self.name, "omega": self.omega}


class Braitenberg(CompiledRule):
    """``a = +Omega sgn(s)`` (excitatory: turn toward the stronger signal) or ``-Omega sgn(s)``."""

    n_inputs = 1
    code = BRAITENBERG

    def __init__(self, omega: float, excitatory: bool = True) -> None:
        super().__init__(omega, 1.0 if excitatory else -1.0)
        self.excitatory = excitatory
        self.name = "excitatory" if excitatory else "inhibitory"


class TemporalDifference(CompiledRule):
    """``a = +-Omega sgn(s(t) - s(t - tau))`` on readings ``(s(t), s(t - tau))``."""

    n_inputs = 2
    code = TEMPORAL_DIFFERENCE

    def __init__(self, omega: float, inverse: bool = False) -> None:
        super().__init__(omega, -1.0 if inverse else 1.0)
        self.inverse = inverse
        self.name = "temporal-difference-inverse" if inverse else "temporal-difference"


class Proportional(CompiledRule):
    """``a = clip(K s, -Omega, Omega)``: turn in proportion to the reading."""

    n_inputs = 1
    code = PROPORTIONAL
    name = "proportional"

    def __init__(self, omega: float, gain: float) -> None:
        gain = float(gain)
        if not np.isfinite(gain) or gain == 0.0:
            raise ParameterError(
                f"proportional gain K must be a finite non-zero number (got {gain})"
            )
        super().__init__(omega, gain)
        self.gain = gain

    def describe(self) -> dict:
        return {**super().describe(), "gain": self.gain}


RULES: tuple[str, ...] = ("excitatory", "inhibitory")
"""The Braitenberg rules, by name."""


def rule_actor(agent: str, strategy: str, omega: float = 1.0
               ) -> Callable[[np.ndarray, float, float], np.ndarray]:
    """The Braitenberg rule ``strategy`` as a body's actor: ``act(readings, t, dt)`` maps the
    readings of one body's sensors ``(n_sensors,)`` (the first steers), the time ``t`` and the
    control step ``dt`` (time units) to its action. The unicycle's is its turn rate ``(1,)``,
    ``Braitenberg(omega, excitatory)`` on the reading; the fish's its joint targets, the same
    rule's sign through :class:`swimmer.fish.BraitenbergGait` (which holds the turning bias
    between calls, so build one actor per episode)."""
    choice("strategy", strategy, RULES)
    excitatory = strategy == "excitatory"
    if agent == "fish":
        from trailtrack.swimmer.fish import BraitenbergGait

        gait = BraitenbergGait(1 if excitatory else -1)
        return lambda readings, t, dt: gait(readings[0], t, dt)
    choice("agent", agent, ("unicycle", "fish"))
    rule = Braitenberg(omega, excitatory)
    return lambda readings, t, dt: rule(np.asarray(readings, np.float64)[None, :1])
