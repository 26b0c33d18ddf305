"""Moments μ_p of the dimensionless collision integral (paper, eq. ``mupa2``), for any
restitution model.

Reduction
---------
With the centre-of-mass velocity C = (c1 + c2)/2 and the relative velocity c = c1 − c2
(Jacobian 1), φ(c1) φ(c2) = π^{-3} exp(−2C² − c²/2). Isotropy lets the unit vector e be the
z axis (∫de → 4π); then c = (u, v, −g) with g = |c·e| > 0 for approaching pairs, and the
collision (eq. ``directcoll``) changes only the z components:
c1* = c1 + (1 + ε) g ẑ / 2, c2* = c2 − (1 + ε) g ẑ / 2, with ε = ε(g v0) depending on g only.
The integrand

    g · [1 + a2 (S2(c1²) + S2(c2²)) + a2² S2(c1²) S2(c2²)] · Δ(c1^p + c2^p)

is a polynomial in (X, Y, Z, u, v) = (C, transverse c), in g and in ε, for even p. Its Gaussian
integrals over C and (u, v) are done exactly (sympy, moment by moment), which leaves

    μ_p(a2) = Σ_{n,j,m} K^{(p)}_{njm} a2^n ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg,

one integral over the normal relative velocity. For constant ε it is a Γ function; for the
expansion in δ' (ε = 1 − C1 δ' g^{1/5} + C2 δ'² g^{2/5}) too, which gives the paper's tables
A_kn, B_kn exactly; for any other restitution law it is done by the composite quadrature of
:mod:`granulargas.theory.law_integrals` (split at the law's breakpoints), for a plain callable
ε by Gauss–Legendre quadrature in t = g^{1/5}, where a viscoelastic integrand is smooth
(:func:`mu`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np
import sympy as sp

from granulargas import checks, models
from granulargas.theory import constants, law_integrals
from granulargas.theory.sonine import double_factorial, sonine_coefficients

_X, _Y, _Z, _U, _V, _G, _E, _A2 = sp.symbols("X Y Z u v g epsilon a2", real=True)
_GENS = (_X, _Y, _Z, _U, _V, _G, _E, _A2)


def _poly(expr) -> sp.Poly:
    return sp.Poly(expr, *_GENS, domain="QQ")


def _gauss_rational(power: int, a_is_two: bool) -> Fraction:
    """∫ x^power exp(−a x²) dx / (√π · a^{-1/2}) for a = 2 or a = 1/2, power even:
    Γ(n + 1/2)/a^{n+1/2} = √π a^{-1/2} (2n−1)!!/(2a)^n."""
    n = power // 2
    return Fraction(double_factorial(2 * n - 1), 4**n if a_is_two else 1)


def _velocities():
    c1 = (_X + _U / 2, _Y + _V / 2, _Z - _G / 2)
    c2 = (_X - _U / 2, _Y - _V / 2, _Z + _G / 2)
    kick = (1 + _E) * _G / 2
    c1s = (c1[0], c1[1], c1[2] + kick)
    c2s = (c2[0], c2[1], c2[2] - kick)
    return c1, c2, c1s, c2s


def _sq(w) -> sp.Poly:
    return _poly(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)


def _sonine_weight(c1, c2) -> sp.Poly:
    """1 + a2 (S2(c1²) + S2(c2²)) + a2² S2(c1²) S2(c2²)."""
    s2_1 = _sq(c1) ** 2 / 2 - _sq(c1) * sp.Rational(5, 2) + _poly(sp.Rational(15, 8))
    s2_2 = _sq(c2) ** 2 / 2 - _sq(c2) * sp.Rational(5, 2) + _poly(sp.Rational(15, 8))
    a2 = _poly(_A2)
    return _poly(1) + a2 * (s2_1 + s2_2) + a2 * a2 * s2_1 * s2_2


def _reduce(change: sp.Poly) -> dict[tuple[int, int, int], Fraction]:
    """κ_{njm} of −(1/2)·4π·π^{-3} ∫ dC du dv e^{−2C² − (u²+v²)/2} g F · change, divided by
    √(2π) (see :func:`kernel`), for a polynomial ``change`` of the velocities, g and ε."""
    c1, c2, _, _ = _velocities()
    poly = _poly(_G) * _sonine_weight(c1, c2) * change
    out: dict[tuple[int, int, int], Fraction] = {}
    for (ex, ey, ez, eu, ev, eg, ee, ea), coef in poly.terms():
        if ex % 2 or ey % 2 or ez % 2 or eu % 2 or ev % 2:
            continue
        value = Fraction(int(coef.p), int(coef.q))
        for power in (ex, ey, ez):
            value *= _gauss_rational(power, True)
        for power in (eu, ev):
            value *= _gauss_rational(power, False)
        key = (ea, ee, eg - 1)  # the flux factor g is kept out of m
        out[key] = out.get(key, Fraction(0)) - value  # the sign of −√(2π)
    return {k: v for k, v in out.items() if v != 0}


@cache
def kernel(p: int) -> dict[tuple[int, int, int], Fraction]:
    """κ^{(p)}_{njm} (exact rationals) with μ_p = √(2π) Σ κ_{njm} a2^n I_{jm},
    I_{jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg, for even p in [2, 8].

    The √(2π) collects the Gaussian integrals: three over C with weight e^{−2X²} give
    (π/2)^{3/2}·rational, two over (u, v) with weight e^{−u²/2} give 2π·rational, and the
    prefactor −(1/2)·4π·π^{-3} of eq. ``mupa2`` turns π^{5/2} 2^{-1/2} into −√(2π)."""
    p = checks.integer("p", p, low=2, high=8)
    if p % 2:
        raise ValueError(f"p = {p} must be even")
    c1, c2, c1s, c2s = _velocities()
    q = p // 2
    return _reduce(_sq(c1s) ** q + _sq(c2s) ** q - _sq(c1) ** q - _sq(c2) ** q)


@cache
def frequency_kernel() -> dict[tuple[int, int, int], Fraction]:
    """κ_{njm} of the collision frequency: ψ = 1 in place of Δ(c1^p + c2^p) (with the factor
    −1/2 of ``_reduce`` undone), so that the frequency relative to a Maxwellian is
    Σ κ a2^n I_{j m} / Σ_{n=0} κ I (ε does not enter: j = 0)."""
    return {k: -2 * v for k, v in _reduce(_poly(1)).items()}


def frequency_ratio(a2) -> float:
    """Collision frequency of φ(1 + a2 S2) relative to the Maxwellian at the same temperature:
    1 − a2/16 + … (exact polynomial in a2 from :func:`frequency_kernel`)."""
    a2 = checks.scalar("a2", a2)
    terms = frequency_kernel()
    total = {0: 0.0, 1: 0.0, 2: 0.0}
    for (n, _j, m), kappa in terms.items():
        total[n] += float(kappa) * 2.0 ** (m / 2.0) * math.gamma(m / 2.0 + 1.0)
    return (total[0] + total[1] * a2 + total[2] * a2 * a2) / total[0]


@cache
def velocity_kernel() -> dict[tuple[int, int, int], Fraction]:
    """κ_{njm} of the velocity relaxation: ψ = c1·Δc1 in place of Δ(c1^p + c2^p) (with the
    factor −1/2 of ``_reduce`` undone); τ_v^{-1}/τ_E^{-1} = −Σ κ a2^n I_{jm} / 2
    (:func:`tau_v_ratio`; = (1 + ε)/2 · (1 + 3a2/16 + 9a2²/1024) for constant ε)."""
    c1, _, c1s, _ = _velocities()
    dc1 = [c1s[i] - c1[i] for i in range(3)]
    change = _poly(sum(c1[i] * dc1[i] for i in range(3)))
    # _reduce applies −(1/2)·4π/π³; undo the −1/2 (ψ is not a symmetrised sum)
    return {k: -2 * v for k, v in _reduce(change).items()}


def tau_v_ratio(a2, restitution=None, v0: float = 1.0, n_nodes: int = 200) -> float:
    """τ_E/τ_v: the velocity-correlation decay rate relative to the Enskog rate τ_E^{-1}, for
    φ(1 + a2 S2) and a restitution model (None: elastic) with thermal velocity ``v0``.

    From −τ_v^{-1} = ⟨v1·(N−1) T12 v1⟩/⟨v1²⟩ (eq. ``vTv``) in the kinetic approximation:
    τ_v^{-1} = −(2/3) g2 σ² n v0 J with J = ∫∫∫ Θ |c·e| f̃ f̃ c1·Δc1, and
    τ_E^{-1} = (2/3) 2√(2π) g2 σ² n v0; the prefactors of ``_reduce`` make
    τ_E/τ_v = −Σ κ a2^n I_{jm} / 2."""
    a2 = checks.scalar("a2", a2)
    v0 = checks.scalar("v0", v0, low=0.0, low_open=True)
    if restitution is not None and not callable(restitution):
        raise ValueError("restitution must be None, a restitution model or a callable")
    kern = velocity_kernel()
    pairs = {(j, m) for _, j, m in kern}
    if restitution is None:
        ints = quadrature_integrals(np.ones_like, pairs, n_nodes)
    else:
        ints = law_or_callable_integrals(restitution, pairs, v0, n_nodes)
    total = sum(float(k) * a2**n * ints[(j, m)] for (n, j, m), k in kern.items())
    return -total / 2.0


def kernel_arrays(kern: dict, scale: float = 1.0):
    """(n, j, m, coefficient·scale) of a kernel as four aligned arrays."""
    items = sorted(kern.items())
    return (
        np.array([k[0] for k, _ in items]),
        np.array([k[1] for k, _ in items]),
        np.array([k[2] for k, _ in items]),
        np.array([float(v) for _, v in items]) * scale,
    )


@cache
def collision_kernel_arrays(p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`kernel_arrays` of :func:`kernel` ``(p)`` with the coefficients times √(2π), the
    form the quadratures of μ_p take (float64; cached)."""
    return kernel_arrays(kernel(p), math.sqrt(2.0 * math.pi))


def mu_constant_polynomial(p: int, epsilon) -> np.ndarray:
    """Coefficients (c0, c1, c2) of μ_p = c0 + c1 a2 + c2 a2² for constant ε
    (the g integrals are ∫ g^{m+1} e^{−g²/2} dg = 2^{m/2} Γ(m/2 + 1))."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0)
    n, j, m, c = collision_kernel_arrays(p)
    g_int = 2.0 ** (m / 2.0) * np.array([math.gamma(mi / 2.0 + 1.0) for mi in m])
    terms = c * eps**j * g_int
    return np.array([terms[n == k].sum() for k in range(3)])


def mu_constant(p: int, epsilon, a2=0.0) -> float:
    """μ_p for constant ε and a truncated Sonine distribution φ(1 + a2 S2)."""
    a2 = checks.scalar("a2", a2)
    c = mu_constant_polynomial(p, epsilon)
    return float(c[0] + c[1] * a2 + c[2] * a2 * a2)


@cache
def _legendre(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    # t = g^{1/5} on [0, T], T = 2: e^{−g²/2} = e^{−t^10/2} < 1e-200 there.
    x, w = np.polynomial.legendre.leggauss(n_nodes)
    t_max = 2.0
    return 0.5 * t_max * (x + 1.0), 0.5 * t_max * w


def quadrature_integrals(eps_of_g, pairs, n_nodes: int = 200, minus_one: bool = False) -> dict:
    """∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg (or of ε^j − 1 with ``minus_one``) for the (j, m) in
    ``pairs``, by Gauss–Legendre quadrature in t = g^{1/5} (dg = 5 t⁴ dt; the integrand is then
    smooth even for ε depending on g^{1/5})."""
    n_nodes = checks.integer("n_nodes", n_nodes, low=20, high=5000)
    t, w = _legendre(n_nodes)
    g = t**5
    eps = np.asarray(eps_of_g(g), dtype=float)
    if eps.shape != g.shape or not np.all(np.isfinite(eps)):
        raise ValueError("restitution must return finite values, one per impact velocity")
    base = 5.0 * t**4 * np.exp(-0.5 * g * g) * w
    shift = 1.0 if minus_one else 0.0
    return {(j, m): float(np.sum(base * g ** (m + 1) * (eps**j - shift))) for j, m in pairs}


def law_or_callable_integrals(restitution, pairs, v0: float, n_nodes: int = 200) -> dict:
    """I_jm for a restitution law (:func:`granulargas.theory.law_integrals.integrals`: split at
    its breakpoints, a closed form for a constant ε) or a plain vectorised callable ε(v_imp)
    (:func:`quadrature_integrals` in g^{1/5} with ``n_nodes``), at thermal speed ``v0``."""
    n_nodes = checks.integer("n_nodes", n_nodes, low=20, high=5000)
    if isinstance(restitution, models.RestitutionLaw):
        return law_integrals.integrals(restitution, pairs, v0)
    return quadrature_integrals(lambda g: restitution(g * v0), pairs, n_nodes)


def g_integrals(eps_of_g, p: int, n_nodes: int = 200) -> dict[tuple[int, int], float]:
    """I_{jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg for the (j, m) of :func:`kernel` ``(p)``
    (:func:`quadrature_integrals`). ``eps_of_g``: vectorised ε(g), g in thermal units."""
    _, j, m, _ = collision_kernel_arrays(p)
    return quadrature_integrals(eps_of_g, set(zip(j.tolist(), m.tolist(), strict=True)), n_nodes)


def mu(p: int, a2, restitution, v0: float = 1.0, n_nodes: int = 200) -> float:
    """μ_p for a truncated Sonine distribution φ(1 + a2 S2) and any restitution model.

    Parameters
    ----------
    p : even int (2, 4, 6, 8)
    a2 : float
    restitution : restitution law or callable
        ε as a function of the impact velocity in reduced units (a
        :class:`~granulargas.models.RestitutionLaw`, whose integrals split at its breakpoints,
        or any vectorised callable, integrated in g^{1/5} with ``n_nodes``).
    v0 : float
        Thermal velocity (2T/m)^{1/2} in the model's velocity units: the impact velocity of a
        pair with normal relative velocity g (thermal units) is g v0. For a viscoelastic gas
        in reduced units v0 = (2u)^{1/2}.
    """
    a2 = checks.scalar("a2", a2)
    v0 = checks.scalar("v0", v0, low=0.0, low_open=True)
    if not callable(restitution):
        raise ValueError("restitution must be a restitution model or a callable eps(v_imp)")
    n, j, m, c = collision_kernel_arrays(p)
    ints = law_or_callable_integrals(
        restitution, set(zip(j.tolist(), m.tolist(), strict=True)), v0, n_nodes
    )
    return float(
        sum(ci * a2**ni * ints[(ji, mi)] for ni, ji, mi, ci in zip(n, j, m, c, strict=True))
    )


def _gamma_ratio(x: Fraction, x0: Fraction) -> Fraction:
    """Γ(x)/Γ(x0) for x − x0 an integer, exact."""
    out = Fraction(1)
    while x > x0:
        x -= 1
        out *= x
    while x < x0:
        out /= x
        x += 1
    return out


@cache
def moment_coefficients_exact() -> tuple[dict, dict]:
    """The tables A_kn, B_kn of μ2 = Σ A_kn δ'^k a2^n, μ4 = Σ B_kn δ'^k a2^n (k, n <= 2),
    from the collision integral with ε = 1 − C1 δ' g^{1/5} + C2 δ'² g^{2/5}, C2 = (3/5) C1², as
    exact rationals r_kn of a natural unit: A_kn = r_kn U_k with U_0 = √(2π), U_1 = ω0,
    U_2 = ω1.

    Derivation: ε^j = 1 − j C1 δ' s + C1² [j(j−1)/2 + 3j/5] δ'² s² + O(δ'³), s = g^{1/5}; the
    g integrals ∫ g^{m+1+k/5} e^{−g²/2} dg = 2^{m/2 + k/10} Γ(m/2 + 1 + k/10), with m even,
    are rational multiples of 2^{1/10} Γ(21/10) (k = 1) and 2^{1/5} Γ(16/5) (k = 2), which
    with ω0 = 2√(2π) 2^{1/10} Γ(21/10) C1 and ω1 = √(2π) 2^{1/5} Γ(16/5) C1² leaves rationals.
    """
    tables = []
    for p in (2, 4):
        table: dict[tuple[int, int], Fraction] = {}
        for (n, j, m), kappa in kernel(p).items():
            if m % 2:
                raise AssertionError("odd power of g in the kernel")  # cannot happen: see docs
            half_m = m // 2
            scale = Fraction(2**half_m)
            orders = {
                0: scale * _gamma_ratio(Fraction(half_m + 1), Fraction(1)),
                1: -j
                * scale
                * _gamma_ratio(Fraction(half_m) + Fraction(11, 10), Fraction(21, 10))
                / 2,
                2: (Fraction(j * (j - 1), 2) + Fraction(3 * j, 5))
                * scale
                * _gamma_ratio(Fraction(half_m) + Fraction(6, 5), Fraction(16, 5)),
            }
            for k, factor in orders.items():
                table[(k, n)] = table.get((k, n), Fraction(0)) + kappa * factor
        keys = [(k, n) for k in range(3) for n in range(3)]
        tables.append({key: table.get(key, Fraction(0)) for key in keys})
    return tables[0], tables[1]


#: The unit of each order k in δ' of the tables: √(2π), ω0, ω1.
def table_units() -> tuple[float, float, float]:
    """(√(2π), ω0, ω1): A_kn = r_kn · unit_k (see :func:`moment_coefficients_exact`)."""
    return math.sqrt(2.0 * math.pi), constants.OMEGA0, constants.OMEGA1


def moment_coefficients() -> tuple[dict[tuple[int, int], float], dict[tuple[int, int], float]]:
    """(A, B): the paper's coefficients A_kn, B_kn (eqs. ``mu2A``, ``mu4A``) as floats, keyed by
    (k, n), computed from the collision integral (entries that vanish are included as 0)."""
    units = table_units()
    a_exact, b_exact = moment_coefficients_exact()
    return (
        {key: float(r) * units[key[0]] for key, r in a_exact.items()},
        {key: float(r) * units[key[0]] for key, r in b_exact.items()},
    )


def haff_a2(epsilon) -> float:
    """Scaling-state a2 of a gas with constant ε in the first Sonine approximation, with μ2, μ4
    linearised in a2: 5 μ2 (1 + a2) = μ4 (from ȧ2 = 0 in eq. ``eqa2``)."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
    a0, a1, _ = mu_constant_polynomial(2, eps)
    b0, b1, _ = mu_constant_polynomial(4, eps)
    return float((b0 - 5.0 * a0) / (5.0 * a0 + 5.0 * a1 - b1))


__all__ = [  # noqa: RUF022
    "collision_kernel_arrays",
    "frequency_kernel",
    "frequency_ratio",
    "g_integrals",
    "haff_a2",
    "kernel",
    "kernel_arrays",
    "law_or_callable_integrals",
    "moment_coefficients",
    "moment_coefficients_exact",
    "table_units",
    "tau_v_ratio",
    "velocity_kernel",
    "mu",
    "mu_constant",
    "mu_constant_polynomial",
    "quadrature_integrals",
]


# ---------------------------------------------------------------------------------------------
# the Sonine expansion to order K: f̃ = φ (1 + a2 S2 + a3 S3 + … + aK SK)
# ---------------------------------------------------------------------------------------------
#
# A faster reduction than :func:`_reduce` (which the tests keep as its check for a2): in the
# frame of :func:`_reduce` the transverse velocities of the two particles, a = (X + u/2,
# Y + v/2) and b = (X − u/2, Y − v/2), are independent Gaussians of variance 1/2 per component
# (their covariance 1/4 − 1/4 vanishes), so P = |a|² and Q = |b|² are independent and
# exponentially distributed with mean 1: E[P^i] = i!. Only Z (variance 1/4) couples the two
# particles: c1² = P + z², z = Z − g/2; c1*² = P + z*², z* = Z + εg/2; c2² = Q + (Z + g/2)².
# So E[w1(c1) w2(c2) ψ(c1, c1*)] is E_Z[E_P[w1 ψ] · E_Q[w2]], each factor a polynomial of few
# variables: at order 5 and p = 10 seconds instead of minutes.

_P, _ZT, _ZS, _QY = sp.symbols("P z zstar y", real=True)


def _a_symbols(order: int) -> tuple:
    return tuple(sp.Symbol(f"a{k}", real=True) for k in range(2, order + 1))


def _sonine_expr(k: int, x, alpha: Fraction = Fraction(1, 2)):
    """S_k(x) (α = 1/2) or the generalised Laguerre L_k^{(α)}(x) as a sympy expression."""
    if alpha == Fraction(1, 2):
        coefficients = sonine_coefficients(k)
    else:
        coefficients = laguerre_coefficients(k, alpha)
    return sum(
        (sp.Rational(c.numerator, c.denominator) * x**j for j, c in enumerate(coefficients)),
        sp.Integer(0),
    )


def laguerre_coefficients(k: int, alpha: Fraction) -> tuple[Fraction, ...]:
    """Coefficients of L_k^{(α)}(x) = Σ_j (−1)^j binom(k + α, k − j) x^j / j!, exact."""
    out = []
    for j in range(k + 1):
        num = Fraction(1)
        for i in range(1, k - j + 1):
            num *= j + alpha + i
        out.append((-1) ** j * num / (math.factorial(k - j) * math.factorial(j)))
    return tuple(out)


def bath_weight(x, order: int):
    """1 + Σ_{k=2}^{order} a_k S_k(x): the Sonine factor of f̃ at c² = x (sympy)."""
    a = _a_symbols(order)
    return sp.Integer(1) + sum(
        (ak * _sonine_expr(k, x) for k, ak in zip(range(2, order + 1), a, strict=True)),
        sp.Integer(0),
    )


def _expect_exponential(expr, gens) -> dict[tuple, Fraction]:
    """E over P ~ Exp(1) of a polynomial in (P, *gens): {exponents of gens: coefficient}."""
    out: dict[tuple, Fraction] = {}
    for mon, coef in sp.Poly(expr, _P, *gens, domain="QQ").terms():
        key = mon[1:]
        out[key] = out.get(key, Fraction(0)) + Fraction(int(coef.p), int(coef.q)) * math.factorial(
            mon[0]
        )
    return out


def expectation(w1, psi, order: int) -> dict[tuple[tuple[int, ...], int, int], Fraction]:
    """E[w1(c1) w(c2) ψ | g] of a pair of Maxwellian particles at normal relative velocity g,
    with the bath weight w = :func:`bath_weight` of ``order`` for particle 2, as
    {(exponents of a2 … a_order, j, m): coefficient of a^n ε^j g^m} (exact).

    ``w1`` and ``psi`` are sympy expressions in P (the transverse c1²), z = c1_z and
    z* = c1*_z (symbols ``P``, ``z``, ``zstar``; c1² = P + z², c1·c1* = P + z z*) and the
    a_k. Then −√(2π) Σ coefficient · a^n I_{jm} (I of :func:`quadrature_integrals`) is
    −(1/2)∫dc1 dc2 de Θ(−c12·e)|c12·e| φ1 φ2 w1 w ψ · 2 (the normalisation of μ_p)."""
    a = _a_symbols(order)
    zgens = (_ZT, _ZS, *a)
    h1 = _expect_exponential(sp.expand(w1 * psi), zgens)
    h2 = _expect_exponential(bath_weight(_P + _QY, order), (_QY, *a))
    # the a_k stay out of the polynomial ring (a dict by their exponents): sympy's dense
    # multiplication in (Z, g, ε) only is much faster than with the a_k as generators
    zz, g, e = sp.symbols("Z g epsilon", real=True)

    def poly(x):
        return sp.Poly(x, zz, g, e, domain="QQ")

    bases = {"z": poly(zz - g / 2), "zs": poly(zz + e * g / 2), "y": poly((zz + g / 2) ** 2)}
    powers: dict = {}

    def power(name, i):
        if (name, i) not in powers:
            powers[(name, i)] = bases[name] ** i
        return powers[(name, i)]

    def rational(c):
        return sp.Rational(c.numerator, c.denominator)

    left: dict = {}
    for (i, j, *n), c in h1.items():
        term = power("z", i) * power("zs", j) * rational(c)
        left[tuple(n)] = left[tuple(n)] + term if tuple(n) in left else term
    right: dict = {}
    for (i, *n), c in h2.items():
        term = power("y", i) * rational(c)
        right[tuple(n)] = right[tuple(n)] + term if tuple(n) in right else term
    out: dict = {}
    for n1, p1 in left.items():
        for n2, p2 in right.items():
            n = tuple(x + y for x, y in zip(n1, n2, strict=True))
            for (ez, eg, ee), coef in (p1 * p2).terms():
                if ez % 2:
                    continue
                value = Fraction(int(coef.p), int(coef.q)) * Fraction(
                    double_factorial(ez - 1), 4 ** (ez // 2)
                )
                key = (n, ee, eg)
                out[key] = out.get(key, Fraction(0)) + value
    return {k: v for k, v in out.items() if v != 0}


MAX_ORDER = 6


def _check_order(order) -> int:
    return checks.integer("order", order, low=2, high=MAX_ORDER)


@cache
def sonine_kernel(p: int, order: int) -> dict[tuple[tuple[int, ...], int, int], Fraction]:
    """κ^{(p)} of μ_p for f̃ = φ(1 + Σ_{k=2}^{order} a_k S_k), exact rationals keyed by
    (exponents (n_2, …, n_order), j, m): μ_p = √(2π) Σ κ Π a_k^{n_k} I_{jm} with
    I_{jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg. Linear and quadratic in the a_k (the product
    of the two particles' weights, nothing dropped). ``order`` 2 gives :func:`kernel` again;
    even p in [2, 2·order + 4]."""
    order = _check_order(order)
    p = checks.integer("p", p, low=2, high=2 * order + 4)
    if p % 2:
        raise ValueError(f"p = {p} must be even")
    q = p // 2
    psi = (_P + _ZS**2) ** q - (_P + _ZT**2) ** q
    # Δ(c1^p + c2^p) is twice the particle-1 part in expectation (1 ↔ 2 with Z → −Z)
    return {k: -2 * v for k, v in expectation(bath_weight(_P + _ZT**2, order), psi, order).items()}


@cache
def sonine_frequency_kernel(order: int) -> dict[tuple[tuple[int, ...], int, int], Fraction]:
    """The collision frequency of f̃ = φ(1 + Σ a_k S_k) as a kernel (j = 0): relative to the
    Maxwellian Σ κ a^n I_{0m} / Σ_{n=0} κ I_{0m} (order 2: :func:`frequency_kernel`)."""
    order = _check_order(order)
    w = bath_weight(_P + _ZT**2, order)
    return {k: 2 * v for k, v in expectation(w, sp.Integer(1), order).items()}


def maxwell_integrals(pairs, epsilon: float = 1.0) -> dict[tuple[int, int], float]:
    """I_{jm} = ε^j ∫ g^{m+1} e^{−g²/2} dg = ε^j 2^{m/2} Γ(m/2 + 1) for constant ε."""
    return {(j, m): epsilon**j * 2.0 ** (m / 2.0) * math.gamma(m / 2.0 + 1.0) for j, m in pairs}


@dataclass(frozen=True)
class SoninePolynomial:
    """A polynomial Σ_t c_t Π_k a_k^{n_tk} in the Sonine coefficients a = (a2, …, a_order):
    ``exponents`` int array (terms, order − 1), ``coefficients`` float64 (terms,)."""

    exponents: np.ndarray
    coefficients: np.ndarray

    def __call__(self, a) -> float:
        a = np.asarray(a, dtype=float)
        return float(np.sum(self.coefficients * np.prod(a**self.exponents, axis=1)))

    def gradient(self, a) -> np.ndarray:
        """∂/∂a_k at ``a``, shape (order − 1,)."""
        a = np.asarray(a, dtype=float)
        out = np.empty(a.size)
        for k in range(a.size):
            n = self.exponents[:, k]
            lowered = self.exponents.copy()
            lowered[:, k] = np.maximum(n - 1, 0)
            out[k] = np.sum(self.coefficients * n * np.prod(a**lowered, axis=1))
        return out

    def degree(self) -> int:
        return int(self.exponents.sum(axis=1).max()) if self.exponents.size else 0


def sonine_polynomial(kern: dict, integrals: dict) -> SoninePolynomial:
    """√(2π) Σ κ a^n I_{jm} of a kernel with the g integrals ``integrals`` {(j, m): I}, the
    equal monomials collected."""
    collected: dict[tuple, float] = {}
    for (n, j, m), kappa in kern.items():
        collected[n] = collected.get(n, 0.0) + float(kappa) * integrals[(j, m)]
    keys = sorted(collected)
    return SoninePolynomial(
        np.array(keys, dtype=int).reshape(len(keys), -1),
        math.sqrt(2.0 * math.pi) * np.array([collected[k] for k in keys]),
    )


def kernel_pairs(kern: dict) -> set[tuple[int, int]]:
    """The (j, m) of the g integrals a kernel needs."""
    return {(j, m) for _, j, m in kern}


def mu_sonine(p: int, a, restitution=None, v0: float = 1.0, n_nodes: int = 200) -> float:
    """μ_p for f̃ = φ(1 + a2 S2 + a3 S3 + …) with ``a`` = (a2, a3, …) (the order is
    len(a) + 1) and a restitution model (None: elastic; a number: constant ε; a model or a
    vectorised callable of the impact velocity, ``v0`` the thermal velocity as in :func:`mu`).
    """
    a = np.atleast_1d(checks.array("a", a, min_value=None, ndim=None))
    if a.ndim != 1 or not 1 <= a.size <= MAX_ORDER - 1:
        raise ValueError(f"a must hold (a2, ..., aK) with K in [2, {MAX_ORDER}], got {a.shape}")
    v0 = checks.scalar("v0", v0, low=0.0, low_open=True)
    kern = sonine_kernel(p, a.size + 1)
    pairs = kernel_pairs(kern)
    if isinstance(restitution, bool):
        raise ValueError("restitution must be None, a number ε in [0, 1] or a model, not a bool")
    if restitution is None or isinstance(restitution, int | float):
        eps = (
            1.0 if restitution is None else checks.scalar("epsilon", restitution, low=0.0, high=1.0)
        )
        ints = maxwell_integrals(pairs, eps)
    elif callable(restitution):
        ints = law_or_callable_integrals(restitution, pairs, v0, n_nodes)
    else:
        raise ValueError("restitution must be None, a number, a restitution model or a callable")
    return sonine_polynomial(kern, ints)(a)
