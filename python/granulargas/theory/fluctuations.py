"""The energy of the shear mode at the smallest wave number of a periodic box, grown from
thermal noise in linear fluctuating hydrodynamics: how long a box unstable to vortices takes
to show them (the measure EDMD's transverse flow energy is compared with).

y(𝒩) = ⟨|j_⊥(k)|²⟩/(2NT/m), j(k) = Σ v_i e^{−ik·r_i}, obeys dy/d𝒩 = r y + b with
r = 2λ_⊥/(ωR) (λ_⊥ the shear mode's rate of :mod:`.hydrodynamics`) and the
fluctuation–dissipation noise b = 2νk²/(ωR) (y = 1 stays put in an elastic fluid); with
y(0) = 1, z = y − 1 obeys dz/d𝒩 = r z + c, c = r + b = ζ/(ωR), so for constant ε
y = 1 + c 𝒩 (e^{r𝒩} − 1)/(r𝒩) (:func:`shear_energy`, :func:`onset`). Along a kinetic
solution of a law whose ε depends on the impact speed r and c follow the cooling gas
(:mod:`.quasistatic`) and the equation is integrated.

Layer 2 (theory): imports only the foundation (checks) and theory modules (kinetics,
transport, hydrodynamics, quasistatic).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from granulargas import checks
from granulargas.theory import hydrodynamics as hd
from granulargas.theory import kinetics, quasistatic
from granulargas.theory import transport as tr


def _shear_rates(co: hd.LinearCoefficients, k: float):
    """(r, c): r = 2λ_⊥/(ωR) and c = ζ/(ωR), per collision."""
    q = co.q(k)
    return co.rate * (co.zeta - 2.0 * co.eta * q * q), co.rate * co.zeta


def _noise_source(epsilon_or_solution, packing_fraction, box_length, a2):
    phi = tr.check_packing_fraction(packing_fraction)
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    k = 2.0 * math.pi / box
    if isinstance(epsilon_or_solution, kinetics.KineticSolution):
        sol = quasistatic.check_solution(epsilon_or_solution)
        mode = "solution" if a2 is None else checks.choice("a2", a2, quasistatic.A2_ALONG)
        co = quasistatic.along(sol, phi, mode)[0]
        r, c = _shear_rates(co, k)
        n = sol.collisions_per_particle
        return "along", (CubicSpline(n, r), CubicSpline(n, c), float(n[-1]))
    co = hd.linear_coefficients(epsilon_or_solution, phi, "gd" if a2 is None else a2)
    r, c = _shear_rates(co, k)
    return "closed", (float(r), float(c))


def _integrate(r_fn, c_fn, n_end: float, events=None, n_eval=None):
    def rhs(n, z):
        return [float(r_fn(n)) * z[0] + float(c_fn(n))]

    return solve_ivp(
        rhs,
        (0.0, n_end),
        [0.0],
        method="LSODA",
        rtol=1e-10,
        atol=1e-12,
        t_eval=n_eval,
        events=events,
    )


def shear_energy(epsilon_or_solution, packing_fraction, box_length, collisions, a2=None):
    """y(𝒩) = ⟨|j_⊥(k)|²⟩/(2NT/m) at k = 2π/L (the smallest wave number of a periodic box of
    side ``box_length`` [σ]) in linear fluctuating hydrodynamics with y(0) = 1 (module
    docstring), at ``collisions`` 𝒩 (>= 0, any shape; float64 of that shape, float for a
    scalar).

    ``epsilon_or_solution``: ε in (0, 1] or a constant law (closed form
    y = 1 + c𝒩 (e^{r𝒩} − 1)/(r𝒩); ``a2`` default "gd"), or a kinetic solution of a law
    (order 2; ``a2`` default "solution"), along which dz/d𝒩 = r(𝒩) z + c(𝒩) is
    integrated (LSODA, rtol 1e-10; r, c cubic splines in 𝒩 through the solution's points),
    ``collisions`` within its range."""
    kind, data = _noise_source(epsilon_or_solution, packing_fraction, box_length, a2)
    n = checks.array("collisions", collisions)
    if kind == "closed":
        r, c = data
        return checks.shaped_like(1.0 + c * n * special.exprel(r * n), collisions)
    r_fn, c_fn, n_end = data
    if np.any(n > n_end * (1.0 + 1e-12)):
        raise ValueError(
            f"collisions must be within the solution's range [0, {n_end}] collisions per particle"
        )
    flat = np.minimum(np.ravel(n), n_end)
    order = np.argsort(flat)
    res = _integrate(r_fn, c_fn, n_end, n_eval=flat[order])
    if not res.success:
        raise RuntimeError(f"the shear-mode energy could not be integrated: {res.message}")
    out = np.empty(flat.size)
    out[order] = 1.0 + res.y[0]
    return checks.shaped_like(out.reshape(n.shape), collisions)


def onset(epsilon_or_solution, packing_fraction, box_length, factor=10.0, a2=None) -> float:
    """The collisions per particle 𝒩 at which the shear-mode energy y(𝒩) of
    :func:`shear_energy` first reaches ``factor`` F (> 1) times equipartition; inf if it never
    does (a stable box whose stationary y = 1 + c/|r| stays below F, or a solution that ends
    first). Constant ε: 𝒩 = ln(1 + r(F − 1)/c)/r (𝒩 = (F − 1)/c at r = 0)."""
    f = checks.scalar("factor", factor, low=1.0, low_open=True)
    kind, data = _noise_source(epsilon_or_solution, packing_fraction, box_length, a2)
    if kind == "closed":
        r, c = data
        if c <= 0.0:
            return math.inf
        x = r * (f - 1.0) / c
        if x <= -1.0:
            return math.inf
        return float((f - 1.0) / c) if r == 0.0 else float(math.log1p(x) / r)
    r_fn, c_fn, n_end = data

    def hit(_n, z):
        return z[0] - (f - 1.0)

    hit.terminal = True
    hit.direction = 1.0
    res = _integrate(r_fn, c_fn, n_end, events=hit)
    if not res.success:
        raise RuntimeError(f"the shear-mode energy could not be integrated: {res.message}")
    return float(res.t_events[0][0]) if res.t_events[0].size else math.inf


__all__ = ["onset", "shear_energy"]
