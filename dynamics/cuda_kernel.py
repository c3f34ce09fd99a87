"""The CUDA kernel of :mod:`dynamics.rollout_cuda` (imported only when a GPU run is asked for:
it imports numba's CUDA target, which the simulator replaces by name in this module)."""

import functools
from collections.abc import Callable

from numba import cuda


@functools.cache
def rollout_kernel(run_trial: Callable):
    """The CUDA kernel around ``run_trial`` (one bound kernel module's): thread ``i`` runs
    trial ``i``."""

    @cuda.jit
    def rollout(has_velocity, field, start, sensors, rule, speed, omega, dt, max_steps,
                geometry, seed, scratch, out):  # fmt: skip
        i = cuda.grid(1)
        if i < start[0].size:
            params, data = field
            x0, y0, heading0, t0, trial_id = start
            s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay = sensors
            code, control_params = rule
            goal_x, xmin, xmax, ymin, ymax = geometry
            history, readings = scratch
            outcome, steps, elapsed, x_end, y_end, agreement, thrust = out
            run_trial(
                i, has_velocity, params, data, x0, y0, heading0, t0, trial_id,
                s_offset, s_quantity, s_reading, s_threshold, s_noise, s_delay,
                code, control_params, speed, omega, dt, max_steps, goal_x, xmin, xmax, ymin,
                ymax, seed, history[i], readings[i],
                outcome, steps, elapsed, x_end, y_end, agreement, thrust,
            )  # fmt: skip

    return rollout
