"""The sensor delay line: the controller sees each channel's reading taken ``tau`` ago, and 0
before the first ``tau`` of an episode (docs/science.md section 3).

Readings are kept in a ring of ``depth = max delay + 1`` rows per agent; row ``step % depth``
holds the reading of decision step ``step``. :func:`delayed` is the one implementation: the
compiled evaluator calls it per agent inside its kernel, and :class:`DelayLine` runs it over
batches of agents for the stepwise evaluator, the RL environments, the dm_control tasks and the
fish school.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(inline="always")
def delayed(history, slot, step, channel, value, lag):
    """Store ``value``, channel ``channel``'s reading at decision ``step``, in ring row ``slot``
    (``step % depth``) of ``history`` (depth, channels), and return the reading taken ``lag``
    steps earlier (0 before step ``lag``)."""
    history[slot, channel] = value
    if step < lag:
        return 0.0
    past = slot - lag
    if past < 0:
        past += history.shape[0]
    return history[past, channel]


@nb.njit(cache=True)
def _push(history, agents, steps, values, lags):
    depth = history.shape[1]
    out = np.empty(values.shape)
    for i in range(agents.size):
        slot = steps[i] % depth
        for c in range(values.shape[1]):
            out[i, c] = delayed(history[agents[i]], slot, steps[i], c, values[i, c], lags[c])
    return out


class DelayLine:
    """Delayed readings of ``agents`` bodies' channels, each channel delayed by its whole number
    of decision steps ``lags``."""

    def __init__(self, lags, agents: int):
        self.lags = np.asarray(lags, dtype=np.int64).reshape(-1)
        if (self.lags < 0).any():
            raise ValueError(f"delays must be whole numbers of steps >= 0 (got {self.lags})")
        self.depth = int(self.lags.max(initial=0)) + 1
        self.history = np.zeros((agents, self.depth, self.lags.size))

    def push(self, values, steps, agents=None) -> np.ndarray:
        """Store the readings ``values`` (m, channels) of ``agents`` (default: all, in order)
        taken at their decision ``steps`` (one per agent, or one for all); return the delayed
        readings (m, channels)."""
        values = np.asarray(values, dtype=np.float64)
        if agents is None:
            agents = np.arange(values.shape[0])
        steps = np.broadcast_to(np.asarray(steps, dtype=np.int64), (agents.size,))
        return _push(self.history, np.asarray(agents, dtype=np.int64),
                     np.ascontiguousarray(steps), values, self.lags)
