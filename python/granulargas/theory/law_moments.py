"""The moments μ_p of the collision integral for any restitution law, as polynomials in the
Sonine coefficients whose coefficients are tabulated along the temperature: what
:func:`granulargas.theory.kinetics.solve` integrates, and what the first-approximation τ_v of
self-diffusion and the stability along a kinetic solution read.

For f̃ = φ(1 + a2 S2 + … + aK SK) (:func:`granulargas.theory.moments.sonine_kernel`)

    μ_p(u, a) = √(2π) Σ κ^{(p)}_{njm} a^n I_jm(u) = E_p(a) + √(2π) Σ κ^{(p)}_{njm} a^n ΔI_jm(u),

with I_jm = G_m + ΔI_jm of :mod:`granulargas.theory.law_integrals` (u = T/T0, the law met
at v = g (2u)^{1/2}). The elastic part E_p (ε = 1) is exact: G_m = 2^{m/2} (m/2)! is an
integer for the kernels' even m, so E_p is summed in rationals and is exactly zero where it
must be (μ2 of an elastic gas, for any a): a gas with ε ≡ 1 stays at u = 1, a = 0 exactly.
Only ΔI is tabulated (:class:`~granulargas.theory.law_integrals.ExcessTable`), so that a
nearly elastic state has μ2 to the table's relative accuracy, not to 1e-16 of the elastic
terms. A constant law (``law.constant_epsilon``) has the closed form ΔI_jm = (ε^j − 1) G_m.

Also: the collision-frequency ratio R(a) (exact, ε does not enter), and at order 2 the
velocity-relaxation ratio τ_E/τ_v = −(1/2) Σ κ^{(v)}_{njm} a2^n I_jm
(:func:`granulargas.theory.moments.velocity_kernel`).

May import: what the theory may; here checks, hierarchy, law_integrals and moments.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache

import numpy as np

from granulargas import checks
from granulargas.theory import hierarchy, law_integrals, moments

_SQRT_2PI = math.sqrt(2.0 * math.pi)
#: How far above the highest u expected the table's panels end (e^{1/4}: a solver's trial
#: steps past u0 stay below; a law is not asked for impacts much faster than the gas has).
_MARGIN = math.exp(0.25)


def _elastic_rational(m: int) -> Fraction:
    """G_m = 2^{m/2} (m/2)! for even m, exact."""
    if m % 2:
        raise AssertionError("odd power of g in a kernel")  # the kernels' m are even
    return Fraction(2 ** (m // 2) * math.factorial(m // 2))


@cache
def _kernel_forms(order: int, top: int) -> tuple:
    """For μ_2 … μ_{2 top} of ``order``: (pairs with j >= 1, per moment (exponents, exact
    elastic coefficients as floats times √(2π), map (terms, pairs) to the excess))."""
    kernels = [moments.sonine_kernel(2 * k, order) for k in range(1, top + 1)]
    pairs = sorted({(j, m) for kern in kernels for (_, j, m) in kern if j > 0})
    index = {pq: i for i, pq in enumerate(pairs)}
    forms = []
    for kern in kernels:
        monomials = sorted({n for n, _, _ in kern})
        rows = {n: r for r, n in enumerate(monomials)}
        elastic = [Fraction(0)] * len(monomials)
        mat = np.zeros((len(monomials), len(pairs)))
        for (n, j, m), kappa in kern.items():
            elastic[rows[n]] += kappa * _elastic_rational(m)
            if j > 0:
                mat[rows[n], index[(j, m)]] += float(kappa)
        exps = np.array(monomials, dtype=int).reshape(len(monomials), order - 1)
        forms.append((exps, _SQRT_2PI * np.array([float(e) for e in elastic]), _SQRT_2PI * mat))
    return tuple(pairs), tuple(forms)


@cache
def _velocity_form() -> tuple:
    """τ_E/τ_v = −(1/2) Σ κ a2^n I_jm: (pairs j >= 1, elastic coefficients of a2^0, a2^1, a2^2
    (exact, = 1, 3/16, 9/1024), map (3, pairs) to the excess)."""
    kern = moments.velocity_kernel()
    pairs = sorted({(j, m) for (_, j, m) in kern if j > 0})
    index = {pq: i for i, pq in enumerate(pairs)}
    elastic = [Fraction(0)] * 3
    mat = np.zeros((3, len(pairs)))
    for (n, j, m), kappa in kern.items():
        elastic[n] -= kappa * _elastic_rational(m) / 2
        if j > 0:
            mat[n, index[(j, m)]] -= float(kappa) / 2.0
    return tuple(pairs), np.array([float(e) for e in elastic]), mat


@cache
def _frequency(order: int) -> moments.SoninePolynomial:
    """R(a) = the collision frequency of f̃ relative to the Maxwellian, exact coefficients."""
    kern = moments.sonine_frequency_kernel(order)
    collected: dict = {}
    for (n, _j, m), kappa in kern.items():
        collected[n] = collected.get(n, Fraction(0)) + kappa * _elastic_rational(m)
    zero = tuple([0] * (order - 1))
    keys = sorted(collected)
    return moments.SoninePolynomial(
        np.array(keys, dtype=int).reshape(len(keys), order - 1),
        np.array([float(collected[k] / collected[zero]) for k in keys]),
    )


class LawMoments:
    """μ_2 … μ_{2n} of the Sonine distribution of ``order`` K (2 … 6) for a restitution law
    (module docstring), at any temperature u = T/T0 > 0.

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw
    order : int
        K: the distribution's coefficients are a = (a2, …, aK).
    n_moments : int, optional
        μ_2 … μ_{2 n_moments} only (default K; fewer for the sensitivity of an order-(K − 1)
        solution to a_K).
    u_max : float
        The highest u expected (the table's panels end at e^{1/4} u_max; higher u work too).

    ``error``: the largest a-posteriori relative error estimate of the tabulated ΔI so far.
    """

    def __init__(self, law, order: int = 2, n_moments: int | None = None, u_max: float = 1.0):
        self.law = law_integrals.law_of("law", law)
        self.order = checks.integer("order", order, low=2, high=moments.MAX_ORDER)
        top = self.order if n_moments is None else n_moments
        top = checks.integer("n_moments", top, low=1, high=self.order)
        pairs, self.forms = _kernel_forms(self.order, top)
        if self.order == 2:
            vpairs, self.velocity_elastic, vmat = _velocity_form()
            pairs = tuple(sorted(set(pairs) | set(vpairs)))
        u_max = checks.scalar("u_max", u_max, low=0.0, low_open=True)
        self.table = law_integrals.ExcessTable(self.law, pairs, u_top=_MARGIN * u_max)
        index = {pq: i for i, pq in enumerate(self.table.pairs)}
        own = np.array([index[pq] for pq in _kernel_forms(self.order, top)[0]], dtype=int)
        self.maps = tuple(mat @ _selector(own, len(index)) for _, _, mat in self.forms)
        if self.order == 2:
            sel = np.array([index[pq] for pq in vpairs], dtype=int)
            self.velocity_map = vmat @ _selector(sel, len(index))
        self.frequency = _frequency(self.order)
        # a constant law's moments do not depend on u: computed once
        self._fixed = self._fixed_polynomials = self._fast = None
        if self.law.constant_epsilon is not None:
            self._fixed = self.coefficients(1.0)
            self._fixed_polynomials = self.polynomials(1.0)

    @property
    def error(self) -> float:
        return self.table.error

    def excess(self, u: float) -> np.ndarray:
        """ΔI_jm(u) for the pairs of ``table`` (float64)."""
        return self.table(u)

    def coefficients(self, u: float) -> tuple[np.ndarray, ...]:
        """The coefficients of μ_2, μ_4, … as polynomials in a at u (one array per moment,
        in the monomial order of ``forms``)."""
        if self._fixed is not None:
            return self._fixed
        excess = self.table(u)
        return tuple(e + mat @ excess for (_, e, _), mat in zip(self.forms, self.maps, strict=True))

    def polynomials(self, u: float) -> tuple[moments.SoninePolynomial, ...]:
        """μ_2, μ_4, … at u as :class:`~granulargas.theory.moments.SoninePolynomial` s."""
        if self._fixed_polynomials is not None:
            return self._fixed_polynomials
        return tuple(
            moments.SoninePolynomial(f[0], c)
            for f, c in zip(self.forms, self.coefficients(u), strict=True)
        )

    def equations(self, u: float) -> hierarchy.Equations:
        """The moment equations of this order at u."""
        return hierarchy.Equations(self.order, self.polynomials(u))

    def rates(self, u: float, a) -> tuple[float, np.ndarray]:
        """(μ2, ȧ/B) at u and a = (a2, …, aK): what :meth:`equations` gives
        (:meth:`granulargas.theory.hierarchy.Equations.rates`), the monomials of a evaluated
        once for all moments (the solver's right-hand side)."""
        if self._fast is None:
            union = sorted({tuple(e) for f in self.forms for e in f[0].tolist()})
            where = {e: i for i, e in enumerate(union)}
            index = tuple(np.array([where[tuple(e)] for e in f[0].tolist()]) for f in self.forms)
            n, nu0 = hierarchy.moment_matrix(self.order)
            self._fast = (np.array(union, dtype=int), index, n, nu0)
        exps, index, n, nu0 = self._fast
        if len(index) != self.order:
            raise ValueError(f"n_moments must be the order ({self.order}) for the rates")
        a = np.asarray(a, dtype=float)
        mono = np.prod(a[None, :] ** exps, axis=1)
        mus = [float(c @ mono[i]) for c, i in zip(self.coefficients(u), index, strict=True)]
        ks = np.arange(2, self.order + 1)
        residual = 2.0 * ks / 3.0 * mus[0] * (nu0 + n @ a) - np.array(mus[1:])
        return mus[0], np.linalg.solve(n, residual)

    def frequency_ratio(self, a) -> float:
        """R(a): the collision frequency relative to the Maxwellian's (a = (a2, …, aK))."""
        return self.frequency(a)

    # -- order 2 -------------------------------------------------------------------------------

    def _order2(self):
        if self.order != 2:
            raise ValueError(
                f"order must be 2 for this moment; these moments are of order {self.order}"
            )

    def mu2_mu4(self, u: float, a2: float) -> tuple[float, float]:
        """(μ2, μ4) at u and a2 (order 2)."""
        self._order2()
        c2, c4 = self.coefficients(u)[:2]
        return (
            float(c2[0] + a2 * (c2[1] + a2 * c2[2])),
            float(c4[0] + a2 * (c4[1] + a2 * c4[2])),
        )

    def frequency_ratio2(self, a2: float) -> float:
        """R(a2) = 1 − a2/16 + … (order 2)."""
        c = self.frequency.coefficients
        return float(c[0] + a2 * (c[1] + a2 * c[2]))

    def tau_v_ratio(self, u: float, a2: float) -> float:
        """τ_E/τ_v at u and a2 (order 2): for constant ε (1 + ε)/2 · (1 + 3a2/16 + 9a2²/1024)
        (:func:`granulargas.theory.moments.tau_v_ratio`)."""
        self._order2()
        c = self.velocity_elastic + self.velocity_map @ self.table(u)
        return float(c[0] + a2 * (c[1] + a2 * c[2]))


def maxwell_mu2(law, u_max: float = 1.0):
    """μ2(u) of a Maxwellian (a = 0) for a law, u ↦ √(2π)/2 ∫ g³ e^{−g²/2} (1 − ε(g (2u)^{1/2})²)
    dg (the a2^0 terms of μ2; its elastic part is exactly zero), tabulated as in
    :class:`LawMoments`: a callable of u > 0 returning a float."""
    pairs, forms = _kernel_forms(2, 1)
    exps, _elastic, mat = forms[0]
    row = mat[int(np.flatnonzero(exps[:, 0] == 0)[0])]
    used = np.flatnonzero(row)
    table = law_integrals.ExcessTable(
        law_integrals.law_of("law", law), [pairs[i] for i in used], u_top=_MARGIN * u_max
    )
    index = {pq: i for i, pq in enumerate(table.pairs)}
    weights = np.zeros(len(index))
    for i in used:
        weights[index[pairs[i]]] = row[i]

    def mu2(u: float) -> float:
        return float(weights @ table(u))

    mu2.table = table
    return mu2


def _selector(indices: np.ndarray, size: int) -> np.ndarray:
    """The (len(indices), size) matrix that picks ``indices`` out of a vector of ``size``."""
    sel = np.zeros((indices.size, size))
    sel[np.arange(indices.size), indices] = 1.0
    return sel


__all__ = ["LawMoments", "maxwell_mu2"]
