"""The homogeneous cooling state of a granular mixture (:class:`granulargas.mixture.Mixture`)
in the first Sonine approximation per species (Garzó & Dufty, PRE 60, 5706 (1999)), for any
restitution law ε_ij(g_n) of each pair of species: the species' temperatures T_i and their
Sonine coefficients a2_i, the collision moments linearised in the a2 of every species.

Units as :mod:`granulargas.theory.mixture`: u_i = T_i/T0, masses in the mean mass m̄,
velocities in (T0/m̄)^{1/2}, time in τ_c(0) = 1/ν0.

Distribution
------------
Species i: f_i(v) = n_i f_M,i(v) [1 + a2_i S2(c_i²)], f_M,i the Maxwellian at T_i, c_i = v/v0_i,
v0_i = (2T_i/m_i)^{1/2}, S2(x) = x²/2 − 5x/2 + 15/8: the package's convention
(:mod:`granulargas.theory.sonine`), ⟨c_i⁴⟩ = (15/4)(1 + a2_i), and Garzó & Dufty's c_i is
this a2_i. T_i = m_i⟨v²⟩/3 holds for any a2_i (S2 is orthogonal to 1 and x).

Derivation
----------
A collision of a particle of species i with one of species j, relative velocity g = v_i − v_j,
unit vector n̂ and normal speed g_n = g·n̂ > 0, changes v_i by −μ_ji (1 + ε) g_n n̂,
μ_ji = m_j/(m_i + m_j), ε = ε_ij(g_n); it happens at the rate n_i n_j σ_ij² Θ(g_n) g_n dn̂.
For a function ψ of v_i, species i's moment changes by

    d(n_i⟨ψ⟩_i)/dt = Σ_j n_i n_j σ_ij² R_ij[ψ],  R_ij[ψ] = ∫ dn̂ ⟨Θ(g_n) g_n Δψ⟩_ij,

the average over v_i, v_j drawn from f_i f_j/(n_i n_j). Linear in the a2:
⟨·⟩ = ⟨· W⟩_M, W = 1 + a2_i S2(c_i²) + a2_j S2(c_j²) (the product a2_i a2_j S2 S2 dropped),
⟨·⟩_M over the two Maxwellians.

Gaussian variables. With τ_i = T_i/m_i, s = τ_i + τ_j, w = τ_i/s, w' = 1 − w = τ_j/s and
r = (w w')^{1/2}, the two Maxwellians are v_i = s^{1/2} (w γ + r ξ), v_j = s^{1/2}(−w' γ + r ξ)
with γ, ξ independent standard normal 3-vectors (g = s^{1/2} γ is the relative velocity;
ξ, the part of v_i not correlated with g, is the "centre-of-mass-like" variable: for
T_i/m_i = T_j/m_j it is the centre of mass scaled). So

    c_i² = (w γ² + 2r γ·ξ + w' ξ²)/2,   c_j² = (w' γ² − 2r γ·ξ + w ξ²)/2,

and by isotropy n̂ = ẑ (∫ dn̂ → 4π), g_n = s^{1/2} γ_z:

    Δ(v_i²)/s   = D2 = −2 μ_ji (1 + ε) γ_z (w γ_z + r ξ_z) + μ_ji² (1 + ε)² γ_z²,
    Δ(v_i⁴)/s²  = D4 = 2 (v_i²/s) D2 + D2².

W D_p is a polynomial in γ, ξ, w, r, μ_ji, (1 + ε), a2_i, a2_j. The Gaussian averages over
ξ and γ_x, γ_y are exact (⟨z^{2n}⟩ = (2n − 1)!!). r occurs in even powers only (every r
comes with one ξ, the other ξ with w or w'; the average keeps even powers of ξ, and so of
r), and r² = w w'. ε depends on γ_z only,
so what is left is one integral over the normal relative speed,
⟨Θ(γ_z) γ_z^{k+1} ε^j⟩ = (2π)^{-1/2} I_jk(s/2) with

    I_jk(u) = ∫_0^∞ x^{k+1} e^{−x²/2} ε(x (2u)^{1/2})^j dx = G_k + ΔI_jk(u),

(:mod:`granulargas.theory.law_integrals`; the law met at the normal speed x s^{1/2}, as in
:mod:`granulargas.theory.mixture`), (1 + ε)^p expanded in powers ε^j. So

    R_ij[v²] = (8π)^{1/2} s^{3/2} J2,   R_ij[v⁴] = (8π)^{1/2} s^{5/2} J4,
    J_p = Σ_jk [κ^{p,0}_jk(w, μ) + a2_i κ^{p,i}_jk(w, μ) + a2_j κ^{p,j}_jk(w, μ)] I_jk,

κ polynomials in w = w_i and μ = μ_ji with rational coefficients (:func:`kernel`, derived
with sympy once per process): j ≤ 2, k ≤ 6 for J2; j ≤ 4, k ≤ 8 for J4. Their a2 = 0 part
is the Maxwellian one, J2 = μ_ji [μ_ji M2 − 2 w M1] with M_p = ∫ x³ e^{−x²/2} (1 + ε)^p dx,
exactly :mod:`granulargas.theory.mixture`'s. For a constant ε every I_jk is ε^j G_k,
G_k = 2^{k/2} (k/2)!.

Equations
---------
With n_j = n x_j and the rates over ν0 (:meth:`granulargas.mixture.Mixture.frequency_factor`
F: ν0 = n (T0/m̄)^{1/2} F), d(3T_i/2)/dt = (m_i/2) Σ_j n_j σ_ij² R_ij[v²] and
d⟨v⁴⟩_i/dt = Σ_j n_j σ_ij² R_ij[v⁴] with ⟨v⁴⟩_i = 15 τ_i² (1 + a2_i):

    ζ_i = −(m_i/(3 u_i)) Σ_j (x_j/F) σ_ij² (8π)^{1/2} s_ij^{3/2} J2_ij,
    q_i = (1/(15 τ_i²)) Σ_j (x_j/F) σ_ij² (8π)^{1/2} s_ij^{5/2} J4_ij,
    du_i/dt = −ζ_i u_i,   da2_i/dt = q_i + 2 ζ_i (1 + a2_i),

ζ_i = Z_i + Σ_k Z_ik a2_k and q_i = P_i + Σ_k P_ik a2_k linear in the a2
(:meth:`SonineRates.linear`). One species (m = 1, s = 2u, w = μ = 1/2, F = 4π^{1/2}σ²): the
package's μ_p = −(8π)^{1/2} J_p (in thermal units), ζ = (2/3)(8π)^{-1/2} u^{1/2} μ2 and
da2/dt = (8π)^{-1/2} u^{1/2} [(4/3) μ2 (1 + a2) − (4/15) μ4], the equations of
:mod:`granulargas.theory.kinetics` with μ2, μ4 cut after their a2-linear terms.

Linear in the a2 (Garzó & Dufty's method, ``linear=True``): the product ζ_i a2_i is cut after
its linear term, da2_i/dt = P_i + 2Z_i + Σ_k (P_ik + 2 Z_ik + 2 Z_i δ_ik) a2_k; so at given
temperatures the a2 follow from a linear system. The scaling state of constant laws
(:func:`scaling_state`) has da2_i/dt = 0 and ζ_1 = ζ_2 = … with Σ x_i T_i/T = 1; for one
species its a2 is van Noije & Ernst's 16(1 − α)(1 − 2α²)/(81 − 17α + 30α²(1 − α))
(:func:`granulargas.theory.moments.haff_a2`). ``linear=False`` keeps the product: the
difference, of order a2², is one part of what the approximation leaves out; the other, the
higher Sonine coefficients (a3 of each species, nearly a third of a2 in a monodisperse gas
at α = 0.9, :mod:`granulargas.theory.hierarchy`), is not estimated here.

May import: what the theory may; here checks, io, mixture, law_integrals and theory.mixture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from granulargas import checks
from granulargas.theory import law_integrals
from granulargas.theory import mixture as maxwellian

#: The latest time (τ_c(0)) :func:`solve` takes.
T_MAX = maxwellian.T_MAX
#: The tables' lattice ends this far above the highest s_ij/2 expected.
MARGIN = math.exp(0.25)
#: The slots of a linear form: its a2 = 0 part, its coefficient of a2_i, of a2_j.
SLOTS = ("maxwellian", "a2_i", "a2_j")


# ---------------------------------------------------------------------------------------------
# the kernel: the Gaussian algebra, once per process
# ---------------------------------------------------------------------------------------------


def _double_factorial(n: int) -> int:
    out = 1
    while n > 1:
        out *= n
        n -= 2
    return out


@dataclass(frozen=True)
class Kernel:
    """κ^{(p, slot)}_{jk}(w, μ) of one moment p (2 or 4; module docstring) as arrays:
    ``jk`` (n_jk, 2) the (j, k) of the integrals I_jk, ``exponents`` (n_mono, 2) the powers
    of (w, μ) of the monomials, ``coefficients`` (3, n_mono, n_jk) per :data:`SLOTS` (float64
    of exact rationals); ``exact`` the same as {(slot, j, k, a, b): Fraction}."""

    p: int
    jk: np.ndarray
    exponents: np.ndarray
    coefficients: np.ndarray
    exact: dict

    def evaluate(self, w: float, mu: float) -> np.ndarray:
        """The coefficients of the I_jk at w, μ: float64 (3, n_jk), rows :data:`SLOTS`."""
        mono = w ** self.exponents[:, 0] * mu ** self.exponents[:, 1]
        return np.einsum("m,smk->sk", mono, self.coefficients)


@cache
def kernel(p: int) -> Kernel:
    """The kernel of R_ij[v^p] for p = 2 (energy) or 4 (fourth moment), derived with sympy
    (module docstring); cached."""
    import sympy as sp

    if p not in (2, 4):
        raise ValueError(f"p must be 2 or 4, got {p!r}")
    gx, gy, gz, xx, xy, xz = gens = sp.symbols("gx gy gz xx xy xz")
    w, r, mu, e, ai, aj = sp.symbols("w r mu E ai aj")
    dom = sp.QQ[w, r, mu, e, ai, aj]

    def poly(expr):
        return sp.Poly(expr, *gens, domain=dom)

    wp = 1 - w
    gg = gx**2 + gy**2 + gz**2
    xi2 = xx**2 + xy**2 + xz**2
    gxi = gx * xx + gy * xy + gz * xz
    half, s2a, s2b = sp.Rational(1, 2), sp.Rational(5, 2), sp.Rational(15, 8)

    def s2(c):
        return c * c * half - c * s2a + poly(s2b)

    ci2 = poly((w * gg + 2 * r * gxi + wp * xi2) / 2)
    cj2 = poly((wp * gg - 2 * r * gxi + w * xi2) / 2)
    weight = poly(1) + poly(ai) * s2(ci2) + poly(aj) * s2(cj2)
    vi2 = poly((w * gx + r * xx) ** 2 + (w * gy + r * xy) ** 2 + (w * gz + r * xz) ** 2)
    d2 = poly(-2 * mu * e * gz * (w * gz + r * xz) + mu**2 * e**2 * gz**2)
    change = d2 if p == 2 else poly(2) * vi2 * d2 + d2 * d2
    by_k: dict = {}
    for (ex, ey, ez, fx, fy, fz), c in (weight * change).terms():
        if ex % 2 or ey % 2 or fx % 2 or fy % 2 or fz % 2:
            continue
        gauss = 1
        for n in (ex, ey, fx, fy, fz):
            gauss *= _double_factorial(n - 1)
        by_k[ez] = by_k.get(ez, 0) + dom.to_sympy(c) * gauss
    eps = sp.Symbol("eps")
    exact: dict = {}
    for k, expr in by_k.items():
        expr = sp.expand(sp.expand(expr).subs(r**2, w * wp))
        if expr.has(r):
            raise AssertionError("an odd power of r survived the Gaussian average")
        expr = sp.expand(expr.subs(e, 1 + eps))
        for (da, db, dw, dm, de), c in sp.Poly(expr, ai, aj, w, mu, eps).terms():
            if da + db > 1:
                raise AssertionError("the weight is linear in the a2")
            key = (1 if da else 2 if db else 0, de, k, dw, dm)
            exact[key] = exact.get(key, Fraction(0)) + Fraction(int(c.p), int(c.q))
    exact = {key: c for key, c in exact.items() if c != 0}
    jk = sorted({(j, k) for _, j, k, _, _ in exact})
    exps = sorted({(a, b) for _, _, _, a, b in exact})
    col, row = {q: n for n, q in enumerate(jk)}, {q: n for n, q in enumerate(exps)}
    coef = np.zeros((len(SLOTS), len(exps), len(jk)))
    for (slot, j, k, a, b), c in exact.items():
        coef[slot, row[(a, b)], col[(j, k)]] = float(c)
    return Kernel(p, np.array(jk, dtype=int), np.array(exps, dtype=int), coef, exact)


@cache
def _needed() -> tuple[tuple[int, int], ...]:
    """The (j, k) with j >= 1 that the two kernels use: the excess integrals to tabulate."""
    return tuple(sorted({(int(j), int(k)) for p in (2, 4) for j, k in kernel(p).jk if j > 0}))


class _Columns:
    """Maps a vector of ΔI_jk over :func:`_needed` to each kernel's I_jk = G_k + ΔI_jk."""

    def __init__(self, order: tuple[tuple[int, int], ...]):
        index = {q: n for n, q in enumerate(order)}
        self.parts = []
        for p in (2, 4):
            jk = kernel(p).jk
            elastic = np.array([law_integrals.elastic_integral(int(k)) for _, k in jk])
            live = np.flatnonzero(jk[:, 0] > 0)
            src = np.array([index[(int(j), int(k))] for j, k in jk[live]], dtype=int)
            self.parts.append((elastic, live, src))

    def __call__(self, excess: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for elastic, live, src in self.parts:
            total = elastic.copy()
            total[live] += excess[src]
            out.append(total)
        return out[0], out[1]


@dataclass(frozen=True)
class PairMoments:
    """R_ij[v²] and R_ij[v⁴] of species i in collisions with species j (module docstring):
    ∫ dn̂ ⟨Θ(g_n) g_n Δ(v_i^p)⟩ over Maxwellians at T_i, T_j, as linear forms in the Sonine
    coefficients: ``energy`` and ``fourth`` (float64, shape (3,)), entries :data:`SLOTS` (the
    Maxwellian part, the coefficient of a2_i, of a2_j). Units: velocities (T/m)^{1/2} of the
    unit the masses and temperatures are given in; R[v^p] has the unit of velocity^{p+1}
    (times the rate's σ_ij² n_j: a rate)."""

    energy: np.ndarray
    fourth: np.ndarray

    def at(self, a2_i: float, a2_j: float) -> tuple[float, float]:
        """(R[v²], R[v⁴]) at the Sonine coefficients a2_i, a2_j (linear)."""
        a = np.array([1.0, a2_i, a2_j])
        return float(self.energy @ a), float(self.fourth @ a)


def _pair(m_i, m_j, tau_i, tau_j, excess, columns: _Columns) -> PairMoments:
    s = tau_i + tau_j
    w, share = tau_i / s, m_j / (m_i + m_j)
    i2, i4 = columns(excess)
    root = math.sqrt(8.0 * math.pi)
    energy = root * s**1.5 * (kernel(2).evaluate(w, share) @ i2)
    fourth = root * s**2.5 * (kernel(4).evaluate(w, share) @ i4)
    return PairMoments(energy, fourth)


def collision_moments(law, m_i: float, m_j: float, T_i: float, T_j: float) -> PairMoments:
    """The linearised moments R_ij[v²], R_ij[v⁴] of species i (mass ``m_i``, temperature
    ``T_i``) colliding with species j (``m_j``, ``T_j``) under the restitution ``law``
    ε(g_n), g_n in (T/m)^{1/2} of the units given (:class:`PairMoments`); the integrals over
    the normal speed by the quadrature of :class:`~granulargas.theory.law_integrals.Integrals`
    (a closed form for a constant law)."""
    law = law_integrals.law_of("law", law)
    vals = [checks.scalar(n, v, low=0.0, low_open=True)
            for n, v in (("m_i", m_i), ("m_j", m_j), ("T_i", T_i), ("T_j", T_j))]  # fmt: skip
    m_i, m_j, T_i, T_j = vals
    tau_i, tau_j = T_i / m_i, T_j / m_j
    ints = law_integrals.Integrals(law, _needed())
    return _pair(m_i, m_j, tau_i, tau_j, ints.excess(0.5 * (tau_i + tau_j)), _Columns(ints.pairs))


@dataclass(frozen=True)
class LinearRates:
    """ζ_i = ``zeta`` + ``zeta_a2`` @ a2 and q_i = ``q`` + ``q_a2`` @ a2 (module docstring)
    at given temperatures [1/τ_c(0)]: vectors shape (n_species,), matrices
    (n_species, n_species), row i the species, column k the a2_k."""

    zeta: np.ndarray
    zeta_a2: np.ndarray
    q: np.ndarray
    q_a2: np.ndarray

    def cooling_rates(self, a2) -> np.ndarray:
        """ζ_i at the Sonine coefficients ``a2`` (shape (n_species,))."""
        return self.zeta + self.zeta_a2 @ np.asarray(a2, dtype=float)

    def a2_rates(self, a2, linear: bool = True) -> np.ndarray:
        """da2_i/dt at ``a2``: q_i + 2 ζ_i (1 + a2_i), the product cut after its linear term
        with ``linear``."""
        a = np.asarray(a2, dtype=float)
        q = self.q + self.q_a2 @ a
        if linear:
            return q + 2.0 * (self.zeta + self.zeta_a2 @ a + self.zeta * a)
        return q + 2.0 * self.cooling_rates(a) * (1.0 + a)

    def stationary_a2(self) -> np.ndarray:
        """The a2 where the linear da2_i/dt vanish at these temperatures."""
        mat = self.q_a2 + 2.0 * self.zeta_a2 + 2.0 * np.diag(self.zeta)
        return np.linalg.solve(mat, -(self.q + 2.0 * self.zeta))


class SonineRates:
    """The linearised rates of a mixture (:class:`LinearRates`, module docstring), the
    integrals tabulated once per law (:class:`~granulargas.theory.law_integrals.ExcessTable`
    along ln(s_ij/2)); ``u_max`` the highest temperature expected."""

    def __init__(self, mixture, u_max: float = 1.0):
        self.mixture = maxwellian.check_mixture(mixture)
        u_max = checks.scalar("u_max", u_max, low=0.0, low_open=True)
        mix, n = self.mixture, self.mixture.n_species
        self._m = mix.masses
        self._sigma2 = np.array([[mix.sigma(i, j) ** 2 for j in range(n)] for i in range(n)])
        self._freq = mix.frequency_factor()
        tables: dict = {}
        self._tables = {}
        for i, j in mix.pairs:
            law = mix.law(i, j)
            top = MARGIN * 0.5 * u_max * (1.0 / self._m[i] + 1.0 / self._m[j])
            if id(law) not in tables:
                tables[id(law)] = law_integrals.ExcessTable(law, _needed(), u_top=top)
            self._tables[(i, j)] = self._tables[(j, i)] = tables[id(law)]
        self._columns = _Columns(next(iter(self._tables.values())).pairs)

    @property
    def error(self) -> float:
        """The tables' largest a-posteriori relative error estimate so far."""
        return max(t.error for t in self._tables.values())

    def pair_moments(self, i: int, j: int, u) -> PairMoments:
        """:class:`PairMoments` of species i with j at temperatures ``u`` = T_i/T0 (reduced
        units)."""
        m = self._m
        tau_i, tau_j = u[i] / m[i], u[j] / m[j]
        excess = self._tables[(i, j)](0.5 * (tau_i + tau_j))
        return _pair(m[i], m[j], tau_i, tau_j, excess, self._columns)

    def linear(self, u) -> LinearRates:
        """:class:`LinearRates` at temperatures ``u`` (T_i/T0, shape (n_species,))."""
        n = self.mixture.n_species
        u = np.asarray(u, dtype=float)
        x, m = self.mixture.fractions, self._m
        tau = u / m
        out = np.zeros((4, n, n))  # ζ, ζ_a2, q, q_a2 (the vectors on the diagonal first)
        zeta, q = np.zeros(n), np.zeros(n)
        for i in range(n):
            for j in range(n):
                pm = self.pair_moments(i, j, u)
                weight = x[j] * self._sigma2[i, j] / self._freq
                ez = -m[i] / (3.0 * u[i]) * weight * pm.energy
                eq = weight / (15.0 * tau[i] ** 2) * pm.fourth
                zeta[i] += ez[0]
                q[i] += eq[0]
                for k, (cz, cq) in ((i, (ez[1], eq[1])), (j, (ez[2], eq[2]))):
                    out[1, i, k] += cz
                    out[3, i, k] += cq
        return LinearRates(zeta, out[1], q, out[3])

    def rates(self, u, a2, linear: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(ζ_i, da2_i/dt) at temperatures ``u`` and Sonine coefficients ``a2``."""
        lin = self.linear(u)
        return lin.cooling_rates(a2), lin.a2_rates(a2, linear)


# ---------------------------------------------------------------------------------------------
# the scaling state of constant laws
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SonineState:
    """The scaling state in the first Sonine approximation (:func:`scaling_state`):
    ``ratios`` T_i/T (Σ x_i T_i/T = 1), ``a2`` the species' Sonine coefficients (both
    float64, shape (n_species,)), ``cooling_rate`` the common ζ [1/τ_c(0)] at T = T0 (it
    scales as (T/T0)^{1/2}), ``linear`` the form of the a2 equations."""

    ratios: np.ndarray
    a2: np.ndarray
    cooling_rate: float
    linear: bool = True

    def ratio(self, i: int = 0, j: int = 1) -> float:
        """T_i/T_j."""
        return float(self.ratios[i] / self.ratios[j])


def scaling_state(mixture, linear: bool = True) -> SonineState:
    """T_i/T and a2_i of the scaling state of a mixture whose pair laws are all constant
    (module docstring): ζ_1 = ζ_2 = … and da2_i/dt = 0, the collision moments linear in the
    a2 and, with ``linear`` (Garzó & Dufty), the a2 equations too (``linear=False`` keeps
    ζ_i a2_i). Solved by scipy's hybrid Powell method from the Maxwellian ratios. A law that
    depends on the impact speed is refused (:func:`solve`)."""
    mix = maxwellian.check_mixture(mixture)
    if not isinstance(linear, (bool, np.bool_)):
        raise ValueError(f"linear must be True or False, got {linear!r}")
    for pair, law in mix.laws.items():
        if law.constant_epsilon is None:
            raise ValueError(
                f"scaling_state: the pair {pair}'s law ({law.label()}) depends on the impact "
                "speed: the species' temperatures and a2 of such a mixture evolve as it cools; "
                "use granulargas.theory.mixture_sonine.solve"
            )
    rates = SonineRates(mix)
    x, n = mix.fractions, mix.n_species
    start = np.log(maxwellian.temperature_ratios(mix))

    def temperatures(y):
        u = np.exp(np.concatenate([[0.0], y[: n - 1]]))
        return u / float(x @ u)

    def a2_of(y, lin):
        return lin.stationary_a2() if linear else y[n - 1 :]

    def residual(y):
        lin = rates.linear(temperatures(y))
        a = a2_of(y, lin)
        z = lin.cooling_rates(a)
        out = (z[1:] - z[0]) / z.mean()
        if not linear:
            out = np.concatenate([out, lin.a2_rates(a, linear=False) / z.mean()])
        return out

    y0 = start[1:] - start[0]
    if not linear:
        y0 = np.concatenate([y0, scaling_state(mix, True).a2])
    if y0.size:
        sol = optimize.root(residual, y0, method="hybr", options={"xtol": 1e-13})
        if np.max(np.abs(residual(sol.x))) > 1e-11:
            raise RuntimeError(f"the Sonine scaling state did not converge: {sol.message}")
        y = sol.x
    else:
        y = y0
    u = temperatures(y)
    lin = rates.linear(u)
    a = a2_of(y, lin)
    return SonineState(u, np.array(a, dtype=float), float(lin.cooling_rates(a).mean()), linear)


def temperature_ratios(mixture, linear: bool = True) -> np.ndarray:
    """The scaling state's T_i/T (:func:`scaling_state`), float64 shape (n_species,)."""
    return scaling_state(mixture, linear).ratios


def sonine_coefficients(mixture, linear: bool = True) -> np.ndarray:
    """The scaling state's a2_i (:func:`scaling_state`), float64 shape (n_species,)."""
    return scaling_state(mixture, linear).a2


# ---------------------------------------------------------------------------------------------
# T_i(t), a2_i(t)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SonineSolution(maxwellian.MixtureSolution):
    """T_i(t)/T0 and a2_i(t) of a mixture (:func:`solve`): the Maxwellian theory's solution
    (``t`` [τ_c(0)], ``u_species``, ``mixture``, :attr:`u`, :meth:`ratio`) with
    ``a2_species`` (shape (n_t, n_species))."""

    a2_species: np.ndarray

    def to_dataset(self):
        """An ``xarray.Dataset`` on (t, species): ``u_species``, ``a2_species`` and ``u``,
        the mixture's dict as JSON in the attribute ``mixture``."""
        ds = super().to_dataset()
        attrs = {"units": "1", "long_name": "species Sonine coefficient a2_i"}
        ds["a2_species"] = (("t", "species"), self.a2_species, attrs)
        ds.attrs["title"] = (
            "granulargas: first Sonine theory of a mixture's homogeneous cooling state"
        )
        return ds


def _per_species(name: str, values, n: int, low: float, high: float) -> np.ndarray:
    arr = checks.array(name, values, ndim=1, min_value=None)
    if arr.shape != (n,):
        raise ValueError(f"{name} must hold one value per species ({n}), got {arr.size}")
    if np.any(arr < low) or np.any(arr > high) or (low == 0.0 and np.any(arr <= 0.0)):
        raise ValueError(f"{name} must lie in ({low}, {high}] for every species, got {arr}")
    return arr


def solve(mixture, t, u0=None, a2_0=None, rtol: float = 1e-10, linear: bool = True):
    """T_i(t)/T0 and a2_i(t) of a mixture cooling freely (module docstring):
    du_i/dt = −ζ_i u_i, da2_i/dt = q_i + 2 ζ_i (1 + a2_i), the collision moments linear in
    the a2 and, with ``linear``, the product ζ_i a2_i too (so that a constant law's solution
    tends to :func:`scaling_state`). Returns a :class:`SonineSolution`.

    Parameters
    ----------
    mixture : granulargas.mixture.Mixture
    t : array_like
        Output times [τ_c(0)], >= 0, strictly increasing, at most :data:`T_MAX`.
    u0 : sequence of float, optional
        The initial T_i/T0 (> 0, Σ x_i u0_i = 1); default all 1.
    a2_0 : sequence of float, optional
        The initial a2_i (in [−1, 1]); default all 0 (Maxwellians).
    rtol : float
        The integrator's relative tolerance (in [1e-13, 1e-4]).
    """
    mix = maxwellian.check_mixture(mixture)
    times = checks.times("t", t, T_MAX)
    n = mix.n_species
    u_init = np.ones(n) if u0 is None else _per_species("u0", u0, n, 0.0, math.inf)
    if abs(float(mix.fractions @ u_init) - 1.0) > 1e-9:
        raise ValueError(
            "u0: the initial temperatures must average to 1 (Σ x_i u0_i = 1, T0 the "
            f"mixture's initial temperature), got {float(mix.fractions @ u_init)!r}"
        )
    a_init = np.zeros(n) if a2_0 is None else _per_species("a2_0", a2_0, n, -1.0, 1.0)
    rtol = checks.scalar("rtol", rtol, low=1e-13, high=1e-4)
    rates = SonineRates(mix, u_max=float(u_init.max()))

    def rhs(s, y):  # y = (ln u_i, a2_i), s = ln(1 + t)
        zeta, da = rates.rates(np.exp(y[:n]), y[n:], linear)
        return np.concatenate([-zeta, da]) * math.exp(s)

    s_eval = np.log1p(times)
    y0 = np.concatenate([np.log(u_init), a_init])
    if s_eval[-1] <= 0.0:
        ys = np.tile(y0, (times.size, 1))
    else:
        sol = solve_ivp(rhs, (0.0, float(s_eval[-1])), y0, method="LSODA", t_eval=s_eval,
                        rtol=rtol, atol=np.r_[[rtol * 1e-2] * n, [1e-13] * n])  # fmt: skip
        if not sol.success:
            raise RuntimeError(f"the mixture's cooling could not be integrated: {sol.message}")
        ys = sol.y.T
    return SonineSolution(times, np.exp(ys[:, :n]), mix, a2_species=ys[:, n:].copy())


__all__ = [
    "MARGIN",
    "SLOTS",
    "T_MAX",
    "Kernel",
    "LinearRates",
    "PairMoments",
    "SonineRates",
    "SonineSolution",
    "SonineState",
    "collision_moments",
    "kernel",
    "scaling_state",
    "solve",
    "sonine_coefficients",
    "temperature_ratios",
]
