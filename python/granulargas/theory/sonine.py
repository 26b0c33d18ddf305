"""Sonine polynomials and moments of the Sonine expansion in 3D (paper, section 3).

The velocity distribution in thermal units c = v/v0, v0 = (2T/m)^{1/2}, is
f̃(c) = φ(c) [1 + Σ_{p≥1} a_p S_p(c²)] with φ(c) = π^{-3/2} exp(−c²) (eq. ``genSoninexp``).
In 3D the Sonine polynomials are the generalised Laguerre polynomials S_p(x) = L_p^{(1/2)}(x):
S_0 = 1, S_1(x) = −x + 3/2, S_2(x) = x²/2 − 5x/2 + 15/8 (the paper prints S_1(x) = −x² + 3/2,
a misprint: ``docs/errata.md``).

Everything here is exact (rational arithmetic in :class:`fractions.Fraction` where the result
is rational) or computed from Γ functions.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache

import numpy as np
from scipy import special

from granulargas import checks


@cache
def sonine_coefficients(p: int) -> tuple[Fraction, ...]:
    """Coefficients of S_p(x) = Σ_j s_j x^j, exact:
    s_j = (−1)^j binom(p + 1/2, p − j) / j!  (generalised Laguerre L_p^{(1/2)})."""
    p = checks.integer("p", p, low=0, high=200)
    out = []
    for j in range(p + 1):
        # binom(p + 1/2, p − j) = Π_{i=1}^{p−j} (j + 1/2 + i) / (p − j)!
        num = Fraction(1)
        for i in range(1, p - j + 1):
            num *= Fraction(2 * j + 1 + 2 * i, 2)
        out.append((-1) ** j * num / (math.factorial(p - j) * math.factorial(j)))
    return tuple(out)


def sonine(p: int, x):
    """S_p(x) = L_p^{(1/2)}(x), vectorised over ``x`` (float64 array of any shape)."""
    p = checks.integer("p", p, low=0, high=200)
    x = checks.array("x", x, min_value=None)
    return checks.shaped_like(special.eval_genlaguerre(p, 0.5, x), x)


def _gaussian_moment(q: Fraction) -> float:
    """(4/√π) ∫_0^∞ c^{2+2q} e^{−c²} dc = (2/√π) Γ(q + 3/2), for the exponent q of x = c²."""
    return 2.0 / math.sqrt(math.pi) * math.gamma(float(q) + 1.5)


def nu(k: int, p: float) -> float:
    """ν_kp = ∫ φ(c) c^p S_k(c²) d³c (eq. ``nukp``), for p > −3.

    = (2/√π) Σ_j s_j Γ(j + (p + 3)/2); e.g. ν_22 = 0, ν_24 = 15/4, and ν_kp = 0 for even
    p < 2k (orthogonality)."""
    k = checks.integer("k", k, low=0, high=200)
    p = checks.scalar("p", p, low=-3.0, low_open=True)
    return sum(
        float(s) * 2.0 / math.sqrt(math.pi) * math.gamma(j + (p + 3.0) / 2.0)
        for j, s in enumerate(sonine_coefficients(k))
    )


def nu_exact(k: int, p: int) -> Fraction:
    """ν_kp for even p = 2n, as an exact rational (the √π of Γ(half-integer) cancels)."""
    k = checks.integer("k", k, low=0, high=200)
    p = checks.integer("p", p, low=0, high=400)
    if p % 2:
        raise ValueError(f"p = {p} must be even for an exact rational nu")
    n = p // 2
    total = Fraction(0)
    for j, s in enumerate(sonine_coefficients(k)):
        # (2/√π) Γ(j + n + 3/2) = 2 (2(j+n)+1)!! / 2^{j+n+1}
        m = j + n
        total += s * Fraction(double_factorial(2 * m + 1), 2**m)
    return total


def double_factorial(n: int) -> int:
    """n!! = n (n − 2) (n − 4) … for an integer n (1 for n <= 0, as for (−1)!! = 0!! = 1)."""
    out = 1
    while n > 1:
        out *= n
        n -= 2
    return out


def moment(p: int, a) -> float:
    """⟨c^p⟩ = ∫ c^p f̃(c) d³c = ν_0p + Σ_k a_k ν_kp for the Sonine coefficients
    ``a`` = (a_1, a_2, …) (eq. ``cpdef``); e.g. ⟨c²⟩ = 3/2 (1 − a_1), ⟨c⁴⟩ = 15/4 (1 + a_2)
    with a_1 = 0."""
    p = checks.integer("p", p, low=0, high=400)
    a = np.atleast_1d(checks.array("a", a, min_value=None, ndim=None))
    if a.ndim != 1:
        raise ValueError(f"a must be a 1-D sequence (a_1, a_2, ...), got shape {a.shape}")
    return nu(0, p) + sum(float(ak) * nu(k, p) for k, ak in enumerate(a, start=1))


def coefficients_from_moments(moments) -> np.ndarray:
    """Invert :func:`moment`: Sonine coefficients (a_1, …, a_K) from ⟨c^2⟩, …, ⟨c^{2K}⟩.

    ``moments``: 1-D array of the even moments ⟨c^{2j}⟩, j = 1 … K. Used to measure a2, a3 in
    simulations: a_2 = (4/15)⟨c⁴⟩ − 1 (for ⟨c²⟩ = 3/2), a_3 = −(8/105)⟨c⁶⟩ + ... ."""
    m = checks.array("moments", moments, min_value=None, ndim=1)
    k = m.size
    if k == 0:
        raise ValueError("moments must hold at least <c^2>")
    matrix = np.array([[nu(j, 2 * i) for j in range(1, k + 1)] for i in range(1, k + 1)])
    rhs = m - np.array([nu(0, 2 * i) for i in range(1, k + 1)])
    return np.linalg.solve(matrix, rhs)
