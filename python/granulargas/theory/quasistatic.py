"""The linear stability of a cooling gas whose ε depends on the impact speed (e.g. viscoelastic
particles), quasi-statically along a solution of the kinetic equations: the critical box sizes
as the gas cools and ε → 1, when a box becomes stable again, and the sizes beyond which a box
is unstable at the start.

Quasi-static: at each time of a ``kinetics.solve(law, t)`` solution the cooling rate per
collision is the solution's own, ζ/(ωR) = (2/3)(8π)^{-1/2} μ2/R(a2) (exactly −d ln u/d𝒩 of
the kinetic equations), and η*, γ*, κ*, μ*, p*, ζ_U are GD's (:mod:`.transport`) at the
effective constant ε_eff whose GD cooling rate equals it (with the solution's a2, or GD's
a2(ε_eff)). ε depends on T through the thermal speed, so χ_T = 1/2 + ∂ln μ2/∂ln T (at fixed
a2; viscoelastic: (1/10) ∂ln μ2/∂ln δ′ with δ′ = δ(2u)^{1/10}, → 0.6 in all as δ′ → 0) and
p_T = p* + 2φχ ∂ε_eff/∂ln T in the linear equations of :mod:`.hydrodynamics`. Neglected: the
explicit time dependence of the coefficients (relative order ζ/ω per collision, the slow drift
of T), the T-dependence of a2 in f^(0), and the spread of the impact-velocity weights that
distinct transport coefficients give ε(g) (a relative correction of order 1 − ε_eff to η*,
κ*, whose leading elastic values are exact).

Layer 2 (theory): imports only the foundation (checks), the mechanics (models) and theory
modules (kinetics, transport, hydrodynamics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.interpolate import CubicSpline

from granulargas import checks, models
from granulargas.theory import hydrodynamics as hd
from granulargas.theory import kinetics
from granulargas.theory import transport as tr

#: The a2 choices along a kinetic solution: its own a2(t), or GD's a2(ε_eff).
A2_ALONG = ("solution", "gd")

#: (8π)^{-1/2}: u̇ = −(2/3)(8π)^{-1/2} u^{3/2} μ2 in units of τ_c(0) (kinetics).
_B0 = 1.0 / math.sqrt(8.0 * math.pi)


def check_solution(solution) -> kinetics.KineticSolution:
    """``solution`` checked as a law's kinetic solution at order 2 (first Sonine): a
    :class:`~granulargas.theory.kinetics.KineticSolution` of ``solve(law, t)``, not of the
    'paper' model. Raises ValueError naming ``solution``."""
    if not isinstance(solution, kinetics.KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    if solution.model == "paper" or solution.order != 2:
        raise ValueError(
            "solution must be a law's (solve(law, t); not the 'paper' model) at order 2 (first "
            f"Sonine), got model {solution.model!r}, order {solution.order}"
        )
    return solution


def _epsilon_matched(c, a2, mode: str):
    """ε_eff with GD's cooling per collision (1/3)(1 − ε²)(1 + 3a2/16)/R(a2) = c, and the a2
    that goes with it (the given one, or GD's a2(ε_eff) for mode "gd")."""
    c = np.asarray(c, dtype=float)
    a2 = np.asarray(a2, dtype=float)
    if mode == "solution":
        one_m = 3.0 * c * tr.frequency_ratio(a2) / (1.0 + 3.0 * a2 / 16.0)
        if np.any(one_m >= 1.0):
            raise ValueError("solution: its cooling rate exceeds that of any ε in (0, 1]")
        return np.sqrt(1.0 - one_m), a2

    def gd_cooling(e):
        a = tr.a2_gd_formula(e)
        return (1.0 - e * e) * (1.0 + 3.0 * a / 16.0) / (3.0 * tr.frequency_ratio(a))

    lo = 1e-9
    top = gd_cooling(lo)
    out = np.empty(c.shape)
    for i, ci in np.ndenumerate(c):
        if not 0.0 < ci < top:
            raise ValueError("solution: its cooling rate is out of the range of GD's ε in (0, 1]")
        out[i] = optimize.brentq(lambda e, ci=ci: gd_cooling(e) - ci, lo, 1.0, xtol=1e-15)
    return out, tr.a2_gd_formula(out)


def _law_linear(moments_2, u, a2, phi, mode, h: float = 1e-2) -> tuple:
    """(LinearCoefficients, ε_eff, cooling per collision, χ_T, a2 used) at states (u, a2) of a
    gas whose ε depends on the impact speed, μ2(u, a2) from ``moments_2``
    (:class:`~granulargas.theory.law_moments.LawMoments` of order 2); the u-derivatives by
    central differences in ln u with step ``h``."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    a2 = np.atleast_1d(np.asarray(a2, dtype=float))

    def cooling(scale):
        mu2 = np.array([moments_2.mu2_mu4(x * scale, a)[0] for x, a in zip(u, a2, strict=True)])
        return 2.0 / 3.0 * _B0 * mu2 / tr.frequency_ratio(a2), mu2

    c, _ = cooling(1.0)
    c_up, mu_up = cooling(math.exp(h))
    c_dn, mu_dn = cooling(math.exp(-h))
    if np.any(mu_dn < 0.0) or np.any(mu_up < 0.0):
        raise ValueError("solution: μ2 must be >= 0 along it (a gas that does not heat up)")
    # where the gas is elastic (μ2 = 0: ζ = 0, L_c = ∞) χ_T does not enter
    live = (mu_up > 0.0) & (mu_dn > 0.0)
    chi_t = np.full(u.shape, 0.5)
    chi_t[live] += (np.log(mu_up[live]) - np.log(mu_dn[live])) / (2.0 * h)
    eps, a_used = _epsilon_matched(c, a2, mode)
    eps_up, _ = _epsilon_matched(c_up, a2, mode)
    eps_dn, _ = _epsilon_matched(c_dn, a2, mode)
    g = tr.gd_coefficients(eps, phi, a_used)
    deps_dlnt = (eps_up - eps_dn) / (2.0 * h)  # ∂ε_eff/∂ln T
    p_t = g["pressure"] + 2.0 * phi * g["chi"] * deps_dlnt
    return hd.LinearCoefficients.from_gd(g, phi, chi_t=chi_t, p_t=p_t), eps, c, chi_t, a_used


def along(solution, phi: float, mode: str) -> tuple:
    """The linear equations at the states of a checked kinetic ``solution`` (:func:`check_solution`)
    at packing fraction ``phi``, with a2 by ``mode`` (one of :data:`A2_ALONG`): a tuple
    (:class:`~granulargas.theory.hydrodynamics.LinearCoefficients` of arrays, ε_eff, cooling
    per collision ζ/(ωR), χ_T, the a2 used), each a float64 array of the solution's length."""
    u, a2 = solution.u, solution.a2
    eps = solution.law.constant_epsilon
    if eps is not None:
        a_used = (
            np.asarray(a2, dtype=float)
            if mode == "solution"
            else np.full_like(u, tr.a2_gd_formula(eps))
        )
        g = tr.gd_coefficients(np.full_like(a_used, eps), phi, a_used)
        co = hd.LinearCoefficients.from_gd(g, phi)
        c = g["zeta"] / (1.25 * g["chi"] * g["frequency_ratio"])
        return co, np.full_like(a_used, eps), c, np.full_like(a_used, 0.5), a_used
    return _law_linear(kinetics.first_sonine_moments(solution), u, a2, phi, mode)


@dataclass(frozen=True, eq=False)
class CriticalAlong:
    """Critical wave numbers and box sides along a kinetic solution (float64 arrays of the
    solution's length): ``t`` [τ_c(0)], ``u`` = T/T0, ``collisions_per_particle`` 𝒩,
    ``epsilon`` ε_eff (ε for a constant-ε solution), ``a2`` (used in GD's coefficients),
    ``cooling_per_collision`` ζ/(ωR) = −d ln u/d𝒩, ``cooling_exponent`` χ_T = ∂ln ζ/∂ln T,
    ``k_shear``, ``k_heat`` [1/σ], ``L_shear``, ``L_heat`` [σ]."""

    t: np.ndarray
    u: np.ndarray
    collisions_per_particle: np.ndarray
    epsilon: np.ndarray
    a2: np.ndarray
    cooling_per_collision: np.ndarray
    cooling_exponent: np.ndarray
    k_shear: np.ndarray
    k_heat: np.ndarray
    L_shear: np.ndarray
    L_heat: np.ndarray


def critical_along(solution, packing_fraction, a2="solution") -> CriticalAlong:
    """k_⊥(t), k_∥(t), L_⊥(t), L_∥(t) quasi-statically along ``solution`` (``kinetics.solve(law,
    t)``, any law, order 2) at ``packing_fraction`` φ in (0, 0.5); ``a2``: "solution" (its a2(t)
    in GD's coefficients, default) or "gd" (GD's a2(ε_eff)). Module docstring for the rest."""
    sol = check_solution(solution)
    phi = tr.check_packing_fraction(packing_fraction)
    checks.choice("a2", a2, A2_ALONG)
    co, eps, c, chi_t, a_used = along(sol, phi, a2)
    k_s = co.k(co.q_shear())
    k_h = co.k(co.q_heat())
    return CriticalAlong(
        t=sol.t.copy(),
        u=sol.u.copy(),
        collisions_per_particle=sol.collisions_per_particle.copy(),
        epsilon=np.asarray(eps, dtype=float),
        a2=np.asarray(a_used, dtype=float),
        cooling_per_collision=np.asarray(c, dtype=float),
        cooling_exponent=np.asarray(chi_t, dtype=float),
        k_shear=k_s,
        k_heat=k_h,
        L_shear=hd.box_lengths(k_s),
        L_heat=hd.box_lengths(k_h),
    )


@dataclass(frozen=True)
class Restabilisation:
    """Whether a box of side ``box_length`` [σ] is unstable to ``mode`` ("shear" or "heat")
    at t = 0, and when it becomes stable again (L_c(t) = L): ``t`` [τ_c(0)],
    ``collisions_per_particle`` 𝒩 and ``temperature_time`` 𝒯 = T0/T at that time; all inf if
    it stays unstable up to ``t_max``, and 0, 0, 1 if it is stable from the start."""

    mode: str
    box_length: float
    unstable_initially: bool
    t: float
    collisions_per_particle: float
    temperature_time: float


def _time_grid(t_max: float, n: int) -> np.ndarray:
    return np.concatenate([[0.0], np.logspace(-3.0, math.log10(t_max), n)])


def restabilisation(
    restitution, packing_fraction, box_length, t_max=1e12, a2="solution", n_grid: int = 300
) -> dict:
    """For a gas of a restitution law (or viscoelastic spheres of ``restitution`` δ in
    (0, 0.5], the legacy form) at ``packing_fraction`` φ in a periodic box of side
    ``box_length`` [σ]: a :class:`Restabilisation` for each mode (dict keyed "shear", "heat").

    The kinetic equations (order 2) are solved on ``n_grid`` times log-spaced to
    ``t_max`` [τ_c(0), <= kinetics.T_MAX]; L_c(t) there brackets the crossing, which is then
    refined by Brent's method on L_c at states (ln u, a2, 𝒩) interpolated by cubic splines in
    ln(1 + t), L_c recomputed exactly at each."""
    law = restitution
    if not isinstance(law, models.RestitutionLaw):
        law = models.Viscoelastic(checks.scalar("delta", law, low=0.0, high=0.5, low_open=True))
    phi = tr.check_packing_fraction(packing_fraction)
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    t_max = checks.scalar("t_max", t_max, low=1e-2, high=kinetics.T_MAX)
    checks.choice("a2", a2, A2_ALONG)
    n_grid = checks.integer("n_grid", n_grid, low=20, high=100_000)
    sol = kinetics.solve(law, _time_grid(t_max, n_grid))
    crit = critical_along(sol, phi, a2=a2)
    s = np.log1p(sol.t)
    splines = [CubicSpline(s, y) for y in (np.log(sol.u), sol.a2, sol.collisions_per_particle)]
    moments_2 = kinetics.first_sonine_moments(sol)

    def length(si: float, mode: str) -> float:
        u = math.exp(float(splines[0](si)))
        co = _law_linear(moments_2, [u], [float(splines[1](si))], phi, a2)[0]
        q = co.q_shear() if mode == "shear" else co.q_heat()
        return float(hd.box_lengths(co.k(q))[0])

    out = {}
    for mode in hd.MODES:
        lc = crit.L_shear if mode == "shear" else crit.L_heat
        if not box > lc[0]:
            out[mode] = Restabilisation(mode, box, False, 0.0, 0.0, 1.0)
            continue
        above = np.flatnonzero(lc >= box)
        if above.size == 0:
            out[mode] = Restabilisation(mode, box, True, math.inf, math.inf, math.inf)
            continue
        j = int(above[0])
        root = optimize.brentq(lambda x, m=mode: length(x, m) - box, s[j - 1], s[j], xtol=1e-13)
        out[mode] = Restabilisation(
            mode,
            box,
            True,
            float(np.expm1(root)),
            float(splines[2](root)),
            float(math.exp(-float(splines[0](root)))),
        )
    return out


def unstable_sizes(restitution, packing_fraction, a2=None) -> dict:
    """The box sides [σ] and particle numbers N = 6φL³/π beyond which each mode is unstable:
    ``{"shear": {"L": L_⊥, "N": N_⊥}, "heat": {"L": L_∥, "N": N_∥}}`` (a box is unstable to a
    mode for L > L, N > N; inf for an elastic gas). ``restitution``: ε in (0, 1] or a law
    with a constant ε (``a2`` default "gd"), or any other law, e.g.
    :class:`granulargas.Viscoelastic` (the initial state, u = 1, a2 = 0; ``a2`` default
    "solution"); the thresholds of a viscoelastic gas grow as it cools (:func:`critical_along`,
    :func:`restabilisation`)."""
    phi = tr.check_packing_fraction(packing_fraction)
    if isinstance(restitution, models.RestitutionLaw) and restitution.constant_epsilon is None:
        sol = kinetics.solve(restitution, [0.0])
        c = critical_along(sol, phi, a2="solution" if a2 is None else a2)
        ls, lh = float(c.L_shear[0]), float(c.L_heat[0])
    else:
        c = hd.critical(restitution, phi, a2="gd" if a2 is None else a2)
        ls, lh = c.L_shear, c.L_heat
    return {
        "shear": {"L": ls, "N": float(hd.particle_numbers(ls, phi))},
        "heat": {"L": lh, "N": float(hd.particle_numbers(lh, phi))},
    }


__all__ = [
    "A2_ALONG",
    "CriticalAlong",
    "Restabilisation",
    "along",
    "check_solution",
    "critical_along",
    "restabilisation",
    "unstable_sizes",
]
