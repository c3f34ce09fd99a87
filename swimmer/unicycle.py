"""The kinematic unicycle (docs/science.md section 3), integrated exactly over each decision step.

``dx/dt = V cos theta``, ``dy/dt = V sin theta``, ``dtheta/dt = a`` with the turn rate ``a`` held
constant between decisions, so each step is an exact circular arc. The chord of an arc of turning
angle ``h = a dt`` has length ``V dt sinc(h / 2)`` and direction ``theta + h / 2``, a form that
stays accurate as ``a -> 0`` (no ``1 / a`` cancellation).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, error_model="numpy", inline="always")
def wrap_angle(theta):
    """Angle wrapped to ``[-pi, pi)``: one subtraction for the small turns of one step (as
    exact as the angle), whole turns counted by ``floor`` for any other, so no angle loops for
    long (NaN and infinities give NaN). Selections, not branches or calls: loops over agents
    that wrap their headings vectorise."""
    near = theta - 2.0 * math.pi if theta >= math.pi else (
        theta + 2.0 * math.pi if theta < -math.pi else theta)
    far = theta - 2.0 * math.pi * np.floor((theta + math.pi) * (0.5 / math.pi))
    far = far - 2.0 * math.pi if far >= math.pi else (far + 2.0 * math.pi if far < -math.pi
                                                      else far)
    # beyond |theta| ~ 1e15 a float's spacing exceeds a turn: no direction is left to keep
    far = 0.0 if far < -math.pi or far >= math.pi else far
    return near if -math.pi <= near < math.pi else far


@nb.njit(cache=True, error_model="numpy")
def arc_chord(turn_rate, speed, dt):
    """The arc's chord length and the cosine and sine of its half turning angle ``a dt / 2``.

    These depend on the turn rate only, so a kernel may keep them while the rate stays the same.
    """
    half = 0.5 * turn_rate * dt
    sin_half = math.sin(half)
    chord = speed * dt * (sin_half / half if abs(half) > 1e-8 else 1.0 - half * half / 6.0)
    return chord, math.cos(half), sin_half


@nb.njit(cache=True, error_model="numpy", inline="always")
def arc_move(x, y, theta, cos_theta, sin_theta, turn_rate, dt, chord, cos_half, sin_half):
    """Move along the chord in direction ``theta + a dt / 2`` and turn the heading by ``a dt``.

    Returns the new ``(x, y, theta, cos theta, sin theta)``; the heading's cosine and sine are
    rotated by the turning angle rather than recomputed, which saves two transcendental calls per
    step (they drift from ``cos(theta)`` by about 1e-16 per step).
    """
    cos_direction = cos_theta * cos_half - sin_theta * sin_half
    sin_direction = sin_theta * cos_half + cos_theta * sin_half
    return (
        x + chord * cos_direction,
        y + chord * sin_direction,
        wrap_angle(theta + turn_rate * dt),
        cos_direction * cos_half - sin_direction * sin_half,
        sin_direction * cos_half + cos_direction * sin_half,
    )


@nb.njit(cache=True, error_model="numpy")
def arc_step(x, y, theta, turn_rate, speed, dt):
    """Advance one unicycle exactly by ``dt`` at constant speed and turn rate: new (x, y, theta)."""
    chord, cos_half, sin_half = arc_chord(turn_rate, speed, dt)
    x, y, theta, _, _ = arc_move(x, y, theta, math.cos(theta), math.sin(theta), turn_rate, dt,
                                 chord, cos_half, sin_half)
    return x, y, theta


@nb.njit(parallel=True, cache=True)
def arc_steps(x, y, theta, turn_rate, speed, dt):
    """:func:`arc_step` over arrays of agents; returns new ``(x, y, theta)`` arrays."""
    n = x.size
    x_new, y_new, theta_new = np.empty(n), np.empty(n), np.empty(n)
    for i in nb.prange(n):
        x_new[i], y_new[i], theta_new[i] = arc_step(x[i], y[i], theta[i], turn_rate[i], speed, dt)
    return x_new, y_new, theta_new
