"""Fish trail-following tasks side by side, as a stable-baselines3 ``VecEnv`` whose state can
be handed over as arrays.

Each fish is the suite's fish task (:mod:`tasks.fish`) in the Gymnasium adapter
(:class:`tasks.gym.DmControlEnv`) with SB3's episode statistics (``Monitor``), stepped in turn
as ``DummyVecEnv`` steps them. :meth:`FishEnvs.get_state` gathers what their next steps depend
on (MuJoCo's integration state, the task's bookkeeping and stream of starts, the environment's
step count, the rewards of each episode so far), so that a checkpoint (:mod:`train.resume`)
resumes them exactly.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv


class FishEnvs(DummyVecEnv):
    """``DummyVecEnv`` of ``Monitor(DmControlEnv(fish environment))`` makers, with the
    batched environment's ``get_state`` / ``set_state``."""

    def _layers(self):
        for monitor in self.envs:  # Monitor -> DmControlEnv -> dm_control Environment
            yield monitor, monitor.env.env

    def get_state(self) -> dict[str, np.ndarray]:
        """Every fish's state, one array per part, stacked over the fish."""
        states, rewards = [], []
        for monitor, env in self._layers():
            states.append({**{f"physics_{k}": v for k, v in env.physics.snapshot().items()},
                           **{f"task_{k}": v for k, v in env.task.snapshot().items()},
                           "steps": np.array(env._step_count),
                           "reset_next": np.array(env._reset_next_step),
                           "needs_reset": np.array(monitor.needs_reset)})
            rewards.append(np.asarray(monitor.rewards, np.float64))
        return {**{k: np.stack([s[k] for s in states]) for k in states[0]},
                "rewards": np.concatenate(rewards),
                "reward_counts": np.array([r.size for r in rewards], np.int64)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Continue from ``state`` (:meth:`get_state` of fish built alike)."""
        if state["steps"].shape != (self.num_envs,):
            raise ValueError(f"its environment state holds {state['steps'].size} fish, not "
                             f"{self.num_envs}")
        ends = np.cumsum(state["reward_counts"])
        for i, (monitor, env) in enumerate(self._layers()):
            env.physics.restore({k.removeprefix("physics_"): v[i] for k, v in state.items()
                                 if k.startswith("physics_")})
            env.task.restore({k.removeprefix("task_"): v[i] for k, v in state.items()
                              if k.startswith("task_")})
            env._step_count = int(state["steps"][i])
            env._reset_next_step = bool(state["reset_next"][i])
            monitor.needs_reset = bool(state["needs_reset"][i])
            monitor.rewards = state["rewards"][ends[i] - state["reward_counts"][i]:ends[i]] \
                .tolist()
        self._reset_seeds()  # the streams are restored: a later reset() must not reseed them
