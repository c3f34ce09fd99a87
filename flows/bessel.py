"""The exponentially scaled modified Bessel functions of the second kind of orders 0 and 1,
``exp(x) K0(x)`` and ``exp(x) K1(x)``, compiled, for the laminar plume.

Written here rather than called from scipy so that the kernels that inline them can be cached
on disk (numba caches no kernel that calls a foreign function through a pointer). For
``x <= 2`` the power series, ``K0 = -(ln(x/2) + gamma) I0 + sum_k H_k (x^2/4)^k / k!^2`` and
``K1 = 1/x + ln(x/2) I1 - (x/4) sum_k (x^2/4)^k (psi(k+1) + psi(k+2)) / (k! (k+1)!)``
(``H_k`` the harmonic numbers, ``psi(k+1) = H_k - gamma``; Abramowitz and Stegun 9.6.13 and
9.6.11); beyond, Steed's continued fraction for ``K0`` and ``K1`` together (Temme, J. Comput.
Phys. 19, 1975; Press et al., Numerical Recipes, section 6.7). Relative error against scipy's
``k0e`` and ``k1e`` below 1e-14 from 1e-12 to 700 (``tests/flows/test_laminar_plume.py``),
largest near ``x = 2`` where the series cancels.
"""

from __future__ import annotations

import math

import numba as nb

EULER_GAMMA = 0.57721566490153286061

_SERIES_UP_TO = 2.0
"""Below this the series (it cancels more above); at and above, the continued fraction (it
converges only from about 1)."""


@nb.njit(cache=True, error_model="numpy")
def scaled_k0_k1(x):
    """``(exp(x) K0(x), exp(x) K1(x))`` for ``x > 0``."""
    if x <= _SERIES_UP_TO:
        y = 0.25 * x * x
        term0, term1 = 1.0, 0.5 * x  # y^k / k!^2 and (x/2) y^k / (k! (k+1)!)
        i0, i1, harmonic = term0, term1, 0.0
        sum0, sum1 = 0.0, term1  # sum H_k term0 and sum (H_k + H_k+1) term1, from k = 0
        k = 0
        while term0 >= 1e-17 * i0 or term1 >= 1e-17 * i1:
            k += 1
            term0 *= y / (k * k)
            term1 *= y / (k * (k + 1))
            harmonic += 1.0 / k
            i0 += term0
            i1 += term1
            sum0 += harmonic * term0
            sum1 += (2.0 * harmonic + 1.0 / (k + 1)) * term1
        log_half = math.log(0.5 * x)
        k0 = -(log_half + EULER_GAMMA) * i0 + sum0
        k1 = 1.0 / x + i1 * log_half - 0.5 * (sum1 - 2.0 * EULER_GAMMA * i1)
        scale = math.exp(x)
        return k0 * scale, k1 * scale
    b = 2.0 * (1.0 + x)
    d = 1.0 / b
    h = delh = d
    q1, q2 = 0.0, 1.0
    a1 = 0.25  # 1/4 - nu^2 at nu = 0
    q = c = a1
    a = -a1
    s = 1.0 + q * delh
    i = 0
    while True:
        i += 1
        a -= 2 * i
        c = -a * c / (i + 1.0)
        q_next = (q1 - b * q2) / a
        q1, q2 = q2, q_next
        q += c * q_next
        b += 2.0
        d = 1.0 / (b + a * d)
        delh = (b * d - 1.0) * delh
        h += delh
        step = q * delh
        s += step
        if abs(step) < 1e-17 * abs(s):
            break
    k0 = math.sqrt(math.pi / (2.0 * x)) / s
    return k0, k0 * (x + 0.5 - a1 * h) / x
