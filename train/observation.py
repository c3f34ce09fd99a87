"""The training environments' view of the sensors: a ``VecEnv`` wrapper that compresses the
readings as the task layer defines it (:mod:`tasks.observation`: ``asinh(s / s0)``)."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from trailtrack.tasks.observation import compress_observation


class CompressedReadings(VecEnvWrapper):
    """A ``VecEnv`` whose observations' first ``readings`` entries (the sensor readings; all
    by default) are compressed by :func:`compress`, terminal observations included."""

    def __init__(self, venv: VecEnv, scale: float, readings: int | None = None):
        super().__init__(venv)
        self.scale, self.readings = float(scale), readings

    def reset(self) -> np.ndarray:
        return compress_observation(self.venv.reset(), self.scale, self.readings)

    def start(self, index: np.ndarray, seeds: list[int]) -> np.ndarray:
        """The wrapped environment's seeded starts (:meth:`train.batched_env.BatchedTrailEnv.
        start`), their first observations compressed."""
        return compress_observation(self.venv.start(index, seeds), self.scale, self.readings)

    def step_wait(self):
        observations, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = compress_observation(
                    info["terminal_observation"], self.scale, self.readings)
        return compress_observation(observations, self.scale, self.readings), rewards, dones, \
            infos
