"""The dynamics layer: one decision step of a swimmer, the goal and domain rule, the sensor
delay line, the evaluation protocol and the batched evaluators.

Every runner (the batched evaluator, the RL environments, the dm_control tasks and the fish
school) steps through these functions, so they compute the same numbers.
"""
