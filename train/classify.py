"""What a trained policy does with its sensors: its map over ``(s_tail, s_head)`` and its class.

A policy's map is its deterministic action (in units of Omega) over a grid of readings, each
reading normalized by the field's largest gradient of the sensed quantity. Its class comes from
its response to the tail sensor, as in docs/science.md section 4: the sign of the mean of ``a
sgn(s_tail)`` over the map, +1 for the excitatory rule ``a = +Omega sgn(s_tail)`` (turn toward the
side where the signal grows), -1 for the inhibitory one. Learned policies mix in the head sensor
(in the foil wake, tail responses of converged policies ran from 0.44 to 0.98 in magnitude, their
maps plainly one rule or the other with a head-dependent quadrant), so only a response weaker than a
tenth counts as ``neither``; a policy that did not converge (its recent training success below
a threshold) is ``unconverged`` whatever it does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CLASSES = ("excitatory", "inhibitory", "neither", "unconverged")


@dataclass(frozen=True)
class PolicyMap:
    """Deterministic actions (in units of Omega) on a grid: ``action[i, j]`` at
    ``s_tail = tail[i]``, ``s_head = head[j]`` (both in units of the signal's maximum)."""

    tail: np.ndarray
    head: np.ndarray
    action: np.ndarray

    @property
    def tail_response(self) -> float:
        """Mean of ``a sgn(s_tail)``: +1 excitatory, -1 inhibitory."""
        return float(np.mean(self.action * np.sign(self.tail)[:, None]))


def policy_map(policy, scale: float, points: int = 41, head_first: bool = True) -> PolicyMap:
    """The map of ``policy`` (anything with stable-baselines3's ``predict``) whose observation
    is ``(s_head, s_tail)`` (``head_first``) or ``(s_tail, s_head)``, readings of magnitude up to
    ``scale``; actions are read in units of Omega (the action space ``[-1, 1]``)."""
    grid = np.linspace(-1.0, 1.0, points)
    tail, head = np.meshgrid(grid, grid, indexing="ij")
    pairs = (head, tail) if head_first else (tail, head)
    observation = scale * np.column_stack([p.ravel() for p in pairs]).astype(np.float32)
    action, _ = policy.predict(observation, deterministic=True)
    action = np.clip(np.asarray(action, dtype=np.float64).reshape(points, points), -1.0, 1.0)
    return PolicyMap(grid, grid, action)


def classify(response: float, converged: bool, threshold: float = 0.1) -> str:
    """The class of a policy from its tail response (see the module notes)."""
    if not converged:
        return "unconverged"
    if response >= threshold:
        return "excitatory"
    if response <= -threshold:
        return "inhibitory"
    return "neither"
