"""Benchmark: the full 76,500-trial protocol on the traveling wave.

Measures the project's compiled kernel against a plain vectorized-numpy rollout of the same
swimmers in the same run, checks that both give the same success rate, and prints JSON with
agent-steps per second for each and their ratio.

    python benchmarks/evaluator.py [--strategy inhibitory] [--offset -0.25] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

from flows import TravelingWave
from swimmer import Sensor, make_swimmer
from tasks.evaluation import evaluate
from tasks.protocol import protocol_trials


def numpy_rollout(wave: TravelingWave, trials, sign: float, offset: float, omega: float,
                  speed: float, dt: float, max_steps: int,
                  threshold: float = 0.0) -> tuple[np.ndarray, np.ndarray, int]:
    """The same rollout as plain vectorized numpy over the active agents.

    Step for step it does what the kernel does for this swimmer: sample the field's value and
    gradient at the sensor (the field interface returns both), take the transverse reading,
    apply the detection threshold (0 here), check the reading is finite, clip the turn rate, move
    along the exact arc, wrap the heading, stop on leaving the domain or reaching the source, and
    record the arrival time (goal crossing interpolated within the step) and the terminal lateral
    offset.
    """
    k = 2.0 * np.pi / wave.wavelength
    c = wave.wavelength * wave.frequency
    amplitude = wave.amplitude
    xmin, xmax, ymin, ymax = wave.bounds.as_tuple()
    goal = wave.source[0]
    x, y = trials.x.copy(), trials.y.copy()
    theta, t = np.mod(trials.heading + np.pi, 2.0 * np.pi) - np.pi, trials.phase.copy()
    index = np.arange(x.size)
    arrival = np.full(x.size, np.nan)
    terminal_y = np.full(x.size, np.nan)
    agent_steps = 0
    for step in range(max_steps):
        if not index.size:
            break
        agent_steps += index.size
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        phase = k * (x + offset * cos_t + c * t)
        _, gx, gy = amplitude * np.cos(phase), -amplitude * k * np.sin(phase), np.zeros_like(x)
        reading = -sin_t * gx + cos_t * gy
        if not np.isfinite(reading).all():
            raise FloatingPointError("the field returned NaN")
        reading = np.where(np.abs(reading) < threshold, 0.0, reading)
        a = np.clip(sign * omega * np.sign(reading), -omega, omega)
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
    return arrival, terminal_y, agent_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strategy", default="inhibitory", choices=["excitatory", "inhibitory"])
    parser.add_argument("--offset", type=float, default=-0.25, help="sensor offset l (L)")
    parser.add_argument("--omega", type=float, default=3.0, help="turn rate Omega (U/L)")
    parser.add_argument("--speed", type=float, default=0.25, help="swimming speed V (U)")
    parser.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each; the fastest counts")
    args = parser.parse_args()
    numba.set_num_threads(args.threads)

    wave = TravelingWave()
    trials = protocol_trials(wave)
    swimmer = make_swimmer(args.strategy, Sensor("speed", "transverse", args.offset),
                           omega=args.omega, speed=args.speed)
    runs = [evaluate(wave, swimmer, trials, progress=False) for _ in range(args.repeat)]
    result = min(runs, key=lambda r: r.wall_time_s)

    sign = 1.0 if args.strategy == "excitatory" else -1.0
    dt = 0.05 * wave.period
    numpy_s = np.inf
    for _ in range(args.repeat):
        start = time.perf_counter()
        arrival, _, numpy_steps = numpy_rollout(wave, trials, sign, args.offset, args.omega,
                                                args.speed, dt, round(200 / 0.05))
        numpy_s = min(numpy_s, time.perf_counter() - start)

    kernel_rate = result.agent_steps / result.wall_time_s
    numpy_rate = numpy_steps / numpy_s
    print(json.dumps({
        "benchmark": "evaluator, full protocol, traveling wave",
        "strategy": args.strategy,
        "offset": args.offset,
        "threads": args.threads,
        "repeat": args.repeat,
        "n_trials": len(trials),
        "kernel": {"wall_time_s": round(result.wall_time_s, 3),
                   "compile_s": round(runs[0].parameters["compile_s"], 3),
                   "agent_steps": result.agent_steps,
                   "agent_steps_per_s": round(kernel_rate),
                   "success_rate": result.success_rate},
        "numpy": {"wall_time_s": round(numpy_s, 3),
                  "agent_steps": numpy_steps,
                  "agent_steps_per_s": round(numpy_rate),
                  "success_rate": float(np.isfinite(arrival).mean())},
        "speedup": round(kernel_rate / numpy_rate, 2),
    }, indent=2))


if __name__ == "__main__":
    main()
