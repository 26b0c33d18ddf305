"""Closed-form solutions of the kinetic equations (paper, sections 3 and 4): the zero and
first orders in δ of u(t) and a2(t) of viscoelastic spheres (eqs. ``T(t)del1``,
``u1asympsol``, ``a21gensolLi``, ``a21tsmallsol``, ``a21tlargesol``), the collisions per
particle at zero order, the rate of the high-velocity tail, and Haff's law of a constant ε.
The numerical solution of the same equations, for any restitution law, is
:func:`granulargas.theory.kinetics.solve`; the tests hold the two against each other.

Units as in :mod:`granulargas.theory.kinetics`: time in τ_c(0), u = T/T0.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special
from scipy.integrate import cumulative_simpson

from granulargas import checks
from granulargas.theory import constants, moments
from granulargas.theory.moments import haff_a2


def tau0(delta) -> float:
    """τ0 = [(16/5) q0 δ]^{-1} in units of τ_c(0) (eq. ``tau0``)."""
    delta = checks.scalar("delta", delta, low=0.0, low_open=True)
    return 1.0 / (16.0 / 5.0 * constants.Q0 * delta)


def time_grid(t) -> np.ndarray:
    """``t`` checked as the closed forms take it: a non-empty, strictly increasing 1-D array of
    finite times >= 0 (τ_c(0); float64). (:func:`granulargas.theory.kinetics.time_grid` also
    bounds them by the solver's :data:`~granulargas.theory.kinetics.T_MAX`.)"""
    arr = np.atleast_1d(checks.array("t", t, ndim=None))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times, got shape {arr.shape}")
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        raise ValueError("t must be strictly increasing")
    return arr


def u_zero_order(t, delta):
    """u0(t) = (1 + t/τ0)^{-5/3} (eq. ``T(t)del1``)."""
    times = time_grid(t)
    return (1.0 + times / tau0(delta)) ** (-5.0 / 3.0)


def u1_long_time(t, delta):
    """The paper's long-time first-order correction u1 = ((12/25) h + 2 q1)(t/τ0)^{-11/6}
    (eq. ``u1asympsol``), for t ≫ τ0. u ≈ u0 + δ u1."""
    times = time_grid(t)
    return constants.U1_PREFACTOR * (times / tau0(delta)) ** (-11.0 / 6.0)


def _scaled_expi(x: np.ndarray) -> np.ndarray:
    """e^{−x} Ei(x) for x > 0 without overflow: scipy's Ei below 40, the asymptotic series
    Σ_{k<40} k!/x^{k+1} above (its error ≈ 40!/40^41 e^{...} is below 1e-17 relative)."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    small = x < 40.0
    out[small] = np.exp(-x[small]) * special.expi(x[small])
    xs = x[~small]
    term = 1.0 / xs
    total = term.copy()
    for k in range(1, 40):
        term = term * k / xs
        total += term
    out[~small] = total
    return out


def a2_linear(t, delta):
    """a2(t) = δ a21(t) = −(12/5) w^{-1} [Li(w) − Li(w(0))] (eq. ``a21gensolLi``), with
    w = exp(z), z = (q0 δ)^{-1}(1 + t/τ0)^{1/6}, Li(e^z) = Ei(z). Evaluated as
    −(12/5)[G(z) − e^{−(z − z0)} G(z0)], G(x) = e^{−x} Ei(x), which does not overflow for any
    δ > 0 (w itself overflows double precision for δ below about 0.008)."""
    times = time_grid(t)
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    z0 = 1.0 / (constants.Q0 * d)
    z = z0 * (1.0 + times / tau0(d)) ** (1.0 / 6.0)
    g0 = _scaled_expi(np.array([z0]))[0]
    return -12.0 / 5.0 * (_scaled_expi(z) - np.exp(-(z - z0)) * g0)


def a2_short_time(t, delta):
    """a2 ≈ −h δ (1 − exp(−4t/(5 τ_E(0)))), τ_E = (3/2) τ_c (eq. ``a21tsmallsol``), t ≪ τ0."""
    times = time_grid(t)
    d = checks.scalar("delta", delta, low=0.0)
    return -constants.H * d * (1.0 - np.exp(-4.0 * times / (5.0 * 1.5)))


def a2_long_time(t, delta):
    """a2 ≈ −h δ (t/τ0)^{-1/6} (eq. ``a21tlargesol``), t ≫ τ0."""
    times = time_grid(t)
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    return -constants.H * d * (times / tau0(d)) ** (-1.0 / 6.0)


def u_first_order(t, delta, n_grid: int = 20001):
    """u0 + δ u1 uniform in t: u1 solves the first-order equation
    du1/dθ = −(8/3) u0^{3/5} u1 − (2/5) u0^{8/5} a21 + (5/3) q1 u0^{17/10} (θ = t/τ0), i.e.
    u1(θ) = (1+θ)^{-8/3} [−(2/5) ∫_0^θ a21 dθ' + 2 q1 ((1+θ)^{5/6} − 1)],
    with a21 = :func:`a2_linear`/δ; for θ ≫ 1 it tends to the paper's u1 (eq. ``u1asympsol``).
    The integral of a21 is done by Simpson's rule on a grid uniform in ln(1 + θ) of
    ``n_grid`` points."""
    n_grid = checks.integer("n_grid", n_grid, low=101, high=10**7)
    times = time_grid(t)
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    tau = tau0(d)
    theta = times / tau
    s_max = math.log1p(theta[-1]) if theta[-1] > 0 else 1e-12
    s = np.linspace(0.0, s_max, n_grid)
    th = np.expm1(s)
    a21 = a2_linear(th * tau, d) / d
    integral = cumulative_simpson(a21 * (1.0 + th), x=s, initial=0.0)
    int_at = np.interp(np.log1p(theta), s, integral)
    u1 = (1.0 + theta) ** (-8.0 / 3.0) * (
        -0.4 * int_at + 2.0 * constants.Q1 * ((1.0 + theta) ** (5.0 / 6.0) - 1.0)
    )
    return (1.0 + theta) ** (-5.0 / 3.0) + d * u1


def tail_exponent(t, delta, form: str = "paper"):
    """Rate A(t) of the high-velocity tail f̃(c, t) ~ exp[−A(t) c], c ≫ 1, t ≫ τ_c(0).

    ``form="paper"``: A = (b/δ)(1 + t/τ0)^{1/6}, b = √(π/2)(16 q0/5)^{-1} = 5π/(2^{1/10} ω0)
    (eq. ``veldiscgg1``).

    ``form="derived"``: our leading-order balance of eq. ``geneqveldis`` at large c, where the
    collision integral reduces to its loss term −π c f̃ and f̃ = e^{−A c} with
    A ∝ (1 + t/τ0)^{1/6}: (μ2/3) A + B^{-1} Ȧ = π with μ2 = ω0 δ', which gives
    A = (5π/2)/(2^{1/10} ω0 δ) (1 + t/τ0)^{1/6}, half the paper's (the same balance gives the
    known 3π/μ2 for constant ε). Which one the gas follows is for the simulations to decide
    (``docs/errata.md``, N2).
    """
    times = time_grid(t)
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    checks.choice("form", form, ("paper", "derived"))
    b = constants.B_TAIL if form == "paper" else constants.B_TAIL_DERIVED
    return b / d * (1.0 + times / tau0(d)) ** (1.0 / 6.0)


def tail_exponent_constant(epsilon, a2: float = 0.0) -> float:
    """A = 3π/μ2 of the tail f̃ ~ e^{−A c} for constant ε (van Noije & Ernst), with μ2 of the
    Sonine distribution with ``a2``: 3√(π/2)/(1 − ε²) for a2 = 0."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    return 3.0 * math.pi / moments.mu_constant(2, eps, checks.scalar("a2", a2))


def collisions_zero_order(t, delta):
    """𝒩(t) = ∫ τ_c(t)^{-1} dt = 6 τ0 [(1 + t/τ0)^{1/6} − 1] for u = u0 (∝ t^{1/6})."""
    times = time_grid(t)
    tau = tau0(delta)
    return 6.0 * tau * ((1.0 + times / tau) ** (1.0 / 6.0) - 1.0)


def temperature_time(u):
    """The temperature-based time 𝒯 = T0/T(t) = 1/u."""
    return 1.0 / checks.array("u", u, min_value=0.0)


# constant ε ------------------------------------------------------------------------------------


def haff_u(t, epsilon, a2: float | None = None):
    """Haff's law u = (1 + γ0 t)^{-2}, γ0 = (1 − ε²)/6 (1 + 3a2/16 + 9a2²/1024) in units of
    τ_c(0) (with a2 = 0 the paper's γ0; ``a2=None`` uses the first-Sonine value)."""
    times = time_grid(t)
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
    a = haff_a2(eps) if a2 is None else checks.scalar("a2", a2)
    gamma0 = moments.mu_constant(2, eps, a) / (2.0 * math.sqrt(2.0 * math.pi)) / 3.0
    return (1.0 + gamma0 * times) ** -2.0
