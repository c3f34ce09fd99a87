"""Reinforcement learning of trail-following policies (docs/science.md section 4): PPO on the
batched unicycle environment or the suite's fish task (:mod:`train.ppo`), many independent
instances, and the classification of what they learned (:mod:`train.classify`,
:mod:`train.report`)."""
