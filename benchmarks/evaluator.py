"""Benchmark: the full 76,500-trial protocol, compiled kernel against plain baselines.

Case ``wave``: the traveling wave, against a plain vectorized-numpy rollout of the same swimmers.
Case ``wake``: a gridded wake file, against the same numpy rollout sampling the wake with
``scipy.interpolate.RegularGridInterpolator`` (trilinear in (t, y, x), the same interpolant; the
transverse gradient by a central difference across the body). Both baselines are measured in
the same run, and on the CPU so is the one-trial-at-a-time kernel (what the lane kernel is
measured against, and what a GPU thread runs). One JSON line per case: agent-steps per second
of each, their ratios, and the machine with its load (``--other-jobs N`` runs N busy processes
beside the measurement, to see how the threads fare on a loaded machine).

    python benchmarks/evaluator.py [--case wave|wake|all] [--wake FILE] [--threads 1]
                                   [--device cpu|cuda] [--other-jobs 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager

import numba
import numpy as np
from machine import machine
from scipy.interpolate import RegularGridInterpolator

from trailtrack.core.compiled import bound_module
from trailtrack.dynamics.evaluation import _prepare, evaluate
from trailtrack.dynamics.protocol import Trials, protocol_trials
from trailtrack.dynamics.rules import field_geometry
from trailtrack.flows import Field, GriddedWake, TravelingWave
from trailtrack.swimmer import Sensor, Swimmer, make_swimmer

Reading = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
FlowAt = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def wave_reading(wave: TravelingWave, offset: float) -> Reading:
    """Transverse gradient of the wave at the sensor, from the field's value and gradient."""
    k, c, amplitude = 2.0 * np.pi / wave.wavelength, wave.wavelength * wave.frequency, \
        wave.amplitude

    def read(x, y, cos_t, sin_t, t):
        phase = k * (x + offset * cos_t + c * t)
        _, gx, gy = amplitude * np.cos(phase), -amplitude * k * np.sin(phase), np.zeros_like(x)
        return -sin_t * gx + cos_t * gy

    return read


def wake_interpolator(wake: GriddedWake) -> Callable[[np.ndarray, np.ndarray, np.ndarray],
                                                       np.ndarray]:
    """(u, v, vorticity) at points and times, by RegularGridInterpolator over (t, y, x)."""
    frames = np.stack([wake.fields[k] for k in ("u", "v", "vorticity")], axis=-1)
    frames = np.concatenate([frames, frames[:1]]).astype(np.float64)  # close the cycle
    times = np.append(wake.t, wake.t[0] + wake.cycle)
    interpolate = RegularGridInterpolator((times, wake.y, wake.x), frames)
    lo, hi = np.array([wake.y[0], wake.x[0]]), np.array([wake.y[-1], wake.x[-1]])

    def at(x, y, t):
        tt = wake.t[0] + np.mod(t - wake.t[0], wake.cycle)
        return interpolate(np.column_stack([tt, np.clip(np.column_stack([y, x]), lo, hi)]))

    return at


def wake_reading(wake: GriddedWake, offset: float, h: float = 1e-4) -> tuple[Reading, FlowAt]:
    """Transverse gradient of the flow speed at the sensor, by a central difference across the
    body, and the flow (v, vorticity) at the agent, both by RegularGridInterpolator."""
    at = wake_interpolator(wake)

    def speed(x, y, t):
        uvw = at(x, y, t)
        return np.hypot(uvw[:, 0], uvw[:, 1])

    def read(x, y, cos_t, sin_t, t):
        sx, sy = x + offset * cos_t, y + offset * sin_t
        return (speed(sx - h * sin_t, sy + h * cos_t, t)
                - speed(sx + h * sin_t, sy - h * cos_t, t)) / (2 * h)

    def flow(x, y, t):
        uvw = at(x, y, t)
        return uvw[:, 1], uvw[:, 2]

    return read, flow


def numpy_rollout(field: Field, trials: Trials, read: Reading, flow: FlowAt | None,
                  sign: float, omega: float, speed: float, dt: float, max_steps: int,
                  threshold: float = 0.0) -> tuple[np.ndarray, int]:
    """The rollout as plain vectorized numpy over the active agents.

    Step for step it does what the kernel does for a Braitenberg swimmer: take the reading,
    apply the detection threshold (0 here), check the reading is finite, clip the turn rate,
    move along the exact arc, wrap the heading, stop on leaving the domain or reaching the
    source, and record the arrival time (goal crossing interpolated within the step), the
    terminal lateral offset and, given the ``flow``, the flow-agreement and thrust integrals.
    Returns the arrival times (NaN: failed) and the agent-steps.
    """
    xmin, xmax, ymin, ymax = field.bounds.as_tuple()
    goal = field.source[0]
    x, y = trials.x.copy(), trials.y.copy()
    theta, t = np.mod(trials.heading + np.pi, 2.0 * np.pi) - np.pi, trials.phase.copy()
    index = np.arange(x.size)
    arrival = np.full(x.size, np.nan)
    terminal_y = np.full(x.size, np.nan)
    agreement, thrust = np.zeros(x.size), np.zeros(x.size)
    agent_steps = 0
    for step in range(max_steps):
        if not index.size:
            break
        agent_steps += index.size
        reading = read(x, y, np.cos(theta), np.sin(theta), t)
        if not np.isfinite(reading).all():
            raise FloatingPointError("the field returned NaN")
        reading = np.where(np.abs(reading) < threshold, 0.0, reading)
        a = np.clip(sign * omega * np.sign(reading), -omega, omega)
        if flow is not None:
            v, vorticity = flow(x, y, t)
            agreement[index] += a * vorticity * dt
            thrust[index] += (speed * np.sin(theta) - v) ** 2 * dt
        half = 0.5 * a * dt
        chord = speed * dt * np.sinc(half / np.pi)
        x_new = x + chord * np.cos(theta + half)
        y_new = y + chord * np.sin(theta + half)
        theta = np.mod(theta + 2.0 * half + np.pi, 2.0 * np.pi) - np.pi
        t = t + dt
        inside = (x_new >= xmin) & (x_new <= xmax) & (y_new >= ymin) & (y_new <= ymax)
        arrived = inside & (x_new >= goal)
        fraction = (goal - x[arrived]) / (x_new[arrived] - x[arrived])
        arrival[index[arrived]] = (step + fraction) * dt
        terminal_y[index[arrived]] = y[arrived] + fraction * (y_new[arrived] - y[arrived])
        keep = inside & ~arrived
        index, x, y, theta, t = index[keep], x_new[keep], y_new[keep], theta[keep], t[keep]
    return arrival, agent_steps


def per_trial_rate(field: Field, swimmer: Swimmer, trials: Trials, repeat: int) -> float:
    """Agent-steps per second of the one-trial-at-a-time kernel (fastest of ``repeat``)."""
    step, max_steps, table = _prepare(field, swimmer, trials, 0.05, 200.0)
    k, rule = field.kernel, swimmer.controller
    kernels = bound_module("trailtrack.dynamics.rollout_kernels", sample=k.sample,
                           velocity=k.velocity)
    arguments = (field.has_velocity, k.params, k.data, trials.x, trials.y, trials.heading,
                 trials.phase, trials.trial_id, table.offset, table.quantity, table.reading,
                 table.threshold, table.noise, table.delay_steps, rule.code, rule.params,
                 swimmer.speed, swimmer.omega, step, max_steps, *field_geometry(field), 0)
    best = np.inf
    for _ in range(repeat + 1):  # the first compiles or loads the kernel
        start = time.perf_counter()
        steps = kernels.rollout_per_trial(*arguments)[1]
        best = min(best, time.perf_counter() - start)
    return int(steps.sum()) / best


def measure(case: str, field: Field, read: Reading, flow: FlowAt | None, quantity: str, args,
            baseline_repeat: int) -> dict:
    """The kernel, the per-trial kernel (CPU) and the baseline on the full protocol; the
    fastest of several runs of each."""
    trials = protocol_trials(field)
    offset = args.offset * (field.wavelength if args.offset_units == "lambda" else 1.0)
    swimmer = make_swimmer(args.strategy, Sensor(quantity, "transverse", offset),
                           omega=args.omega, speed=args.speed)
    runs = [evaluate(field, swimmer, trials, progress=False, device=args.device)
            for _ in range(args.repeat)]
    result = min(runs, key=lambda r: r.wall_time_s)
    sign = 1.0 if args.strategy == "excitatory" else -1.0
    dt = 0.05 * field.period
    baseline_s, baseline = np.inf, None
    for _ in range(baseline_repeat):
        start = time.perf_counter()
        baseline = numpy_rollout(field, trials, read, flow, sign, args.omega, args.speed, dt,
                                 4000)
        baseline_s = min(baseline_s, time.perf_counter() - start)
    arrival, baseline_steps = baseline
    kernel_rate = result.agent_steps / result.wall_time_s
    baseline_rate = baseline_steps / baseline_s
    figures = {
        "case": case,
        "field": field.describe()["name"],
        "sensor": f"transverse {quantity} at l = {offset:+.4g} L",
        "strategy": args.strategy,
        "n_trials": len(trials),
        "device": args.device,
        "threads": args.threads,
        "other_jobs": args.other_jobs,
        "kernel": {"wall_time_s": round(result.wall_time_s, 3),
                   "compile_s": round(runs[0].compile_s, 3),
                   "agent_steps": result.agent_steps,
                   "agent_steps_per_s": round(kernel_rate),
                   "success_rate": result.success_rate},
        "baseline": {"kind": "numpy" if case == "wave" else "numpy + RegularGridInterpolator",
                     "wall_time_s": round(baseline_s, 3),
                     "agent_steps": baseline_steps,
                     "agent_steps_per_s": round(baseline_rate),
                     "success_rate": float(np.isfinite(arrival).mean())},
        "speedup": round(kernel_rate / baseline_rate, 2),
    }
    if args.device == "cpu":
        per_trial = per_trial_rate(field, swimmer, trials, args.repeat)
        figures["per_trial_kernel"] = {"agent_steps_per_s": round(per_trial)}
        figures["speedup_over_per_trial"] = round(kernel_rate / per_trial, 2)
    else:
        from numba import cuda

        figures["gpu"] = cuda.get_current_device().name.decode()
    return figures


@contextmanager
def other_jobs(count: int):
    """``count`` busy processes (a tight Python loop each) for the duration; each also ends
    when this process does, however it ends."""
    loop = f"import os\nwhile os.getppid() == {os.getpid()}: pass"
    jobs = [subprocess.Popen([sys.executable, "-c", loop]) for _ in range(count)]
    try:
        time.sleep(0.5 if jobs else 0.0)
        yield
    finally:
        for job in jobs:
            job.kill()
            job.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="all", choices=["wave", "wake", "all"])
    parser.add_argument("--wake", default=None,
                        help="wake file for the 'wake' case [default: the shipped default wake]")
    parser.add_argument("--strategy", default="excitatory", choices=["excitatory", "inhibitory"])
    parser.add_argument("--offset", type=float, default=-0.25, help="sensor offset l")
    parser.add_argument("--offset-units", default="lambda", choices=["L", "lambda"])
    parser.add_argument("--omega", type=float, default=3.0, help="turn rate Omega (U/L)")
    parser.add_argument("--speed", type=float, default=0.25, help="swimming speed V (U)")
    parser.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--other-jobs", type=int, default=0,
                        help="busy processes to run beside the measurement")
    parser.add_argument("--repeat", type=int, default=3, help="kernel runs; the fastest counts")
    parser.add_argument("--wake-baseline-repeat", type=int, default=1,
                        help="runs of the (slow) RegularGridInterpolator baseline")
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    cases = []
    if args.case in ("wave", "all"):
        wave = TravelingWave()
        offset = args.offset * (wave.wavelength if args.offset_units == "lambda" else 1.0)
        cases.append(("wave", wave, wave_reading(wave, offset), None, args.repeat))
    if args.case in ("wake", "all"):
        from trailtrack.flows.catalogue import DEFAULT_WAKE, open_wake

        wake = open_wake(args.wake or DEFAULT_WAKE)
        offset = args.offset * (wake.wavelength if args.offset_units == "lambda" else 1.0)
        read, flow = wake_reading(wake, offset)
        cases.append(("wake", wake, read, flow, args.wake_baseline_repeat))
    for case, field, read, flow, repeat in cases:
        with other_jobs(args.other_jobs):
            figures = measure(case, field, read, flow, "speed", args, repeat)
            print(json.dumps({"benchmark": "evaluator, full 76,500-trial protocol", **figures,
                              "machine": machine()}), flush=True)


if __name__ == "__main__":
    main()
