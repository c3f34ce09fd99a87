"""Clamping by selection, for compiled loops over agents that are to vectorise.

numba compiles its builtins ``min``, ``max`` and ``int`` as functions of their own that return
an error status; their calls are inlined only after LLVM's loop vectoriser has looked at a
kernel, and a loop holding a call stays scalar (docs/notes/evaluator.md, "Lanes"). In such
loops: :func:`clamp` for ``min(max(x, low), high)``, and ``np.int64(x)`` for ``int(x)`` (the
same truncation, as a plain conversion).
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always")
def clamp(value, low, high):
    """``min(max(value, low), high)`` exactly as numba computes it (NaN stays NaN)."""
    value = low if low > value else value
    return high if high < value else value
