"""The evaluator's compiled kernels for one field: the template that
:func:`dynamics.evaluation.rollout_kernels` binds to each field
(:func:`core.compiled.bound_module`).

The field's functions are imported under the names ``sample`` and ``velocity`` (here the
uniform flow's); each bound copy imports its field's instead, so numba inlines them into the
loops and caches the copy on disk. :func:`rollout` runs every trial's whole trajectory (parallel
over trials); :func:`sense_batch` and :func:`advance_batch` run one decision step of a batch of
agents, for controllers that decide in Python (on all cores, or on one: ``_serial``).
"""

import math

import numba as nb
import numpy as np

from trailtrack.dynamics.delay import delayed
from trailtrack.dynamics.rules import (
    INVALID,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    advance,
    clip_turn,
    crossing,
    flow_terms,
)
from trailtrack.flows.uniform import _sample as sample
from trailtrack.flows.uniform import _velocity as velocity
from trailtrack.swimmer.controllers import control
from trailtrack.swimmer.sensors import impair, reading_of, sensor_position
from trailtrack.swimmer.unicycle import arc_chord, wrap_angle


@nb.njit(inline="always")
def sense(params, data, x, y, cos_theta, sin_theta, t, offset, quantity, reading):
    """One sensor's reading of the field at a body's pose."""
    px, py = sensor_position(x, y, cos_theta, sin_theta, offset)
    g, gx, gy = sample(params, data, px, py, t, quantity)
    return reading_of(g, gx, gy, cos_theta, sin_theta, reading)


@nb.njit(cache=True, error_model="numpy")
def run_trial(
    i, has_velocity, params, data, x0, y0, heading0, t0, trial_id,
    s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
    code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
    history, readings, outcome, steps, elapsed, x_end, y_end, agreement, thrust,
):  # fmt: skip
    """Trial ``i``'s whole trajectory, its results written at ``i`` of the output arrays.

    ``history`` (depth, channels) and ``readings`` (channels,) are the trial's scratch (its
    delay line and its readings): the caller provides them, so that the same code runs in a
    CPU thread and in a GPU thread (:mod:`dynamics.rollout_cuda`).
    """
    channels = s_offset.size
    depth = history.shape[0]
    for row in range(depth):
        for c in range(channels):
            history[row, c] = 0.0
    x, y, theta, t = x0[i], y0[i], wrap_angle(heading0[i]), t0[i]
    y_prev, fraction = y, 1.0
    status, k, slot = RUNNING, 0, 0
    agree, push = 0.0, 0.0
    a_chord, chord, cos_half, sin_half = np.nan, 0.0, 1.0, 0.0
    cos_theta, sin_theta = math.cos(theta), math.sin(theta)
    while k < max_steps:
        valid = True
        for c in range(channels):
            s = sense(params, data, x, y, cos_theta, sin_theta, t, s_offset[c],
                      s_quantity[c], s_reading[c])
            valid = valid and math.isfinite(s)
            s = impair(s, s_threshold[c], s_noise[c], seed, trial_id[i], k, c)
            readings[c] = delayed(history, slot, k, c, s, s_delay[c])
        slot = slot + 1 if slot + 1 < depth else 0
        if not valid:
            status = INVALID
            break
        a = clip_turn(control(code, control_params, readings), omega)
        if a != a_chord:  # the arc's shape depends on the turn rate only
            chord, cos_half, sin_half = arc_chord(a, speed, dt)
            a_chord = a
        if has_velocity:
            _, v, vorticity = velocity(params, data, x, y, t)
            da, dp = flow_terms(v, vorticity, sin_theta, a, speed)
            agree += da * dt
            push += dp * dt
        y_prev = y
        x, y, theta, cos_theta, sin_theta, status, fraction = advance(
            x, y, theta, cos_theta, sin_theta, a, dt, chord, cos_half, sin_half, goal_x,
            xmin, xmax, ymin, ymax,
        )
        t += dt
        k += 1
        if status != RUNNING:
            break
    steps[i] = k
    if status == RUNNING:
        status = TIMEOUT
    outcome[i] = status
    if status == SUCCESS:
        elapsed[i] = (k - 1 + fraction) * dt
        y_end[i] = crossing(y_prev, y, fraction)
        x_end[i] = goal_x
    else:
        elapsed[i] = k * dt
        y_end[i] = y
        x_end[i] = x
    agreement[i] = agree
    thrust[i] = push


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rollout(
    has_velocity, params, data, x0, y0, heading0, t0, trial_id,
    s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
    code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
):  # fmt: skip
    """Every trial's whole trajectory (parallel over trials): per trial its outcome, decision
    steps, elapsed time, final (or crossing) point, and the flow terms' integrals."""
    n, channels = x0.size, s_offset.size
    depth = s_delay.max() + 1
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end = np.empty(n), np.empty(n), np.empty(n)
    agreement, thrust = np.zeros(n), np.zeros(n)
    for i in nb.prange(n):
        run_trial(
            i, has_velocity, params, data, x0, y0, heading0, t0, trial_id,
            s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
            code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax,
            seed, np.empty((depth, channels)), np.empty(channels),
            outcome, steps, elapsed, x_end, y_end, agreement, thrust,
        )  # fmt: skip
    return outcome, steps, elapsed, x_end, y_end, agreement, thrust



@nb.njit(inline="always")
def _sense_agent(params, data, x, y, cos_theta, sin_theta, t, trial_id, step, s_offset,
                 s_quantity, s_reading, s_threshold, s_noise, seed, i, raw, impaired):
    for c in range(s_offset.size):
        s = sense(params, data, x[i], y[i], cos_theta[i], sin_theta[i], t[i], s_offset[c],
                  s_quantity[c], s_reading[c])
        raw[i, c] = s
        impaired[i, c] = impair(s, s_threshold[c], s_noise[c], seed, trial_id[i], step[i], c)


@nb.njit(cache=True, parallel=True)
def sense_batch(params, data, x, y, cos_theta, sin_theta, t, trial_id, step, s_offset,
                s_quantity, s_reading, s_threshold, s_noise, seed):
    """The raw and impaired readings (n, channels) of a batch of agents."""
    raw, impaired = np.empty((x.size, s_offset.size)), np.empty((x.size, s_offset.size))
    for i in nb.prange(x.size):
        _sense_agent(params, data, x, y, cos_theta, sin_theta, t, trial_id, step, s_offset,
                     s_quantity, s_reading, s_threshold, s_noise, seed, i, raw, impaired)
    return raw, impaired


@nb.njit(cache=True)
def sense_batch_serial(params, data, x, y, cos_theta, sin_theta, t, trial_id, step, s_offset,
                       s_quantity, s_reading, s_threshold, s_noise, seed):
    """:func:`sense_batch` on one core."""
    raw, impaired = np.empty((x.size, s_offset.size)), np.empty((x.size, s_offset.size))
    for i in range(x.size):
        _sense_agent(params, data, x, y, cos_theta, sin_theta, t, trial_id, step, s_offset,
                     s_quantity, s_reading, s_threshold, s_noise, seed, i, raw, impaired)
    return raw, impaired


@nb.njit(inline="always")
def _advance_agent(has_velocity, params, data, x, y, theta, cos_theta, sin_theta, t,
                   turn_rate, speed, omega, dt, goal_x, xmin, xmax, ymin, ymax, i, out, status,
                   agree, push):
    a = clip_turn(turn_rate[i], omega)
    if has_velocity:
        _, v, vorticity = velocity(params, data, x[i], y[i], t[i])
        da, dp = flow_terms(v, vorticity, sin_theta[i], a, speed)
        agree[i] = da * dt
        push[i] = dp * dt
    chord, cos_half, sin_half = arc_chord(a, speed, dt)
    (out[0, i], out[1, i], out[2, i], out[3, i], out[4, i], status[i], out[5, i]) = advance(
        x[i], y[i], theta[i], cos_theta[i], sin_theta[i], a, dt, chord, cos_half, sin_half,
        goal_x, xmin, xmax, ymin, ymax)


@nb.njit(cache=True, parallel=True)
def advance_batch(has_velocity, params, data, x, y, theta, cos_theta, sin_theta, t, turn_rate,
                  speed, omega, dt, goal_x, xmin, xmax, ymin, ymax):
    """One decision step of a batch of agents turning at ``turn_rate``: their new poses
    (x, y, theta, cos, sin), status, the step's fraction, and the flow terms' increments."""
    n = x.size
    out, status = np.empty((6, n)), np.empty(n, np.int8)
    agree, push = np.zeros(n), np.zeros(n)
    for i in nb.prange(n):
        _advance_agent(has_velocity, params, data, x, y, theta, cos_theta, sin_theta, t,
                       turn_rate, speed, omega, dt, goal_x, xmin, xmax, ymin, ymax, i, out,
                       status, agree, push)
    return out[0], out[1], out[2], out[3], out[4], status, out[5], agree, push


@nb.njit(cache=True)
def advance_batch_serial(has_velocity, params, data, x, y, theta, cos_theta, sin_theta, t,
                         turn_rate, speed, omega, dt, goal_x, xmin, xmax, ymin, ymax):
    """:func:`advance_batch` on one core."""
    n = x.size
    out, status = np.empty((6, n)), np.empty(n, np.int8)
    agree, push = np.zeros(n), np.zeros(n)
    for i in range(n):
        _advance_agent(has_velocity, params, data, x, y, theta, cos_theta, sin_theta, t,
                       turn_rate, speed, omega, dt, goal_x, xmin, xmax, ymin, ymax, i, out,
                       status, agree, push)
    return out[0], out[1], out[2], out[3], out[4], status, out[5], agree, push
