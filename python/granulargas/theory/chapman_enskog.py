"""Self-diffusion from the Chapman–Enskog solution in successive Sonine approximations
(1 … 4 terms), for elastic, constant-ε and viscoelastic gases in the homogeneous cooling
state (HCS), with the cooling term and with a non-Maxwellian bath f̃ = φ(1 + a2 S2 + a3 S3 + …).

Equations
---------
Tagged particles (mechanically equal to the others) in a homogeneous bath
f(v, t) = n v0^{-3} f̃(c), c = v/v0, v0 = (2T/m)^{1/2}, dT/dt = −ζT. The tagged distribution
f_s = x_s f − A·∇x_s (x_s = n_s/n) gives, to first order in the gradient,
∂_t A − J[A, f] = f v, with J the linear Boltzmann–Lorentz operator (weak form
∫ψ(v1) J[A, f] dv1 = σ² ∫dv1 dv2 de Θ(−v12·e) |v12·e| A(v1) f(v2) [ψ(v1*) − ψ(v1)], valid
for any ε(g)) and ∂_t at fixed v acting through T(t). With A(v, T) = σ^{-2} v0^{-3} 𝒜(c) and
∂_t v0 = −(ζ/2) v0:

    (ζ*/2) ∇_c·(c 𝒜) − J̃[𝒜] = c f̃(c),    ζ* = ζ/(nσ² v0) = (2/3) μ2,

μ2 the second moment of the collision integral of the bath (μ2 = √(2π)(1 − ε²) for a
Maxwellian and constant ε; :func:`granulargas.theory.moments.sonine_kernel`), and Fick's
law j_s = −nD∇x_s gives D = (v0/(3nσ²)) ∫ c·𝒜 dc. With 𝒜 = φ(c) c Σ_{l<K} d_l L_l(c²),
L_l = L_l^{(3/2)}, and the test functions c L_k(c²), k < K (Galerkin):

    Σ_l (T_kl + M_kl) d_l = b_k,
    T_kl = −(ζ*/2) ∫ φ c² L_l (L_k + 2c² L_k′) dc        (∇·(c𝒜) integrated by parts),
    M_kl = −∫dc1 dc2 de Θ g φ(c1) L_l(c1²) f̃(c2) [c1·c1* L_k(c1*²) − c1² L_k(c1²)],
    b_k  = ∫ c² L_k(c²) f̃(c) dc,

g = |c12·e|, c1* = c1 + (1 + ε(g v0)) g e/2. Orthogonality, ∫ φ c² L_l dc = (3/2) δ_l0,
leaves D = v0 d_0/(2nσ²). The elastic first approximation (K = 1, Maxwellian) is
Chapman & Cowling's D_1 = 3/(8nσ²) (T/(πm))^{1/2} = 3 v0/(8√(2π) nσ²), d_0 = 3/(4√(2π));
everything here is D/D_1 = (4√(2π)/3) d_0, D_1 at the same temperature and density. D_1 is
the unit D0 = T τ_E/m of :mod:`granulargas.theory.diffusion` at that temperature.

One term. M_00 = 2√(2π) τ_E/τ_v and T_00 = −(3/4) ζ* = −2√(2π) ζτ_E/2, so
D/D_1 = 1/(τ_E/τ_v − ζτ_E/2): the cooling-corrected D = (T/m)/(1/τ_v − ζ/2) of
``docs/errata.md`` (N4). For constant ε and a Maxwellian bath τ_E/τ_v = (1 + ε)/2 and
ζτ_E = (1 − ε²)/2 (so ζτ_v = 1 − ε), whence D/D_1 = 4/(1 + ε)² exactly, 2/(1 + ε) without
the cooling term (:func:`one_term_constant`). With a non-Maxwellian bath the one-term
τ_E/τ_v = (1 + ε)/2 · (1 − a2/32 − a3/128 − …) (constant ε; the tagged particle weighted by φ,
the bath by f̃; b_0 = 3/2 whatever the a_k), not the (1 + 3a2/16 + …) of the velocity
autocorrelation with f̃ for both particles (:func:`granulargas.theory.moments.tau_v_ratio`, the
τ_v of :mod:`granulargas.theory.diffusion`): the two are first approximations in different
bases; only K → ∞ is basis-free. (Beyond one term the bath also drives the higher terms
directly: b_1 = −(15/4) a2, b_2 = (105/16)(a2 − a3), ….)

What is computed how
--------------------
The Gaussian integrals of M_kl are done exactly by
:func:`granulargas.theory.moments.expectation` (cached per (k, l, order)): M_kl =
√(2π) Σ κ a^n I_{jm} with I_{jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg. The normalisation used
is ∫dc1 dc2 de Θ(−c12·e)|c12·e| φ(c1) φ(c2) w1 w ψ = 2√(2π) Σ E-coefficient · a^n I_{jm}; for
ψ = w1 = w = 1 it gives 2√(2π) = π⟨|c12|⟩ (⟨|c12|⟩ = (8/π)^{1/2} for a relative velocity of
unit variance per component). The tests check M_kl, T_kl (without the integration by parts),
b_k and ζ* against Monte Carlo sampling of c1, c2, e (constant ε with a2, a3 ≠ 0, and
viscoelastic ε), and the elastic M_kl and D for 1 … 4 terms against an exact reduction by a
different route (isotropic hard-sphere scattering in the centre-of-mass frame), which gives
[D]_2/[D]_1 = 59/58. T_kl and b_k are exact rationals (Gaussian moments
∫φ c^{2n} dc = (2n + 1)!!/2^n). The g integrals are Γ functions for constant ε, the
composite quadrature of :mod:`granulargas.theory.law_integrals` (split at the law's
breakpoints) for any other law, and Gauss–Legendre quadrature in g^{1/5} for a plain callable
(:func:`granulargas.theory.moments.quadrature_integrals`).

Convergence in K. For elastic particles and a Maxwellian bath M is symmetric positive
definite, so the successive approximations increase (Rayleigh–Ritz on nested spaces:
1, 59/58, … → about 1.019). With inelasticity M + T is not symmetric and nothing makes the
sequence monotone. With the cooling term the large-c balance (ζ*/2) c ∂_c𝒜 ≈ −ν(c) 𝒜
(ν ≈ πc, the loss rate of a fast particle; the gain term neglected, as for the HCS tail)
gives an exponential tail 𝒜 ∼ e^{−2πc/ζ*}, like the HCS distribution's own: 𝒜/φ^{1/2} is not
square integrable, and the Gaussian-weighted basis approximates 𝒜 only asymptotically. For
weak dissipation (ε = 0.9: the tail takes over near c ≈ 20) that is irrelevant; at ε = 0.5
the four approximations still oscillate by about
±1 % (without the cooling term, where the tail is Gaussian, they converge monotonically).

Viscoelastic particles: ε depends on g v0, so 𝒜 depends on T also through δ' = δ(2u)^{1/10}
(and, along the HCS, through a2(t), a3(t)). That is treated as quasi-static: the extra
∂_t term, (∂𝒜/∂δ') dδ'/dt = −(ζ/10) δ' ∂𝒜/∂δ', is O(δ'²) relative to J̃ (ζ* itself is O(δ'))
and neglected, as is ∂_t through the a_k (also O(δ'²)). Any other law with an ε that depends
on the impact speed is treated the same way (𝒜 at the instantaneous T), which neglects
∂_t 𝒜 = −ζT ∂𝒜/∂T, of relative order ζτ_E (∝ 1 − ε²) times the dependence of 𝒜 on ln T.

Units: D/D_1 dimensionless; :func:`diffusion_along` gives D(t)/D0 with D0 = D_1 at T0 (the
unit of :mod:`granulargas.theory.diffusion`), D/D0 = (D/D_1) u^{1/2} at fixed density.

May import: what the theory may (:mod:`granulargas.theory`); here checks, models,
hierarchy, kinetics, law_integrals, moments and sonine.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np
import sympy as sp

from granulargas import checks, models
from granulargas.theory import diffusion as first_approximation
from granulargas.theory import hierarchy, kinetics, law_integrals, moments, sonine

#: The most Sonine terms of 𝒜 (the Laguerre polynomials L_0 … L_3 of index 3/2).
MAX_TERMS = 4
#: The index α of the Laguerre polynomials L_l^{(α)} of the expansion of 𝒜 (3D, vector).
ALPHA = Fraction(3, 2)
#: The most bath coefficients a2 … a_K (K = moments.MAX_ORDER), as in moments.mu_sonine.
MAX_BATH = moments.MAX_ORDER - 1

_P = sp.Symbol("P", real=True)  # transverse part of c1²
_Z = sp.Symbol("z", real=True)  # c1_z
_ZS = sp.Symbol("zstar", real=True)  # c1*_z
_SQRT_2PI = math.sqrt(2.0 * math.pi)


# ---------------------------------------------------------------------------------------------
# exact pieces
# ---------------------------------------------------------------------------------------------


def _laguerre_expr(k: int, x):
    return sum(
        (
            sp.Rational(c.numerator, c.denominator) * x**j
            for j, c in enumerate(moments.laguerre_coefficients(k, ALPHA))
        ),
        sp.Integer(0),
    )


def _poly_mul(p: tuple, q: tuple) -> list:
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def _gauss_mean(poly) -> Fraction:
    """∫ φ(c) Σ_n p_n c^{2n} dc, exact: ∫ φ c^{2n} dc = (2n + 1)!!/2^n."""
    return sum((p * sonine.nu_exact(0, 2 * n) for n, p in enumerate(poly)), Fraction(0))


@cache
def cooling_element(k: int, ell: int) -> Fraction:
    """t_kl = ∫ φ c² L_l(c²) [L_k(c²) + 2c² L_k′(c²)] dc (exact), with T_kl = −(ζ*/2) t_kl."""
    k = checks.integer("k", k, low=0, high=MAX_TERMS - 1)
    ell = checks.integer("ell", ell, low=0, high=MAX_TERMS - 1)
    lk = moments.laguerre_coefficients(k, ALPHA)
    ll = moments.laguerre_coefficients(ell, ALPHA)
    # x (L_k + 2x L_k'): coefficient of x^{j+1} is (1 + 2j) c_j
    inner = [Fraction(0)] + [(1 + 2 * j) * c for j, c in enumerate(lk)]
    return _gauss_mean(_poly_mul(tuple(inner), ll))


@cache
def source_element(k: int, order: int) -> tuple[Fraction, ...]:
    """(β_0, β_2, …, β_order) of b_k = β_0 + Σ_j β_j a_j = ∫ c² L_k(c²) f̃ dc for
    f̃ = φ(1 + Σ_{j=2}^{order} a_j S_j) (exact; β_0 = (3/2) δ_k0)."""
    k = checks.integer("k", k, low=0, high=MAX_TERMS - 1)
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER)
    base = (Fraction(0), *moments.laguerre_coefficients(k, ALPHA))  # x L_k
    out = [_gauss_mean(base)]
    for j in range(2, order + 1):
        out.append(_gauss_mean(_poly_mul(base, sonine.sonine_coefficients(j))))
    return tuple(out)


@cache
def collision_element(
    k: int, ell: int, order: int
) -> dict[tuple[tuple[int, ...], int, int], Fraction]:
    """κ of M_kl = √(2π) Σ κ Π a^n I_{jm} (exact rationals keyed by (exponents of a2 …
    a_order, j, m)), I_{jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g)^j dg; linear in the a (only the
    bath particle carries f̃). From :func:`granulargas.theory.moments.expectation` with
    w1 = L_l(c1²), ψ = c1·c1* L_k(c1*²) − c1² L_k(c1²): M_kl = −2√(2π) Σ E-coefficient·a^n I."""
    k = checks.integer("k", k, low=0, high=MAX_TERMS - 1)
    ell = checks.integer("ell", ell, low=0, high=MAX_TERMS - 1)
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER)
    c1sq = _P + _Z**2
    c1ssq = _P + _ZS**2
    w1 = _laguerre_expr(ell, c1sq)
    psi = (_P + _Z * _ZS) * _laguerre_expr(k, c1ssq) - c1sq * _laguerre_expr(k, c1sq)
    return {key: -2 * v for key, v in moments.expectation(w1, psi, order).items()}


@dataclass(frozen=True)
class _Tensors:
    """Float64 arrays of the exact kernels for ``terms`` and a bath of ``order``."""

    monomials: np.ndarray  # (n_mono, order − 1) exponents of a2 … a_order
    pairs: tuple  # ((j, m), …) of the g integrals
    collision: np.ndarray  # (terms, terms, n_mono, n_pair), times √(2π)
    mu2: np.ndarray  # (n_mono, n_pair), times √(2π)
    cooling: np.ndarray  # (terms, terms): t_kl
    source: np.ndarray  # (terms, order): β_0, β_2, …


@cache
def _tensors(terms: int, order: int) -> _Tensors:
    kernels = {
        (k, ell): collision_element(k, ell, order) for k in range(terms) for ell in range(terms)
    }
    mu2_kernel = moments.sonine_kernel(2, order)
    monos = sorted(
        {n for kern in kernels.values() for n, _, _ in kern} | {n for n, _, _ in mu2_kernel}
    )
    pairs = sorted(
        set().union(*(moments.kernel_pairs(kern) for kern in kernels.values()))
        | moments.kernel_pairs(mu2_kernel)
    )
    mi = {n: i for i, n in enumerate(monos)}
    pi = {p: i for i, p in enumerate(pairs)}
    coll = np.zeros((terms, terms, len(monos), len(pairs)))
    for (k, ell), kern in kernels.items():
        for (n, j, m), kappa in kern.items():
            coll[k, ell, mi[n], pi[(j, m)]] += float(kappa)
    mu2 = np.zeros((len(monos), len(pairs)))
    for (n, j, m), kappa in mu2_kernel.items():
        mu2[mi[n], pi[(j, m)]] += float(kappa)
    cooling = np.array(
        [[float(cooling_element(k, ell)) for ell in range(terms)] for k in range(terms)]
    )
    source = np.array([[float(b) for b in source_element(k, order)] for k in range(terms)])
    arrays = (
        np.array(monos, dtype=int).reshape(len(monos), order - 1),
        coll * _SQRT_2PI,
        mu2 * _SQRT_2PI,
        cooling,
        source,
    )
    for a in arrays:
        a.setflags(write=False)
    return _Tensors(arrays[0], tuple(pairs), *arrays[1:])


# ---------------------------------------------------------------------------------------------
# input
# ---------------------------------------------------------------------------------------------


def _restitution(restitution):
    """A constant ε (float), a law whose ε depends on the speed, or a callable ε(v_imp)."""
    if restitution is None:
        return 1.0
    if isinstance(restitution, models.RestitutionLaw):
        eps = restitution.constant_epsilon
        return restitution if eps is None else float(eps)
    if isinstance(restitution, bool | np.bool_) or isinstance(restitution, str | bytes):
        raise ValueError(
            f"restitution must be None, a number in (0, 1], a restitution law "
            f"(granulargas.models.RestitutionLaw) or a callable eps(v_imp), got {restitution!r}"
        )
    if isinstance(restitution, numbers.Real):
        return checks.scalar("restitution", restitution, low=0.0, high=1.0, low_open=True)
    if callable(restitution):
        return restitution
    raise ValueError(
        "restitution must be None, a number in (0, 1], a restitution law "
        f"(granulargas.models.RestitutionLaw) or a callable eps(v_imp), got {restitution!r}"
    )


def _bath(a) -> np.ndarray:
    """(a2, …, a_order) with order >= 2 (a Maxwellian as a2 = 0)."""
    if isinstance(a, str | bytes):
        raise ValueError(f"a must be a sequence (a2, a3, ...) of real numbers, got {a!r}")
    arr = np.atleast_1d(checks.array("a", a, min_value=None, ndim=None))
    if arr.ndim != 1 or arr.size > MAX_BATH:
        raise ValueError(
            f"a must hold (a2, ..., aK) with at most {MAX_BATH} entries (K <= "
            f"{moments.MAX_ORDER}), got shape {arr.shape}"
        )
    return arr if arr.size else np.zeros(1)


def _terms(terms) -> int:
    return checks.integer("terms", terms, low=1, high=MAX_TERMS)


def _flag(name: str, value) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _integrals(eps, pairs, v0: float, n_nodes: int) -> np.ndarray:
    """I_jm for a constant ε (closed form), a law (split at its breakpoints,
    :mod:`granulargas.theory.law_integrals`) or a plain callable (Gauss–Legendre in g^{1/5}
    with ``n_nodes``)."""
    if isinstance(eps, float):
        ints = moments.maxwell_integrals(pairs, eps)
    elif isinstance(eps, models.RestitutionLaw):
        ints = law_integrals.integrals(eps, pairs, v0)
    else:
        ints = moments.quadrature_integrals(lambda g: eps(g * v0), pairs, n_nodes)
    return np.array([ints[p] for p in pairs])


# ---------------------------------------------------------------------------------------------
# the Galerkin system
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Galerkin:
    """The Galerkin system Σ_l (T_kl + M_kl) d_l = b_k of K terms (module docstring).

    Attributes
    ----------
    collision : ndarray, shape (K, K)
        M_kl (the weak form of −J̃).
    cooling : ndarray, shape (K, K)
        T_kl = −(ζ*/2) t_kl (zero with ``cooling=False``).
    source : ndarray, shape (K,)
        b_k.
    zeta : float
        ζ* = ζ/(nσ² v0) = (2/3) μ2 of the bath (whether or not the cooling term is kept).
    coefficients : ndarray, shape (K,)
        d_l.
    ratio : float
        D/D_1 = (4√(2π)/3) d_0.
    """

    collision: np.ndarray
    cooling: np.ndarray
    source: np.ndarray
    zeta: float
    coefficients: np.ndarray
    ratio: float


def _assemble(tens: _Tensors, terms: int, a: np.ndarray, ints: np.ndarray, cooling: bool):
    amono = np.prod(a[None, :] ** tens.monomials, axis=1)
    coll = np.einsum("klmp,m,p->kl", tens.collision[:terms, :terms], amono, ints)
    zeta = 2.0 / 3.0 * float(amono @ tens.mu2 @ ints)
    cool = -0.5 * zeta * tens.cooling[:terms, :terms] if cooling else np.zeros((terms, terms))
    src = tens.source[:terms] @ np.concatenate(([1.0], a))
    d = np.linalg.solve(coll + cool, src)
    ratio = 4.0 * _SQRT_2PI / 3.0 * float(d[0])
    return Galerkin(coll, cool, src, zeta, d, ratio)


def system(
    restitution=None,
    terms: int = 1,
    a=(),
    v0: float = 1.0,
    cooling: bool = True,
    n_nodes: int = 200,
) -> Galerkin:
    """The Galerkin system of ``terms`` Sonine terms and its solution (:class:`Galerkin`).

    Parameters
    ----------
    restitution : None, float, restitution law or callable
        None: elastic; a number or a law with a constant ε (``law.constant_epsilon``):
        constant ε in (0, 1]; any other law (:class:`~granulargas.models.RestitutionLaw`; its
        g integrals split at its breakpoints) or a vectorised callable ε(v_imp) of the impact
        velocity (reduced units), with ``v0`` the thermal velocity in those units (the impact
        velocity of a pair with normal relative velocity g, thermal units, is g v0; for a
        viscoelastic law built with δ' = δ(2u)^{1/10}, v0 = 1).
    terms : int
        K in [1, 4].
    a : sequence of float
        The bath's Sonine coefficients (a2, a3, …), at most 5; empty: Maxwellian.
    v0 : float
        > 0 (used for a law or callable ``restitution`` only).
    cooling : bool
        Keep the cooling term T (False: the Boltzmann–Lorentz problem of a bath at fixed T).
    n_nodes : int
        Gauss–Legendre nodes of the g quadrature (a plain callable ``restitution``).
    """
    eps = _restitution(restitution)
    terms = _terms(terms)
    bath = _bath(a)
    v0 = checks.scalar("v0", v0, low=0.0, low_open=True)
    cooling = _flag("cooling", cooling)
    n_nodes = checks.integer("n_nodes", n_nodes, low=20, high=5000)
    tens = _tensors(terms, bath.size + 1)
    return _assemble(tens, terms, bath, _integrals(eps, tens.pairs, v0, n_nodes), cooling)


def diffusion(restitution=None, terms: int = 1, a=(), v0: float = 1.0, cooling: bool = True):
    """D/D_1 in the Sonine approximation of ``terms`` terms (D_1 = 3/(8nσ²)(T/(πm))^{1/2},
    the elastic first approximation at the same temperature and density); parameters as in
    :func:`system`. Float."""
    return system(restitution, terms, a, v0, cooling).ratio


def convergence(
    restitution=None, a=(), max_terms: int = MAX_TERMS, v0: float = 1.0, cooling: bool = True
) -> np.ndarray:
    """D/D_1 for 1, 2, …, ``max_terms`` terms: float64 array, shape (max_terms,)."""
    max_terms = checks.integer("max_terms", max_terms, low=1, high=MAX_TERMS)
    return np.array([diffusion(restitution, k, a, v0, cooling) for k in range(1, max_terms + 1)])


def one_term_constant(epsilon, cooling: bool = True) -> float:
    """The closed form of one term for constant ε and a Maxwellian bath: D/D_1 = 4/(1 + ε)²
    (= (2/(1 + ε))/(1 − ζτ_v/2) with ζτ_v = 1 − ε), or 2/(1 + ε) = τ_v/τ_E without the cooling
    term."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
    cooling = _flag("cooling", cooling)
    return 4.0 / (1.0 + eps) ** 2 if cooling else 2.0 / (1.0 + eps)


def diffusion_hcs(
    epsilon, terms: int = 1, order: int = 3, linear: bool = True, cooling: bool = True
) -> float:
    """D/D_1 for constant ε (in (0, 1], or a law: its scaling state's ε,
    :func:`granulargas.theory.hierarchy.scaling_epsilon`) with the bath of the scaling state
    (:func:`granulargas.theory.hierarchy.scaling_state` of ``order`` 2 … 5, ``linear`` or
    quadratic) and ``terms`` Sonine terms."""
    eps = hierarchy.scaling_epsilon(epsilon)
    terms = _terms(terms)
    state = hierarchy.scaling_state(eps, order=order, linear=_flag("linear", linear))
    return diffusion(eps, terms, state.a, cooling=cooling)


def diffusion_along(solution, terms: int = 1, cooling: bool = True) -> np.ndarray:
    """D(t)/D0 along a solution of :func:`granulargas.theory.kinetics.solve` of a law (the
    exact ε at the impact speeds g (2u)^{1/2}; e.g. the legacy ``model="full"`` or
    ``"constant"``), any ``order``, with the solution's a2(t), a3(t), … as the bath; D0 = D_1 at
    T0 (the unit of :mod:`granulargas.theory.diffusion`), so D/D0 = (D/D_1) u^{1/2}. Float64,
    shape (len(t),).

    The temperature dependence of ε is quasi-static (module docstring). The exact kernels are
    built once; per time point only the g integrals (quadrature of the law at
    v0 = (2u)^{1/2}; a closed form for a constant ε) change."""
    if not isinstance(solution, kinetics.KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    if solution.model == "paper":
        raise ValueError(
            "solution must be a law's, got model 'paper' (its δ-expanded tables have no exact "
            "ε to integrate)"
        )
    terms = _terms(terms)
    cooling = _flag("cooling", cooling)
    order = solution.order
    a = np.column_stack([solution.coefficient(k) for k in range(2, order + 1)])
    tens = _tensors(terms, order)
    out = np.empty(solution.t.size)
    eps = _restitution(solution.law)
    for i, u in enumerate(solution.u):
        ints = _integrals(eps, tens.pairs, math.sqrt(2.0 * u), 200)
        out[i] = _assemble(tens, terms, a[i], ints, cooling).ratio
    return out * np.sqrt(solution.u)


def msd_along(solution, terms: int = 4, cooling: bool = True, n_grid: int = 4001) -> np.ndarray:
    """⟨Δr²(t)⟩ = 6 ∫_0^t D dt' (units D0 τ_c(0)) at the solution's times, with D of
    :func:`diffusion_along` (``terms`` Sonine terms), integrated as
    :func:`granulargas.theory.diffusion.msd` does (on ``n_grid`` points in ln(1 + t))."""
    terms = _terms(terms)
    cooling = _flag("cooling", cooling)
    return first_approximation.msd(
        solution, n_grid=n_grid, coefficient=lambda fine: diffusion_along(fine, terms, cooling)
    )


__all__ = [
    "ALPHA",
    "MAX_BATH",
    "MAX_TERMS",
    "Galerkin",
    "collision_element",
    "convergence",
    "cooling_element",
    "diffusion",
    "diffusion_along",
    "diffusion_hcs",
    "msd_along",
    "one_term_constant",
    "source_element",
    "system",
]
