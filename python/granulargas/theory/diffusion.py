"""Self-diffusion in the homogeneous cooling state (paper, section 4).

Units: time in τ_c(0), D in units of D0 = T0 τ_E(0) (the initial Enskog value,
D0^{-1} = (8/3) √π n g2 σ² T0^{-1/2}), ⟨Δr²⟩ in units of D0 τ_c(0); τ_E(t) = (3/2) τ_c(t) and
τ_c(t) = τ_c(0) u^{-1/2}.

* τ_v^{-1} = τ_E^{-1} [1 + (3/16) a2 − 4 q0 δ u^{1/10}] (eq. ``tauva``; first order in a2 and
  δ); :func:`granulargas.theory.moments.tau_v_ratio` computes τ_E/τ_v from the collision integral
  itself, for any restitution model (the tests check the first-order form against it).
* D(t) = T(t) τ_v(t) (eq. ``Difviatau``), ⟨Δr²(t)⟩ = 6 ∫_0^t D dt' (eq. ``Dgengen``).
* Long times, t ≫ τ0: D/D0 ≈ (t/τ0)^{-5/6} + δ K_D (t/τ0)^{-1}. Expanding u = u0 + δ u1,
  a2 = −h δ (t/τ0)^{-1/6}, u^{1/10} ≈ (t/τ0)^{-1/6} in D/D0 = u^{1/2}/[1 + (3/16) a2 − 4 q0 δ
  u^{1/10}] gives K_D = 4 q0 + q1 + (6/25 + 3/16) h = 4 q0 + q1 + (171/400) h; the paper prints
  (21/400) h, i.e. 6/25 − 3/16, the sign of the a2 term reversed (``docs/errata.md``).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_simpson

from granulargas import checks
from granulargas.theory import constants, kinetics

#: K_D of D/D0 ≈ (t/τ0)^{-5/6} + δ K_D (t/τ0)^{-1} from our expansion.
K_D = constants.D_PREFACTOR


def tau_v(u, a2, delta):
    """τ_v in units of τ_c(0): (3/2) u^{-1/2} / [1 + (3/16) a2 − 4 q0 δ u^{1/10}] (first order
    in a2 and δ; u > 0, |a2| <= 1, δ in [0, 0.5]; u and a2 broadcast together)."""
    u = checks.array("u", u, min_value=1e-300)
    a2 = checks.array("a2", a2, min_value=-1.0, max_value=1.0)
    d = checks.scalar("delta", delta, low=0.0, high=0.5)
    try:
        np.broadcast_shapes(u.shape, a2.shape)
    except ValueError as exc:
        raise ValueError(f"u and a2 must broadcast, got shapes {u.shape} and {a2.shape}") from exc
    return 1.5 / np.sqrt(u) / (1.0 + 3.0 / 16.0 * a2 - 4.0 * constants.Q0 * d * u**0.1)


def diffusion_coefficient(solution: kinetics.KineticSolution):
    """D(t)/D0 = u τ_v / τ_E(0) along a kinetic solution.

    τ_v: for the ``paper`` model the first-order eq. ``tauva``; for a law's solution τ_E/τ_v
    from the collision integral with the law's exact ε and the solution's a2
    (:meth:`granulargas.theory.law_moments.LawMoments.tau_v_ratio`; for a constant ε
    (1 + ε)/2 · (1 + 3a2/16 + 9a2²/1024), :func:`granulargas.theory.moments.tau_v_ratio`).
    The first approximation: a solution of higher order enters with its a2 only (the D of
    more Sonine terms, with a3 and the cooling term:
    :func:`granulargas.theory.chapman_enskog.diffusion_along`)."""
    if not isinstance(solution, kinetics.KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    u, a2 = solution.u, solution.a2
    if solution.model == "paper":
        return u * tau_v(u, a2, solution.delta) / 1.5
    first = kinetics.first_sonine_moments(solution)
    ratio = np.array([first.tau_v_ratio(float(x), float(a)) for x, a in zip(u, a2, strict=True)])
    return np.sqrt(u) / ratio


def msd(solution: kinetics.KineticSolution, n_grid: int = 20001, coefficient=None):
    """⟨Δr²(t)⟩ = 6 ∫_0^t D dt' in units of D0 τ_c(0), at the solution's times. D is
    integrated by Simpson's rule in s = ln(1 + t) on a fine grid of ``n_grid`` points from a
    solution re-solved there (:func:`granulargas.theory.kinetics.resolve`: the same law or
    model, order and parameters). ``coefficient``: D/D0 of a
    solution (default :func:`diffusion_coefficient`; e.g. the Chapman–Enskog D of
    :func:`granulargas.theory.chapman_enskog.diffusion_along`)."""
    if not isinstance(solution, kinetics.KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    n_grid = checks.integer("n_grid", n_grid, low=101, high=10**7)
    coefficient = diffusion_coefficient if coefficient is None else coefficient
    # the requested times are grid points, so nothing is interpolated
    s = np.union1d(np.linspace(0.0, np.log1p(solution.t[-1]), n_grid), np.log1p(solution.t))
    fine = kinetics.resolve(solution, np.expm1(s))
    d = coefficient(fine)
    integral = 6.0 * cumulative_simpson(d * np.exp(s), x=s, initial=0.0)
    return integral[np.searchsorted(s, np.log1p(solution.t))]


def D_long_time(t, delta, prefactor: float = K_D):
    """D/D0 ≈ (t/τ0)^{-5/6} + δ K_D (t/τ0)^{-1} for t ≫ τ0 (eq. ``Diffinal`` with our K_D;
    pass ``prefactor=constants.D_PREFACTOR_PAPER`` for the printed one)."""
    times = kinetics.time_grid(t)
    x = times / kinetics.tau0(delta)
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    return x ** (-5.0 / 6.0) + d * prefactor / x


def msd_long_time(t, delta, prefactor: float = K_D):
    """⟨Δr²⟩ ≈ 6 τ0 [6 ((1 + x)^{1/6} − 1) + δ K_D ln(1 + x)], x = t/τ0: the integral of
    :func:`D_long_time` with (1 + x) for x (eq. ``dRasym``: t^{1/6} + b δ log t, whose
    unnamed b is thus K_D/6 relative to the t^{1/6} amplitude 36 τ0). For t ≫ τ0."""
    times = kinetics.time_grid(t)
    tau = kinetics.tau0(delta)
    x = times / tau
    return 6.0 * tau * (6.0 * ((1.0 + x) ** (1.0 / 6.0) - 1.0) + delta * prefactor * np.log1p(x))


def msd_constant(t, epsilon):
    """⟨Δr²⟩ for constant ε with a Maxwellian (paper): D/D0 = u^{1/2} · 2/(1 + ε),
    u^{1/2} = 1/(1 + γ0 t), so ⟨Δr²⟩ = 6 · 2/(1 + ε) · ln(1 + γ0 t)/γ0 ∝ log t."""
    times = kinetics.time_grid(t)
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
    gamma0 = (1.0 - eps * eps) / 6.0
    if gamma0 == 0.0:
        return 6.0 * times
    return 12.0 / (1.0 + eps) * np.log1p(gamma0 * times) / gamma0


def tau_v_constant(u, epsilon):
    """τ_v = 2 τ_E/(1 + ε) (eq. ``tEt``), in units of τ_c(0): 3 u^{-1/2}/(1 + ε)."""
    u = checks.array("u", u, min_value=0.0)
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
    return 3.0 / np.sqrt(u) / (1.0 + eps)
