"""A numpy ``RandomState``'s state as arrays and back, so that checkpoints hold data, never
pickles: several streams stack into one array per part."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def stream_states(streams: Sequence[np.random.RandomState]) -> dict[str, np.ndarray]:
    """The states of ``streams``: their Mersenne Twister keys (n, 624), positions (n,), and
    cached Gaussians (n, 2: whether one is cached, its value)."""
    states = [s.get_state() for s in streams]
    return {"random_keys": np.stack([s[1] for s in states]),
            "random_positions": np.array([s[2] for s in states], np.int64),
            "random_gauss": np.array([[s[3], s[4]] for s in states], np.float64)}


def set_stream_states(streams: Sequence[np.random.RandomState],
                      state: dict[str, np.ndarray]) -> None:
    """Put ``streams`` in the states :func:`stream_states` gave (a ``ValueError`` for another
    number of streams)."""
    if state["random_keys"].shape != (len(streams), 624):
        raise ValueError(f"random stream keys of shape {state['random_keys'].shape}, not "
                         f"{(len(streams), 624)}")
    for stream, keys, position, (has_gauss, cached) in zip(
            streams, state["random_keys"], state["random_positions"], state["random_gauss"],
            strict=True):
        stream.set_state(("MT19937", keys.astype(np.uint32), int(position), int(has_gauss),
                          float(cached)))
