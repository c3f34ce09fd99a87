"""The 3D evaluator's compiled rollout for one volume field: the template that
:func:`dynamics.evaluation3d.rollout_kernel_3d` binds to each field
(:func:`core.compiled.bound_module`).

The field's ``sample`` is imported under that name (here the 3D traveling wave's); each bound
copy imports its field's instead, so numba inlines it into the loop and caches the copy on disk.
"""

import math

import numba as nb
import numpy as np

from trailtrack.dynamics.evaluation3d import turn_constants, turn_move
from trailtrack.dynamics.rules import (
    INVALID,
    LEFT_DOMAIN,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    crossing,
    goal_rule,
)
from trailtrack.flows.volume import _wave_sample as sample
from trailtrack.swimmer.controllers import BRAITENBERG, control
from trailtrack.swimmer.unicycle import arc_chord, arc_move, wrap_angle


@nb.njit(cache=True, parallel=True, error_model="numpy")
def rollout(
    params, data, x0, y0, z0, theta0, psi0, t0, offset, quantity, control_params, speed, dt,
    max_steps, goal_x, xmin, xmax, ymin, ymax, zmin, zmax, paths,
):  # fmt: skip
    n, n_paths = x0.size, paths.shape[0]
    omega = control_params[0]
    cos_turn, sin_turn, chords = turn_constants(omega, speed, dt)
    outcome = np.full(n, TIMEOUT, np.int8)
    steps = np.zeros(n, np.int64)
    elapsed, x_end, y_end, z_end = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in nb.prange(n):
        x, y, z, t = x0[i], y0[i], z0[i], t0[i]
        psi = wrap_angle(psi0[i])  # as the 2D evaluator does the heading
        cos_theta, sin_theta = math.cos(theta0[i]), math.sin(theta0[i])
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        x_prev, y_prev, z_prev, fraction = x, y, z, 1.0
        status, k = RUNNING, 0
        a_chord, v_chord, chord, cos_half, sin_half = np.nan, np.nan, 0.0, 1.0, 0.0
        if i < n_paths:
            paths[i, 0, 0], paths[i, 0, 1], paths[i, 0, 2] = x, y, z
        while k < max_steps:
            tx, ty, tz = cos_psi * cos_theta, sin_psi * cos_theta, -sin_theta
            _, gx, gy, gz = sample(params, data, x + offset * tx, y + offset * ty,
                                   z + offset * tz, t, quantity)
            across = -sin_psi * gx + cos_psi * gy
            binormal = cos_psi * sin_theta * gx + sin_psi * sin_theta * gy + cos_theta * gz
            if not (math.isfinite(across) and math.isfinite(binormal)):
                status = INVALID
                break
            yaw = control(BRAITENBERG, control_params, across, 0.0)
            pitch = -control(BRAITENBERG, control_params, binormal, 0.0)
            x_prev, y_prev, z_prev = x, y, z
            if pitch == 0.0:  # a helix: the horizontal arc at the ground speed
                ground = speed * cos_theta
                if yaw != a_chord or ground != v_chord:
                    chord, cos_half, sin_half = arc_chord(yaw, ground, dt)
                    a_chord, v_chord = yaw, ground
                x, y, _, cos_psi, sin_psi = arc_move(x, y, 0.0, cos_psi, sin_psi, yaw, dt,
                                                     chord, cos_half, sin_half)
                z -= speed * sin_theta * dt
            else:
                x, y, z, cos_theta, sin_theta, cos_psi, sin_psi = turn_move(
                    x, y, z, cos_theta, sin_theta, cos_psi, sin_psi, pitch / omega,
                    yaw / omega, cos_turn, sin_turn, chords)
            t += dt
            k += 1
            if i < n_paths:
                paths[i, k, 0], paths[i, k, 1], paths[i, k, 2] = x, y, z
            if not zmin <= z <= zmax:
                status = LEFT_DOMAIN
                break
            status, fraction = goal_rule(x_prev, x, y, goal_x, xmin, xmax, ymin, ymax)
            if status != RUNNING:
                break
        steps[i] = k
        outcome[i] = TIMEOUT if status == RUNNING else status
        if status == SUCCESS:
            elapsed[i] = (k - 1 + fraction) * dt
            x_end[i] = goal_x
            y_end[i] = crossing(y_prev, y, fraction)
            z_end[i] = crossing(z_prev, z, fraction)
        else:
            elapsed[i] = k * dt
            x_end[i], y_end[i], z_end[i] = x, y, z
    return outcome, steps, elapsed, x_end, y_end, z_end

