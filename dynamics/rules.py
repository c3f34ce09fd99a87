"""One decision step's rules, shared by every runner: the turn-rate limit, the exact-arc step,
the goal and domain rule with its outcome codes, the goal-crossing point and the reward
(docs/science.md sections 3 to 5).

A step that leaves the flow domain fails; one that ends on or past the goal line ``x = source
x`` (the source's trailing edge, streamwise) succeeds, and the crossing point is where the
straight segment of the step meets the line. The reward of a step is the progress toward the
source's trailing edge, ``d(t - dt) - d(t)``, plus ``50 exp(-y^2)`` (``y`` the lateral offset
from the source) on success.

The scalar functions are compiled: the batched evaluator's kernels call them per agent, the
dm_control tasks call them from Python for one body, and :func:`goal_rules` runs them over a
school of bodies.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from trailtrack.core.selection import clamp
from trailtrack.core.validation import ParameterError, positive
from trailtrack.flows.base import Field
from trailtrack.swimmer.unicycle import arc_move

RUNNING, SUCCESS, LEFT_DOMAIN, TIMEOUT, INVALID = -1, 0, 1, 2, 3
"""Outcome codes: still running, and the outcomes a trial ends with (``INVALID``: the field
returned a non-finite value)."""
OUTCOMES: tuple[str, ...] = ("success", "left-domain", "timeout")
"""Names of the outcome codes ``SUCCESS``, ``LEFT_DOMAIN`` and ``TIMEOUT``, in order."""

BONUS = 50.0
"""Terminal bonus ``50 exp(-y^2)`` for reaching the source (docs/science.md section 4.3)."""


MAX_TRIAL_STEPS = 10**7
"""The most decisions one trial may take (the protocol's take 4,000: 200 T at 0.05 T); beyond,
a full protocol would run for weeks."""


def check_timing(dt: float, time_limit: float) -> None:
    """Refuse a decision step outside ``(0, 1]`` periods, a time limit shorter than a step, or
    more than :data:`MAX_TRIAL_STEPS` steps a trial."""
    positive("decision step dt", dt)
    if dt > 1.0:
        raise ParameterError(f"decision step dt must be at most one period T (got {dt:g} T)")
    positive("time limit", time_limit)
    if time_limit < dt:
        raise ParameterError(f"time limit ({time_limit:g} T) must be at least one step dt")
    if time_limit / dt > MAX_TRIAL_STEPS:
        raise ParameterError(f"a time limit of {time_limit:g} T at a step of {dt:g} T is "
                             f"{time_limit / dt:.3g} decisions a trial, more than "
                             f"{MAX_TRIAL_STEPS:.0e}; lengthen the step or shorten the limit")


def check_pace(step: float, speed: float, period: float) -> None:
    """Refuse a decision step of ``step`` time units (L/U; ``period``: the field's period T,
    in L/U) at which a swimmer of speed ``speed`` takes more than :data:`MAX_TRIAL_STEPS`
    decisions to swim one body length: no trial could reach the source, and every one would
    time out (a traveling wave of frequency 1e300 has a period of 1e-300 L/U)."""
    decisions = 1.0 / (speed * step) if speed * step > 0 else float("inf")
    if decisions > MAX_TRIAL_STEPS:
        raise ParameterError(f"a decision step of {step / period:g} T is {step:.3g} L/U (period "
                             f"T = {period:.3g} L/U): at V = {speed:g} U the swimmer takes "
                             f"{decisions:.3g} decisions to swim one body length, more than "
                             f"{MAX_TRIAL_STEPS:.0e} a trial may take; lengthen the step or "
                             "the period (a traveling wave's lower frequency), or raise the "
                             "speed")


@nb.njit(cache=True, inline="always")
def clip_turn(turn_rate, omega):
    """The turn rate limited to ``[-Omega, Omega]``."""
    return clamp(turn_rate, -omega, omega)


@nb.njit(cache=True, error_model="numpy", inline="always")
def goal_status(x, y, goal_x, xmin, xmax, ymin, ymax):
    """How a step that ended at ``(x, y)`` ended: ``LEFT_DOMAIN`` outside the domain, else
    ``SUCCESS`` on or past the goal line ``x = goal_x``, else ``RUNNING``."""
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        return LEFT_DOMAIN
    return SUCCESS if x >= goal_x else RUNNING


@nb.njit(cache=True, error_model="numpy", inline="always")
def goal_fraction(x_previous, x, goal_x):
    """Where along a successful step from ``x_previous`` to ``x`` it crossed the goal line."""
    return (goal_x - x_previous) / (x - x_previous) if x > x_previous else 1.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def goal_rule(x_previous, x, y, goal_x, xmin, xmax, ymin, ymax):
    """How a step from ``x_previous`` to ``(x, y)`` ended: ``(status, fraction)``
    (:func:`goal_status`; ``fraction``: :func:`goal_fraction` on success, else 1)."""
    status = goal_status(x, y, goal_x, xmin, xmax, ymin, ymax)
    return status, goal_fraction(x_previous, x, goal_x) if status == SUCCESS else 1.0


@nb.njit(cache=True)
def goal_rules(x_previous, x, y, goal_x, xmin, xmax, ymin, ymax):
    """:func:`goal_rule` over arrays of bodies: ``(status, fraction)`` arrays."""
    n = x.size
    status, fraction = np.empty(n, np.int8), np.empty(n)
    for i in range(n):
        status[i], fraction[i] = goal_rule(x_previous[i], x[i], y[i], goal_x, xmin, xmax, ymin,
                                           ymax)
    return status, fraction


@nb.njit(cache=True, error_model="numpy", inline="always")
def crossing(previous, new, fraction):
    """The point ``fraction`` of the way along a step from ``previous`` to ``new`` (scalars or
    arrays): where a successful step crossed the goal line."""
    return previous + fraction * (new - previous)


@nb.njit(cache=True, error_model="numpy", inline="always")
def trial_end(status, steps, fraction, dt, x, y, y_previous, goal_x):
    """How a trial that stopped after ``steps`` decisions with ``status`` (``RUNNING``: out of
    time) is recorded: its outcome, the time it took (to the goal crossing on success) and
    its final point (the crossing point on success)."""
    if status == RUNNING:
        status = TIMEOUT
    if status == SUCCESS:
        return status, (steps - 1 + fraction) * dt, goal_x, crossing(y_previous, y, fraction)
    return status, steps * dt, x, y


@nb.njit(cache=True, error_model="numpy", inline="always")
def advance(x, y, theta, cos_theta, sin_theta, turn_rate, dt, chord, cos_half, sin_half,
            goal_x, xmin, xmax, ymin, ymax):
    """One decision step of one unicycle along its arc (:func:`swimmer.unicycle.arc_chord`
    gives ``chord``, ``cos_half`` and ``sin_half``), then the goal and domain rule.

    Returns the new ``(x, y, theta, cos theta, sin theta)``, the status and the fraction of the
    step at which the agent crossed the goal line.
    """
    x_new, y_new, theta_new, cos_new, sin_new = arc_move(
        x, y, theta, cos_theta, sin_theta, turn_rate, dt, chord, cos_half, sin_half
    )
    status, fraction = goal_rule(x, x_new, y_new, goal_x, xmin, xmax, ymin, ymax)
    return x_new, y_new, theta_new, cos_new, sin_new, status, fraction


def field_geometry(field: Field) -> tuple[float, float, float, float, float]:
    """``(goal_x, xmin, xmax, ymin, ymax)``: the goal line and the domain, as the rules take
    them."""
    b = field.bounds
    return field.source[0], b.xmin, b.xmax, b.ymin, b.ymax


def distance_to_source(field: Field, x, y) -> np.ndarray:
    """``d``: distance from the body centre to the source's trailing edge."""
    sx, sy = field.source
    return np.hypot(np.asarray(x) - sx, np.asarray(y) - sy)


def step_reward(field: Field, previous_distance, x, y, status) -> np.ndarray:
    """Reward of one decision step ending at ``(x, y)`` (the crossing point on success) with
    ``status``: the progress toward the source plus the bonus on success."""
    progress = previous_distance - distance_to_source(field, x, y)
    bonus = BONUS * np.exp(-(np.asarray(y) - field.source[1]) ** 2)
    return progress + np.where(np.asarray(status) == SUCCESS, bonus, 0.0)


@nb.njit(cache=True, inline="always")
def flow_terms(v, vorticity, sin_theta, turn_rate, speed):
    """Integrands of the flow agreement (``a omega``) and thrust (``(dy/dt - v)^2``) parameters
    (docs/science.md section 5)."""
    slip = speed * sin_theta - v
    return turn_rate * vorticity, slip * slip
