"""Sine and cosine in plain arithmetic, so that compiled loops over agents vectorise.

numba's ``math.sin`` and ``math.cos`` call the C library once per value, which keeps a loop
over agents scalar (numba has no vector math library here). :func:`sincos` reduces its argument
by multiples of pi/2 (pi/2 split in three parts of 33 bits, exact for ``|x| < 1.6e6``) and
evaluates the minimax polynomials of fdlibm's ``__kernel_sin`` and ``__kernel_cos`` on
``[-pi/4, pi/4]`` (Estrin's scheme: half the dependent steps of Horner's), then picks the
quadrant by selection, not by branches. Within 1.2e-16 of the C library's values for
``|x| < 1.6e6``; beyond, the reduction loses about ``|x| * 1e-22`` (tests/core/test_trig.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np

_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
"""pi/2, first 33 bits: ``n * _PIO2_1`` is exact for ``|n| < 2**20``."""
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, \
    -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, \
    1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, \
    2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, \
    -1.13596475577881948265e-11


@nb.njit(cache=True, error_model="numpy", inline="always")
def sincos(x):
    """``(sin x, cos x)``; NaN for NaN and infinities."""
    n = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    sine = r + z * r * ((_S1 + z * _S2) + z2 * (_S3 + z * _S4) + z4 * (_S5 + z * _S6))
    half = 0.5 * z
    w = 1.0 - half
    cosine = w + (((1.0 - w) - half)
                  + z2 * ((_C1 + z * _C2) + z2 * (_C3 + z * _C4) + z4 * (_C5 + z * _C6)))
    quadrant = n - 4.0 * np.floor(n * 0.25)
    odd = quadrant == 1.0 or quadrant == 3.0
    s = cosine if odd else sine
    c = sine if odd else cosine
    return (-s if quadrant >= 2.0 else s), (-c if quadrant == 1.0 or quadrant == 2.0 else c)
