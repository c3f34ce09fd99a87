"""The machine a benchmark ran on, printed beside its figures: absolute times are noisy here,
so every result says the CPU, its cores and how busy they were."""

from __future__ import annotations

import os
import platform
from datetime import date


def machine() -> dict:
    """The CPU model, its cores, the load average over the last minute, and the date."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as handle:
            model = next(line.split(":", 1)[1].strip() for line in handle
                         if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": model, "cores": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2),
            "python": platform.python_version(), "date": date.today().isoformat()}
