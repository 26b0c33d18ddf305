"""The coefficient of normal restitution ε of viscoelastic spheres (paper, section 2).

Dimensionless contract
----------------------
ε depends on the material and on the impact velocity only through

    β = A κ^{2/5} v_imp^{1/5}      (dimensionless)

because the collision m_eff ξ'' = −ρ (ξ^{3/2} + (3/2) A ξ' ξ^{1/2}), ξ(0) = 0, ξ'(0) = v_imp,
becomes x'' = −x^{3/2} − β x' x^{1/2}, x(0) = 0, x'(0) = 1 in the units
ξ = X x, t = (X/v_imp) τ, X = (m_eff v_imp²/ρ)^{2/5}, using κ = (3/2)^{5/2} ρ/m_eff.
(The derivation and the integrator are documented in the Rust core,
``granulargas-core/src/restitution/collision.rs``.)

:func:`epsilon` evaluates ε(β) by

* ``method="series"``: the paper's 1 − C1 β + C2 β² (C1, C2 from their closed forms);
* ``method="pade"``: the Padé approximant of Müller & Pöschel, PRE 84, 021302 (2011), in √β;
* ``method="exact"``: integration of the collision (Taylor-series method, machine precision);
* ``method="table"``: the fast interpolant of the exact ε that the engines use
  (a-posteriori error bound from :func:`table_info`, about 1e-13).

and two end conditions: ``end="force"`` (the spheres separate when the total force vanishes,
as clamped DEM codes compute it) and ``end="overlap"`` (when ξ returns to 0). The two differ
by (4/15) β^{5/2} + O(β^{7/2}).

The restitution models that the theory and the engines take (:class:`granulargas.Viscoelastic`,
:class:`granulargas.Constant`) are in :mod:`granulargas.models`.

Layer 1 (mechanics), the lowest above the foundation: imports only :mod:`granulargas.checks`
and ``granulargas._core``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev
from scipy import optimize, special

from granulargas import _core, checks

METHODS = ("series", "pade", "exact", "table")
MODEL_METHODS = ("series", "pade", "exact")

#: Largest β accepted by every method. ε falls as β^{-5/3} (force) and β^{-5} (overlap) for
#: large β, to 6e-4 and 5e-10 at β = 100; no collision of interest lies beyond.
BETA_LIMIT = _core.beta_limit()

#: End of the decreasing branch of the second-order series, β = 5/(6 C1); models refuse the
#: series beyond it.
SERIES_BETA_MAX = _core.series_beta_max()

#: Padé coefficients of Müller & Pöschel (2011), numerator and denominator in s = √β
#: (as published; the paper under reproduction does not contain them). Also in the Rust core.
PADE_NUMERATOR = (1.0, 1.07232, 0.574198, 0.141552)
PADE_DENOMINATOR = (1.0, 1.07232, 1.72765, 1.37842, 1.19449, 0.467273, 0.235585)

#: Documented accuracy of the Padé approximant against the exact ε (end = force), as
#: (β_max, bound on |ε_pade − ε_exact| for 0 <= β <= β_max); measured here on a grid of 20001
#: log-spaced β (``docs/restitution.md``) and checked by the tests.
PADE_ERROR_BOUNDS = ((0.1, 3e-7), (0.3, 3e-6), (1.0, 1.1e-4), (16.0, 7e-4))


def c1() -> float:
    """C1 = Γ(3/5) √π / (2^{1/5} 5^{2/5} Γ(21/10)) (paper eq. ``C1C2``), from scipy's Γ."""
    return float(special.gamma(0.6) * math.sqrt(math.pi) / (2**0.2 * 5**0.4 * special.gamma(2.1)))


def c2() -> float:
    """C2 = (3/5) C1² (paper eq. ``C1C2``)."""
    return 0.6 * c1() ** 2


def epsilon(beta, method: str = "exact", end: str = "force"):
    """Coefficient of normal restitution ε(β).

    Parameters
    ----------
    beta : float or array_like of float, any shape
        Dimensionless dissipation β = A κ^{2/5} v_imp^{1/5}, in [0, :data:`BETA_LIMIT`] = [0, 100].
        The series is returned as it is (not a restitution coefficient beyond β ≈ 0.72).
    method : {"series", "pade", "exact", "table"}
    end : {"force", "overlap"}
        End condition of the collision; used by "exact" and "table" only.

    Returns
    -------
    float or numpy.ndarray of float64, same shape as ``beta``
    """
    checks.choice("method", method, METHODS)
    checks.choice("end", end, checks.ALLOWED_ENDS)
    b = checks.array("beta", beta, max_value=BETA_LIMIT)
    out = _core.epsilon(np.asarray(b, dtype=np.float64, order="C"), method, end)
    return checks.shaped_like(out, beta)


def collision(beta: float, end: str = "force") -> dict:
    """One exactly integrated collision in dimensionless units.

    Returns a dict with ``epsilon``, ``duration`` (in units of X/v_imp),
    ``max_compression`` and ``final_compression`` (in units of X = (m_eff v_imp²/ρ)^{2/5}),
    ``dissipated_energy`` (units of m_eff v_imp²; 1/2 = ε²/2 + (2/5) x_end^{5/2} + it) and
    ``steps``.
    """
    checks.choice("end", end, checks.ALLOWED_ENDS)
    b = checks.scalar("beta", beta, low=0.0, high=BETA_LIMIT)
    return _core.collision(b, end)


def table_info(end: str = "force") -> dict:
    """The fast table of ``end``: ``error_bound`` (a bound on |table − exact|), ``beta_max``
    (beyond it the integrator is used), ``panels`` and ``degree``."""
    checks.choice("end", end, checks.ALLOWED_ENDS)
    return _core.table_info(end)


def pade_series_coefficients(order: int = 8) -> np.ndarray:
    """Taylor coefficients in s = √β of the Padé approximant (exact rational arithmetic in
    floats: P/Q expanded by the recurrence h_k = p_k − Σ_{j≥1} q_j h_{k−j})."""
    order = checks.integer("order", order, low=0, high=64)
    p = np.zeros(order + 1)
    p[: len(PADE_NUMERATOR)] = PADE_NUMERATOR[: order + 1]
    q = np.zeros(order + 1)
    q[: len(PADE_DENOMINATOR)] = PADE_DENOMINATOR[: order + 1]
    h = np.zeros(order + 1)
    for k in range(order + 1):
        h[k] = p[k] - sum(q[j] * h[k - j] for j in range(1, k + 1))
    return h


def _affine_to_monomial(coef_t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Monomial coefficients in x of a Chebyshev series in t = (2x − lo − hi)/(hi − lo)."""
    return chebyshev.Chebyshev(coef_t, domain=[lo, hi]).convert(kind=np.polynomial.Polynomial).coef


def _cheb_fit(f, lo: float, hi: float, degree: int) -> np.ndarray:
    """Monomial coefficients (about 0) of the Chebyshev interpolant of f on [lo, hi]."""
    n = degree + 1
    t = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    x = lo + 0.5 * (hi - lo) * (t + 1.0)
    return _affine_to_monomial(chebyshev.chebfit(t, f(x), degree), lo, hi)


def series_coefficients(end: str = "overlap", order: int = 4) -> np.ndarray:
    """Coefficients of the small-β expansion of the exact ε, obtained from the integrator.

    ``end="overlap"``: ε is analytic in β (the parametrised equations of motion and the end
    condition are analytic in β); returns ``h[0..order]`` with ε = Σ_k h[k] β^k. Computed from
    the Chebyshev interpolant of degree 20 of the exact ε on β ∈ [−0.2, 0.2], the collision
    being continued analytically to β < 0 (a viscous force that feeds energy in), which keeps
    the conversion to the monomial basis well conditioned.

    ``end="force"``: half-integer powers appear; returns ``g[0..n]`` with ε = Σ_k g[k] s^k,
    s = √β, n = min(2 order + 1, 9). The force vanishes at x = β ε (y² = β ε), before the
    overlap does, and the attractive tail the overlap end integrates beyond that point gives
    ε_force − ε_overlap = (4/15) β^{5/2} ε^{3/2} (1 + O(β^{5/2})) (``docs/errata.md``, N1;
    checked numerically in the tests). Hence, through s^9, g[2k] = h[k] and
    g[5] = 4/15, g[7] = (2/5) h1 = −(2/5) C1, g[9] = (4/15)((3/2) h2 + (3/8) h1²)
    (the expansion of (4/15) ε^{3/2}); s^10 would need the O(β^{5/2}) correction.
    """
    checks.choice("end", end, checks.ALLOWED_ENDS)
    order = checks.integer("order", order, low=0, high=8)
    h = _cheb_fit(lambda b: _core.epsilon_continued(np.asarray(b, dtype=np.float64)), -0.2, 0.2, 20)
    if end == "overlap":
        return h[: order + 1]
    g = np.zeros(10)
    g[0:10:2] = h[:5]
    g[5] = 4.0 / 15.0
    g[7] = 4.0 / 15.0 * 1.5 * h[1]
    g[9] = 4.0 / 15.0 * (1.5 * h[2] + 0.375 * h[1] ** 2)
    return g[: min(2 * order + 1, 9) + 1]


def beta_from_epsilon(eps, method: str = "exact", end: str = "force"):
    """Inverse of ε(β): the β at which the restitution coefficient equals ``eps``.

    ``eps`` in [ε(100), 1]; for ``method="series"`` in [1 − C1²/(4 C2), 1], the decreasing
    branch of the series. Scalar or array (same shape back).
    """
    checks.choice("method", method, METHODS)
    e = checks.array("epsilon", eps, max_value=1.0)
    if e.size and e.min() <= 0.0:
        raise ValueError(f"epsilon = {float(e.min())!r} is out of range; allowed: (0, 1]")
    hi = SERIES_BETA_MAX if method == "series" else BETA_LIMIT
    e_hi = float(epsilon(hi, method=method, end=end))
    if e.size and e.min() < e_hi:
        raise ValueError(
            f"epsilon must be >= {e_hi:.6g} for method={method!r}, end={end!r} "
            f"(the value at beta = {hi:.6g})"
        )

    def one(target: float) -> float:
        if target == 1.0:
            return 0.0
        return optimize.brentq(
            lambda b: float(epsilon(b, method=method, end=end)) - target,
            0.0,
            hi,
            xtol=1e-15,
            rtol=4 * np.finfo(float).eps,
        )

    out = np.vectorize(one, otypes=[float])(e) if e.ndim else np.asarray(one(float(e)))
    return checks.shaped_like(out, eps)


@dataclass(frozen=True)
class DissipationFit:
    """Result of :func:`fit_dissipation`: the dissipative constant ``A`` [s], its standard
    error ``stderr`` [s] (NaN for a single point), the rms residual in ε and the number of
    points ``n``."""

    A: float
    stderr: float
    rms_residual: float
    n: int


def fit_dissipation(v_imp, eps, kappa: float, method: str = "exact", end: str = "force"):
    """Fit the dissipative constant A [s] to measured restitution coefficients.

    Parameters
    ----------
    v_imp : array_like, shape (n,)
        Impact velocities [m/s], > 0.
    eps : array_like, shape (n,)
        Measured restitution coefficients at ``v_imp``, in (0, 1].
    kappa : float
        κ [m^{-1/2} s^{-2}] of the contact (:attr:`granulargas.contact.Contact.kappa`).

    A single point is inverted exactly (β from ε, then A = β / (κ^{2/5} v^{1/5})); several
    points are fitted by nonlinear least squares in ε, started from the median of the
    single-point inversions. Returns a :class:`DissipationFit`.
    """
    checks.choice("method", method, METHODS)
    kappa = checks.scalar("kappa", kappa, low=0.0, low_open=True)
    v = np.atleast_1d(checks.array("v_imp", v_imp))
    e = np.atleast_1d(checks.array("epsilon", eps))
    if v.ndim != 1 or e.shape != v.shape:
        raise ValueError(
            f"v_imp and epsilon must be 1-D arrays of equal length, got shapes "
            f"{v.shape} and {e.shape}"
        )
    if v.size == 0 or v.min() <= 0.0:
        raise ValueError("v_imp must be a non-empty array of values > 0")
    scale = kappa**0.4 * v**0.2
    a_single = np.asarray(beta_from_epsilon(e, method=method, end=end)) / scale
    if v.size == 1:
        return DissipationFit(float(a_single[0]), math.nan, 0.0, 1)
    a0 = float(np.median(a_single))
    unit = a0 if a0 > 0 else 1.0

    def residual(x):
        return np.asarray(epsilon(np.abs(x[0]) * unit * scale, method=method, end=end)) - e

    res = optimize.least_squares(residual, x0=[a0 / unit], x_scale=[1.0], xtol=1e-14)
    a_hat = abs(float(res.x[0])) * unit
    dof = max(v.size - 1, 1)
    s2 = float(res.fun @ res.fun) / dof
    jac = res.jac[:, 0] / unit
    stderr = math.sqrt(s2 / float(jac @ jac)) if float(jac @ jac) > 0 else math.nan
    return DissipationFit(a_hat, stderr, math.sqrt(float(res.fun @ res.fun) / v.size), v.size)
