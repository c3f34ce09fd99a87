"""Tasks for swimmers: the 76,500-trial evaluation protocol and its batched rollout."""

from tasks.evaluation import OUTCOMES, Evaluation, evaluate
from tasks.protocol import FULL_TRIALS, Trials, protocol_trials

__all__ = ["FULL_TRIALS", "OUTCOMES", "Evaluation", "Trials", "evaluate", "protocol_trials"]
