"""The evaluator's compiled kernels for one field: the template that
:func:`dynamics.evaluation.rollout_kernels` binds to each field
(:func:`core.compiled.bound_module`).

The field's functions are imported under the names ``sample`` and ``velocity`` (here the
uniform flow's); each bound copy imports its field's instead, so numba inlines them into the
loops and caches the copy on disk. :func:`rollout` runs every trial's whole trajectory, 16 trials
at a time per core in vector instructions (docs/notes/evaluator.md); :func:`rollout_per_trial`
gives the same numbers one trial at a time (:func:`run_trial`, also what a GPU thread runs);
:func:`sense_batch` and :func:`advance_batch` run one decision step of a batch of agents, for
controllers that decide in Python (on all cores, or on one: ``_serial``).
"""

import math

import numba as nb
import numpy as np

from trailtrack.core.atomic import fetch_add
from trailtrack.core.selection import clamp
from trailtrack.core.stack import reserve
from trailtrack.dynamics.delay import delayed
from trailtrack.dynamics.rules import (
    INVALID,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    advance,
    clip_turn,
    flow_terms,
    goal_fraction,
    goal_status,
    trial_end,
)
from trailtrack.flows.uniform import _sample as sample
from trailtrack.flows.uniform import _velocity as velocity
from trailtrack.swimmer.controllers import control, turn_levels
from trailtrack.swimmer.network import BLOCK, MAX_INPUTS, block_means, compressed, policy_parts
from trailtrack.swimmer.sensors import detected, impair, noisy, reading_of, sensor_position
from trailtrack.swimmer.unicycle import arc_chord, arc_move, wrap_angle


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
    delay line and its readings), uninitialised: the caller provides them, so that the same code
    runs in a CPU thread and in a GPU thread (:mod:`dynamics.rollout_cuda`). The delay line
    reads a row only ``lag`` steps after writing it (:func:`dynamics.delay.delayed`).
    """
    channels = s_offset.size
    depth = history.shape[0]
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
        a = clip_turn(control(code, control_params, readings[0],
                              readings[1] if channels > 1 else 0.0), omega)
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
    outcome[i], elapsed[i], x_end[i], y_end[i] = trial_end(status, k, fraction, dt, x, y, y_prev,
                                                           goal_x)
    agreement[i] = agree
    thrust[i] = push


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rollout_per_trial(
    has_velocity, params, data, x0, y0, heading0, t0, trial_id,
    s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
    code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
):  # fmt: skip
    """Every trial's whole trajectory, one trial at a time on each core (:func:`run_trial`):
    per trial its outcome, decision steps, elapsed time, final (or crossing) point, and the
    flow terms' integrals. :func:`rollout` returns the same, several trials at once; a
    trained actor (code ``POLICY``) runs there only."""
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


LANES = 16
"""Trials one core advances together in :func:`rollout`: four AVX2 vectors of float64."""
CHUNK = 256
"""Trials per share of :func:`rollout`'s work: each thread takes the next share as it finishes
one (an atomic count), so a slower or busier core takes fewer; no barrier between steps."""
TAKERS = 256
"""Iterations of :func:`rollout`'s parallel loop, at least the threads numba may run: each
takes shares until none is left (the first on each thread does the work)."""
_ROWS = 18
(_X, _Y, _THETA, _COS, _SIN, _T, _X_PREV, _Y_PREV, _STATUS, _STEP, _AGREE, _PUSH, _TURN,
 _VALID, _ARC_TURN, _ARC_CHORD, _ARC_COS, _ARC_SIN) = (row * LANES for row in range(_ROWS))
"""The lanes' state: one row of LANES values each, all in one array, so that the compiler sees
the rows at fixed distances apart and vectorises the loops over lanes without runtime checks."""
_STATE, _READINGS = _ROWS * LANES, MAX_INPUTS * LANES


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rollout(
    has_velocity, params, data, x0, y0, heading0, t0, trial_id,
    s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
    code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
):  # fmt: skip
    """What :func:`rollout_per_trial` returns, trial for trial the same numbers, computed
    :data:`LANES` trials at a time on each core: every step of every lane is the same
    arithmetic, in loops over lanes that the compiler turns into vector instructions; the
    rules' codes (a trained actor runs in :func:`rollout_policy`)."""
    n = x0.size
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end = np.empty(n), np.empty(n), np.empty(n)
    agreement, thrust = np.zeros(n), np.zeros(n)
    shares, taken = (n + CHUNK - 1) // CHUNK, np.zeros(1, np.int64)
    for _ in nb.prange(TAKERS):
        share = fetch_add(taken, 1)
        while share < shares:
            _lanes(
                share * CHUNK, min(n, (share + 1) * CHUNK), has_velocity, params, data, x0,
                y0, heading0, t0, trial_id, s_offset, s_quantity, s_reading, s_threshold,
                s_noise, s_delay, code, control_params, speed, omega, dt, max_steps, goal_x,
                xmin, xmax, ymin, ymax, seed, outcome, steps, elapsed, x_end, y_end, agreement,
                thrust,
            )  # fmt: skip
            share = fetch_add(taken, 1)
    return outcome, steps, elapsed, x_end, y_end, agreement, thrust


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rollout_policy(
    has_velocity, params, data, x0, y0, heading0, t0, trial_id,
    s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
    code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
):  # fmt: skip
    """:func:`rollout` for a trained actor (``code`` ``POLICY``,
    :func:`swimmer.network.policy_params`), which decides for all lanes at once as
    :func:`swimmer.network.actor_means` decides for a batch: compiled only when a policy
    runs."""
    n = x0.size
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end = np.empty(n), np.empty(n), np.empty(n)
    agreement, thrust = np.zeros(n), np.zeros(n)
    shares, taken = (n + CHUNK - 1) // CHUNK, np.zeros(1, np.int64)
    for _ in nb.prange(TAKERS):
        share = fetch_add(taken, 1)
        while share < shares:
            _policy_lanes(
                share * CHUNK, min(n, (share + 1) * CHUNK), has_velocity, params, data, x0,
                y0, heading0, t0, trial_id, s_offset, s_quantity, s_reading, s_threshold,
                s_noise, s_delay, code, control_params, speed, omega, dt, max_steps, goal_x,
                xmin, xmax, ymin, ymax, seed, outcome, steps, elapsed, x_end, y_end, agreement,
                thrust,
            )  # fmt: skip
            share = fetch_add(taken, 1)
    return outcome, steps, elapsed, x_end, y_end, agreement, thrust


@nb.njit(inline="always")
def _start(lanes, j, i, x0, y0, heading0, t0):
    """Lane ``j`` takes up trial ``i`` (as :func:`run_trial` starts it)."""
    theta = wrap_angle(heading0[i])
    lanes[_X + j], lanes[_Y + j], lanes[_THETA + j], lanes[_T + j] = x0[i], y0[i], theta, t0[i]
    lanes[_COS + j], lanes[_SIN + j] = math.cos(theta), math.sin(theta)
    lanes[_X_PREV + j], lanes[_Y_PREV + j], lanes[_STATUS + j] = x0[i], y0[i], RUNNING
    lanes[_STEP + j], lanes[_AGREE + j], lanes[_PUSH + j] = 0.0, 0.0, 0.0


@nb.njit(inline="always", error_model="numpy")
def _move(lanes, j, chord, cos_half, sin_half, dt, max_steps, goal_x, xmin, xmax, ymin, ymax):
    """Lane ``j``'s step along its arc (:func:`dynamics.rules.advance`, the crossing point left
    to the end of the trial), kept only if it is running and read finite values."""
    x, y, theta, t = lanes[_X + j], lanes[_Y + j], lanes[_THETA + j], lanes[_T + j]
    cos_theta, sin_theta, a = lanes[_COS + j], lanes[_SIN + j], lanes[_TURN + j]
    x_new, y_new, theta_new, cos_new, sin_new = arc_move(
        x, y, theta, cos_theta, sin_theta, a, dt, chord, cos_half, sin_half)
    status = goal_status(x_new, y_new, goal_x, xmin, xmax, ymin, ymax)
    step = lanes[_STEP + j] + 1.0
    if status == RUNNING and step >= max_steps:
        status = TIMEOUT
    running = lanes[_STATUS + j] == RUNNING
    moves = running and lanes[_VALID + j] != 0.0
    lanes[_X_PREV + j] = x if moves else lanes[_X_PREV + j]
    lanes[_Y_PREV + j] = y if moves else lanes[_Y_PREV + j]
    lanes[_X + j] = x_new if moves else x
    lanes[_Y + j] = y_new if moves else y
    lanes[_THETA + j] = theta_new if moves else theta
    lanes[_COS + j] = cos_new if moves else cos_theta
    lanes[_SIN + j] = sin_new if moves else sin_theta
    lanes[_T + j] = t + dt if moves else t
    lanes[_STEP + j] = step if moves else lanes[_STEP + j]
    lanes[_STATUS + j] = status if moves else (INVALID if running else lanes[_STATUS + j])


@nb.njit(inline="always")
def _retire(lanes, j, i, dt, goal_x, outcome, steps, elapsed, x_end, y_end, agreement, thrust):
    """Lane ``j``'s ended trial ``i``: its results written at ``i`` (as :func:`run_trial`)."""
    steps[i], status = int(lanes[_STEP + j]), int(lanes[_STATUS + j])
    x, y = lanes[_X + j], lanes[_Y + j]
    fraction = goal_fraction(lanes[_X_PREV + j], x, goal_x) if status == SUCCESS else 1.0
    outcome[i], elapsed[i], x_end[i], y_end[i] = trial_end(status, steps[i], fraction, dt, x, y,
                                                           lanes[_Y_PREV + j], goal_x)
    agreement[i], thrust[i] = lanes[_AGREE + j], lanes[_PUSH + j]


@nb.njit(inline="always")
def _policy_turns(lanes, readings, channels, inputs, means, p_omega, hold, scale, squash, sizes,
                  flat, omega):
    """Every lane's turn rate from a trained actor: its mean action times its Omega, 0 where
    all its readings are 0 and it ``hold``s."""
    for lo in range(0, LANES, BLOCK):
        for c in range(channels):
            for j in range(BLOCK):
                inputs[c, j] = compressed(readings[c * LANES + lo + j], scale)
        block_means(inputs, flat, sizes, squash, means)
        for j in range(BLOCK):
            blank = hold
            for c in range(channels):
                blank = blank and readings[c * LANES + lo + j] == 0.0
            turn = p_omega * clamp(np.float64(means[j]), -1.0, 1.0)
            lanes[_TURN + lo + j] = 0.0 if blank else clip_turn(turn, omega)


@nb.njit(inline="always", error_model="numpy")
def _add_flow_terms(lanes, params, data, speed, dt):
    """The flow terms of every lane's step, added where it runs and read finite values."""
    for j in range(LANES):
        _, v, vorticity = velocity(params, data, lanes[_X + j], lanes[_Y + j], lanes[_T + j])
        da, dp = flow_terms(v, vorticity, lanes[_SIN + j], lanes[_TURN + j], speed)
        counts = lanes[_STATUS + j] == RUNNING and lanes[_VALID + j] != 0.0
        lanes[_AGREE + j] += da * dt if counts else 0.0
        lanes[_PUSH + j] += dp * dt if counts else 0.0


@nb.njit(inline="always", error_model="numpy")
def _sense_lanes(lanes, readings, params, data, s_offset, s_quantity, s_reading, s_threshold,
                 s_noise, seed, trial_id, trial):
    """Every lane's readings of every channel, impaired; a lane that reads a value that is not
    finite is marked invalid."""
    for j in range(LANES):
        lanes[_VALID + j] = 1.0
    for c in range(s_offset.size):
        row = c * LANES
        offset, quantity, reading = s_offset[c], s_quantity[c], s_reading[c]
        threshold, noise = s_threshold[c], s_noise[c]
        first = threshold if noise == 0.0 else 0.0  # with noise, the threshold comes after
        for j in range(LANES):
            s = sense(params, data, lanes[_X + j], lanes[_Y + j], lanes[_COS + j],
                      lanes[_SIN + j], lanes[_T + j], offset, quantity, reading)
            lanes[_VALID + j] = lanes[_VALID + j] if math.isfinite(s) else 0.0
            readings[row + j] = detected(s, first)
        if noise > 0.0:
            for j in range(LANES):
                readings[row + j] = detected(noisy(
                    readings[row + j], noise, seed, trial_id[max(trial[j], 0)],
                    int(lanes[_STEP + j]), c), threshold)


def _lanes_for(policy: bool):
    """The lanes' loop for the rules (``policy`` false) or for a trained actor: numba prunes the
    other's branch as it compiles (a rule's rollout compiles no network). Each has a name of its
    own: numba names compiled code by qualified name and a count kept per process, so closures
    of one name cached by two processes may share a symbol, and one run in the other's place."""

    def lanes_of(
        lo, hi, has_velocity, params, data, x0, y0, heading0, t0, trial_id,
        s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
        code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin, ymax, seed,
        outcome, steps, elapsed, x_end, y_end, agreement, thrust,
    ):  # fmt: skip
        """Trials ``lo`` to ``hi`` through LANES lanes; a lane whose trial ends takes up the next.

        The lanes' state and readings are on the stack (:mod:`core.stack`): so the compiler knows
        them apart from the field's arrays, and vectorises a gridded field's sampling too."""
        channels, depth = s_offset.size, s_delay.max() + 1
        lanes = nb.carray(reserve(_STATE, np.float64), (_STATE,))
        readings = nb.carray(reserve(_READINGS, np.float64), (_READINGS,))
        lanes[:] = 0.0
        readings[:] = 0.0  # row c: channel c (the rules read two at most; the second 0 if unused)
        if policy:
            p_omega, hold, scale, squash, sizes, flat = policy_parts(control_params)
            inputs = np.zeros((channels, BLOCK), np.float32)
            means = np.zeros(BLOCK, np.float32)
        history = np.zeros((LANES, depth, channels))
        slot = np.zeros(LANES, np.int64)
        trial = np.full(LANES, -1, np.int64)
        for j in range(LANES):
            lanes[_STATUS + j] = TIMEOUT  # empty: not running
            lanes[_ARC_TURN + j] = np.nan  # no arc yet
        # the three turn rates of a three-level rule and their arcs, as run_trial computes them
        a_low = clip_turn(control(code, control_params, -1.0, 0.0), omega)
        a_mid = clip_turn(control(code, control_params, 0.0, 0.0), omega)
        a_high = clip_turn(control(code, control_params, 1.0, 0.0), omega)
        chord_low, cos_low, sin_low = arc_chord(a_low, speed, dt)
        chord_mid, cos_mid, sin_mid = arc_chord(a_mid, speed, dt)
        chord_high, cos_high, sin_high = arc_chord(a_high, speed, dt)
        levels = turn_levels(code)
        following, ended = lo, LANES
        while True:
            if ended:
                for j in range(LANES):  # retire ended trials, start the next ones
                    if lanes[_STATUS + j] == RUNNING:
                        continue
                    if trial[j] >= 0:
                        _retire(lanes, j, trial[j], dt, goal_x, outcome, steps, elapsed, x_end,
                                y_end, agreement, thrust)
                        trial[j] = -1
                    if following < hi:  # its delay line is read only lag steps after a write
                        _start(lanes, j, following, x0, y0, heading0, t0)
                        trial[j] = following
                        following += 1
                if trial.max() < 0:
                    break
            _sense_lanes(lanes, readings, params, data, s_offset, s_quantity, s_reading,
                         s_threshold, s_noise, seed, trial_id, trial)
            if depth > 1:
                for j in range(LANES):
                    k = int(lanes[_STEP + j])
                    for c in range(channels):
                        readings[c * LANES + j] = delayed(history[j], slot[j], k, c,
                                                          readings[c * LANES + j], s_delay[c])
                    slot[j] = slot[j] + 1 if slot[j] + 1 < depth else 0
            if policy:
                _policy_turns(lanes, readings, channels, inputs, means, p_omega, hold, scale,
                              squash, sizes, flat, omega)
            else:
                for j in range(LANES):
                    lanes[_TURN + j] = clip_turn(control(code, control_params, readings[j],
                                                         readings[LANES + j]), omega)
            if has_velocity:
                _add_flow_terms(lanes, params, data, speed, dt)
            if levels:
                for j in range(LANES):
                    a = lanes[_TURN + j]
                    high, low = a == a_high, a == a_low
                    _move(lanes, j,
                          chord_high if high else (chord_low if low else chord_mid),
                          cos_high if high else (cos_low if low else cos_mid),
                          sin_high if high else (sin_low if low else sin_mid),
                          dt, max_steps, goal_x, xmin, xmax, ymin, ymax)
            else:  # each lane keeps its last arc, computed anew when its turn rate changes
                for j in range(LANES):
                    a = lanes[_TURN + j]
                    if a != lanes[_ARC_TURN + j]:
                        lanes[_ARC_CHORD + j], lanes[_ARC_COS + j], lanes[_ARC_SIN + j] = \
                            arc_chord(a, speed, dt)
                        lanes[_ARC_TURN + j] = a
                for j in range(LANES):
                    _move(lanes, j, lanes[_ARC_CHORD + j], lanes[_ARC_COS + j],
                          lanes[_ARC_SIN + j], dt, max_steps, goal_x, xmin, xmax, ymin, ymax)
            ended = 0
            for j in range(LANES):
                ended += lanes[_STATUS + j] != RUNNING and trial[j] >= 0

    lanes_of.__name__ = name = "policy_lanes" if policy else "rule_lanes"
    lanes_of.__qualname__ = f"{_lanes_for.__qualname__}.<locals>.{name}"
    return nb.njit(error_model="numpy")(lanes_of)


_lanes = _lanes_for(False)
_policy_lanes = _lanes_for(True)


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
