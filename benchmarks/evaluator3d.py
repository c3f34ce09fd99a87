"""Benchmark: the 3D agent's 90,000-start protocol in the traveling wave, the compiled kernel
against a plain vectorized-numpy rollout of the same agents measured in the same run.

The baseline does step for step what the kernel does (:mod:`dynamics.evaluation3d`): read both
gradients at the sensor, turn by the Braitenberg rule, take the exact step with the rates held
(closed form), wrap the angles, stop on leaving the box or reaching the source. The JSON printed
holds agent-steps per second of each, their ratio and the protocol's wall time.

    python benchmarks/evaluator3d.py [--trials 90000] [--offset -0.25] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np
from machine import machine

from trailtrack.dynamics.evaluation3d import Trials3D, evaluate_3d, random_starts_3d
from trailtrack.flows.volume import TravelingWave3D


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.mod(angle + np.pi, 2.0 * np.pi) - np.pi


def numpy_rollout(wave: TravelingWave3D, trials: Trials3D, sign: float, offset: float,
                  omega: float, speed: float, dt: float, max_steps: int) -> tuple[np.ndarray, int]:
    """The 3D rollout as plain vectorized numpy over the active agents; returns the arrival
    times (NaN: failed) and the agent-steps."""
    xmin, xmax, ymin, ymax, zmin, zmax = wave.bounds.as_tuple()
    goal = wave.source[0]
    k, c = 2.0 * np.pi / wave.wavelength, wave.wavelength * wave.frequency
    x, y, z, t = trials.x.copy(), trials.y.copy(), trials.z.copy(), trials.phase.copy()
    theta, psi = _wrap(trials.theta), _wrap(trials.psi)
    index = np.arange(x.size)
    arrival = np.full(x.size, np.nan)
    agent_steps = 0
    for step in range(max_steps):
        if not index.size:
            break
        agent_steps += index.size
        cos_theta, sin_theta, cos_psi, sin_psi = (np.cos(theta), np.sin(theta), np.cos(psi),
                                                  np.sin(psi))
        gx = -wave.amplitude * k * np.sin(k * (x + offset * cos_psi * cos_theta + c * t))
        yaw = sign * omega * np.sign(-sin_psi * gx)
        pitch = -sign * omega * np.sign(cos_psi * sin_theta * gx)
        plus = 0.5 * speed * dt * np.sinc((yaw + pitch) * dt / (2.0 * np.pi))
        minus = 0.5 * speed * dt * np.sinc((yaw - pitch) * dt / (2.0 * np.pi))
        climb = speed * dt * np.sinc(pitch * dt / (2.0 * np.pi))
        sum_mid = psi + theta + 0.5 * (yaw + pitch) * dt
        difference_mid = psi - theta + 0.5 * (yaw - pitch) * dt
        x_new = x + plus * np.cos(sum_mid) + minus * np.cos(difference_mid)
        y = y + plus * np.sin(sum_mid) + minus * np.sin(difference_mid)
        z = z - climb * np.sin(theta + 0.5 * pitch * dt)
        theta, psi = _wrap(theta + pitch * dt), _wrap(psi + yaw * dt)
        t = t + dt
        inside = ((x_new >= xmin) & (x_new <= xmax) & (y >= ymin) & (y <= ymax)
                  & (z >= zmin) & (z <= zmax))
        arrived = inside & (x_new >= goal)
        fraction = (goal - x[arrived]) / (x_new[arrived] - x[arrived])
        arrival[index[arrived]] = (step + fraction) * dt
        keep = inside & ~arrived
        index, x, y, z, t = index[keep], x_new[keep], y[keep], z[keep], t[keep]
        theta, psi = theta[keep], psi[keep]
    return arrival, agent_steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=90_000, help="random starts")
    parser.add_argument("--strategy", default="excitatory", choices=["excitatory", "inhibitory"])
    parser.add_argument("--offset", type=float, default=-0.25, help="sensor offset l / lambda")
    parser.add_argument("--omega", type=float, default=3.0, help="turn rate Omega (U/L)")
    parser.add_argument("--speed", type=float, default=0.25, help="swimming speed V (U)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts")
    parser.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    parser.add_argument("--repeat", type=int, default=3, help="kernel runs; the fastest counts")
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    wave = TravelingWave3D()
    offset = args.offset * wave.wavelength
    trials = random_starts_3d(wave, args.trials, args.seed)
    runs = [evaluate_3d(wave, args.strategy, offset, args.omega, args.speed, trials,
                        seed=args.seed, progress=False) for _ in range(args.repeat)]
    result = min(runs, key=lambda r: r.wall_time_s)
    start = time.perf_counter()
    arrival, baseline_steps = numpy_rollout(wave, trials,
                                            1.0 if args.strategy == "excitatory" else -1.0,
                                            offset, args.omega, args.speed, 0.05 * wave.period,
                                            4000)
    baseline_s = time.perf_counter() - start
    kernel_rate = result.agent_steps / result.wall_time_s
    baseline_rate = baseline_steps / baseline_s
    print(json.dumps({
        "benchmark": f"3D evaluator, {len(trials):,} random starts in the traveling wave",
        "threads": args.threads,
        "strategy": args.strategy,
        "sensor_offset_L": offset,
        "kernel": {"wall_time_s": round(result.wall_time_s, 3),
                   "compile_s": round(runs[0].compile_s, 3),
                   "agent_steps": result.agent_steps,
                   "agent_steps_per_s": round(kernel_rate),
                   "success_rate": result.success_rate},
        "baseline": {"kind": "numpy", "wall_time_s": round(baseline_s, 3),
                     "agent_steps": baseline_steps,
                     "agent_steps_per_s": round(baseline_rate),
                     "success_rate": float(np.isfinite(arrival).mean())},
        "speedup": round(kernel_rate / baseline_rate, 2),
        "machine": machine(),
    }))


if __name__ == "__main__":
    main()
