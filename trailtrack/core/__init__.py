"""The bottom layer: parameter checks, atomic records and the model's shared constants.

Nothing here imports any other part of trailtrack, so every layer above may use it.
"""
