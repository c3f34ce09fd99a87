"""Benchmark: how long a command takes from the shell, with its compiled kernels not yet in the
cache (cold) and loaded from it (warm).

Case ``wave``: ``trailtrack evaluate --field traveling-wave --trials 100``, whose rollout takes
milliseconds, so its time is start-up. Case ``main``: ``trailtrack evaluate``, the full
76,500-trial protocol in the default wake. Each runs with an empty ``TRAILTRACK_CACHE`` (cold),
then again with the same one (warm, the fastest of ``--repeat``); the baseline, measured in the
same run, is the bare interpreter importing numpy and numba (what no command can avoid). One
JSON line per case, with the machine.

    python benchmarks/startup.py [--case wave|main|all] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from machine import machine

CASES = {"wave": ["evaluate", "--field", "traveling-wave", "--trials", "100"],
         "main": ["evaluate"]}


def wall(command: list[str], env: dict) -> tuple[float, dict]:
    """Seconds ``command`` took, and the evaluation record it wrote."""
    with tempfile.TemporaryDirectory() as folder:
        record = Path(folder) / "record.json"
        start = time.perf_counter()
        subprocess.run([*command, "--json", str(record), "--no-progress"], env=env, check=True,
                       capture_output=True)
        return time.perf_counter() - start, json.loads(record.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="all", choices=[*CASES, "all"])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    cli = [sys.executable, "-m", "trailtrack.cli"]
    bare = [sys.executable, "-c", "import numpy, numba"]
    for case in CASES if args.case == "all" else (args.case,):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "TRAILTRACK_CACHE": cache}
            cold, cold_record = wall(cli + CASES[case], env)
            warm_runs = [wall(cli + CASES[case], env) for _ in range(args.repeat)]
        warm, warm_record = min(warm_runs, key=lambda run: run[0])
        baseline = min(_seconds(bare) for _ in range(args.repeat))
        print(json.dumps({
            "benchmark": "start-up", "case": case, "command": "trailtrack " + " ".join(CASES[case]),
            "cold_s": round(cold, 2), "warm_s": round(warm, 2),
            "compile_s": {"cold": round(cold_record["timing"]["compile_s"], 3),
                          "warm": round(warm_record["timing"]["compile_s"], 3)},
            "rollout_s": round(warm_record["timing"]["wall_time_s"], 3),
            "baseline": {"kind": "python -c 'import numpy, numba'", "wall_s": round(baseline, 2)},
            "machine": machine()}), flush=True)


def _seconds(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
