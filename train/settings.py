"""PPO's settings (:class:`PPOSettings`, for stable-baselines3's PPO or the study's own trainer)
and the named presets ``trailtrack train --ppo-preset`` gives: trailtrack's, and the study's
training script's (docs/notes/training.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trailtrack.core.constants import OMEGA
from trailtrack.core.validation import (
    ParameterError,
    choice,
    finite,
    in_range,
    non_negative,
    positive,
)


@dataclass(frozen=True)
class AnnealedStd:
    """A fixed action standard deviation, lowered as the study's training script
    (``train_with_changing_std_two_obs.py``) lowers it: every ``window`` episodes, when their
    mean return reaches ``threshold`` and the deviation is above ``floor``, it drops by
    ``step`` and the threshold rises by ``threshold_step``; when their summed return is
    negative it goes back to ``start``."""

    start: float = 0.4
    floor: float = 0.1
    step: float = 0.01
    threshold: float = 20.0
    threshold_step: float = 0.5
    window: int = 100

    def __post_init__(self) -> None:
        for name in ("start", "floor", "step", "window"):
            positive(name, getattr(self, name))
        finite("threshold", self.threshold)
        non_negative("threshold_step", self.threshold_step)

    def next(self, std: float, threshold: float, returns: list[float]) -> tuple[float, float]:
        """The deviation and threshold after a window of episodes with these ``returns``."""
        total = float(np.sum(returns))
        if total >= len(returns) * threshold and std > self.floor:
            std, threshold = std - self.step, threshold + self.threshold_step
        if total < 0.0:
            std = self.start
        return std, threshold


@dataclass(frozen=True)
class PPOSettings:
    """stable-baselines3 PPO hyperparameters; the defaults and how fast they learn:
    docs/notes/training.md. ``final_learning_rate`` anneals the learning rate linearly over the
    episode budget to that value (None: constant): PPO at a constant rate can learn a rule and
    lose it again. ``max_grad_norm`` None: no clipping. ``fixed_std``: hold the action's
    standard deviation out of the optimisation and anneal it (:class:`AnnealedStd`) instead of
    learning its logarithm from ``log_std_init``. ``trainer``: stable-baselines3's PPO on
    rollouts of ``n_steps`` per agent, or ``"study"``, the study's own update
    (:mod:`train.population`: whole episodes until a batch passes ``batch_size`` samples, all
    of them in each of the ``n_epochs``; its instances trained as one population)."""

    trainer: str = "stable-baselines3"
    learning_rate: float = 3e-4
    final_learning_rate: float | None = None
    n_steps: int = 64
    batch_size: int = 4096
    n_epochs: int = 5
    gamma: float = 0.999
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float | None = 0.5
    log_std_init: float = -0.5
    fixed_std: AnnealedStd | None = None

    def __post_init__(self) -> None:
        for name in ("learning_rate", "n_steps", "batch_size", "n_epochs", "clip_range"):
            positive(name, getattr(self, name))
        for name in ("ent_coef", "vf_coef"):
            non_negative(name, getattr(self, name))
        if self.final_learning_rate is not None:
            non_negative("final_learning_rate", self.final_learning_rate)
        if self.max_grad_norm is not None:
            positive("max_grad_norm", self.max_grad_norm)
        in_range("gamma", self.gamma, 0.0, 1.0)
        in_range("gae_lambda", self.gae_lambda, 0.0, 1.0)
        choice("trainer", self.trainer, TRAINERS)
        if self.trainer == "study":
            for name, value, why in (
                    ("gae_lambda", 1.0, "its returns are Monte-Carlo, over whole episodes"),
                    ("max_grad_norm", None, "it clips no gradient"),
                    ("final_learning_rate", None, "its learning rate is constant")):
                if getattr(self, name) != value:
                    raise ParameterError(f"the study's trainer takes {name}={value} ({why}; "
                                         f"got {getattr(self, name)}); use "
                                         "trainer=stable-baselines3 for other values")
            if self.fixed_std is None:
                raise ParameterError("the study's trainer needs a fixed, annealed action "
                                     "deviation (fixed_std); use trainer=stable-baselines3 to "
                                     "learn it")
        for name, (low, high, why) in PPO_BOUNDS.items():
            value = getattr(self, name)
            if value is not None and not low <= finite(name, value) <= high:
                raise ParameterError(f"{name} must be in [{low:g}, {high:g}], {why} (got "
                                     f"{value:g})")


TRAINERS = ("stable-baselines3", "study")
"""The PPO implementations :class:`PPOSettings` names."""

PPO_BOUNDS = {
    "learning_rate": (0.0, 1.0, "Adam's step per unit gradient (trailtrack's: 3e-4)"),
    "final_learning_rate": (0.0, 1.0, "Adam's step per unit gradient"),
    "ent_coef": (0.0, 1e3, "the entropy's weight beside a policy loss of order 1"),
    "vf_coef": (0.0, 1e3, "the value loss's weight beside a policy loss of order 1"),
    "log_std_init": (-20.0, 5.0, "an action deviation exp(log_std_init) from 2e-9 to 150 "
                                 "times the action's range of +-1"),
}
"""The ranges :class:`PPOSettings` takes beyond their signs, each with what it means: the
networks compute in float32, where a learning rate, a loss weight or an action deviation
near 1e38 turns the losses and then the actions into NaN (``log_std_init=1e308`` did)."""


STUDY_PPO = PPOSettings(trainer="study", learning_rate=3e-4, n_steps=250, batch_size=4000,
                        n_epochs=80, gamma=0.999, gae_lambda=1.0, clip_range=0.2, ent_coef=0.01,
                        vf_coef=0.5, max_grad_norm=None, fixed_std=AnnealedStd())
"""The study's PPO, read from its training scripts (docs/notes/training.md, "The study's PPO"),
on its own trainer: Adam at 3e-4, an update after the episode that takes the batch past 4,000
samples, on all of them at once for 80 epochs, clip 0.2, value weight 0.5, entropy weight
0.01 (which a fixed deviation makes idle), discount 0.999 with Monte-Carlo returns, no
gradient clipping, and a fixed action deviation from 0.4 annealed on the episodes' returns.
``replace(STUDY_PPO, trainer="stable-baselines3")`` runs the same numbers through
stable-baselines3 (rollouts of 16 agents x 250 steps)."""

STUDY_OMEGA = 5.0
"""The turn rate the study trains at (``MAX_ANGULARVELOCITY`` in its ``flowtaxis.py``); its
tests run at 3."""


@dataclass(frozen=True)
class Preset:
    """A named training setup: the PPO settings, the agents per instance (None:
    :data:`train.instances.N_ENVS`), the turn rates trained and tested at (None: the same) and
    what the networks see."""

    ppo: PPOSettings
    n_envs: int | None = None
    omega: float = OMEGA
    test_omega: float | None = None
    observation: str = "asinh"


PPO_PRESETS: dict[str, Preset] = {
    "trailtrack": Preset(PPOSettings()),
    "study": Preset(STUDY_PPO, n_envs=16, omega=STUDY_OMEGA, test_omega=OMEGA,
                    observation="raw"),
}
"""The named presets: trailtrack's, and the study's (its trainer, turn rate and raw readings)."""
