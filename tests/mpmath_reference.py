"""Independent high-precision reference for the restitution coefficient (mpmath, 25 digits).

Two routes, each independent of the Rust integrator in a different way:

* :func:`epsilon_force_tau`: the collision in its *original* time variable,
  x'' = −x^{3/2} − β x' x^{1/2}, integrated by mpmath's own Taylor ODE solver from τ0 = 1e-6,
  where the start is taken from the Puiseux series x = τ − (4/15) β τ^{5/2} − (4/35) τ^{7/2}
  + O(τ⁴); the end (total force zero, x + β x' = 0) lies at x > 0, where the solution is
  analytic. Independent of the λ-parametrisation.
* :func:`epsilon_lambda`: the λ-parametrised polynomial system of the core
  (y' = p, p' = −2y²(y² + βp)), integrated by mpmath (not by our Taylor code), for both ends.
"""

from __future__ import annotations

import mpmath as mp

DPS = 25


def _first_root(sol, g, t_hi: float, n: int = 64):
    """First sign change of g(sol(t)) on (0, t_hi] from + to −, refined by findroot."""
    prev_t = mp.mpf(t_hi) / n
    prev = g(sol(prev_t))
    for i in range(2, n + 1):
        t = mp.mpf(t_hi) * i / n
        cur = g(sol(t))
        if prev > 0 and cur <= 0:
            return mp.findroot(lambda s: g(sol(s)), (prev_t, t), solver="anderson")
        prev_t, prev = t, cur
    raise RuntimeError("no end event found")


def epsilon_force_tau(beta: float) -> mp.mpf:
    """ε (end = force) from the original equation of motion in τ."""
    with mp.workdps(DPS):
        b = mp.mpf(beta)
        t0 = mp.mpf("1e-6")
        x0 = t0 - mp.mpf(4) / 15 * b * t0**2.5 - mp.mpf(4) / 35 * t0**3.5
        v0 = 1 - mp.mpf(2) / 3 * b * t0**1.5 - mp.mpf(2) / 5 * t0**2.5
        sol = mp.odefun(lambda _t, y: [y[1], -mp.sqrt(y[0]) * (y[0] + b * y[1])], t0, [x0, v0])

        def force(y):
            # Past ξ = 0 the square root turns complex: the force end lies before that.
            x = mp.re(y[0])
            return x + b * mp.re(y[1]) if x > 0 else x - 1

        t_end = _first_root(sol, force, 8.0)
        return -mp.re(sol(t_end)[1])


def epsilon_lambda(beta: float, end: str, lam_max: float = 48.0) -> mp.mpf:
    """ε from the λ-parametrised system, mpmath's ODE solver; ``end`` 'force' or 'overlap'.
    ``lam_max`` bounds the search for the end (strongly damped overlap collisions end late:
    λ_end ≈ 700 at β = 10)."""
    with mp.workdps(DPS):
        b = mp.mpf(beta)
        sol = mp.odefun(lambda _l, y: [y[1], -2 * y[0] ** 2 * (y[0] ** 2 + b * y[1])], 0, [0, 1])
        if end == "force":
            lam = _first_root(sol, lambda y: y[0] ** 2 + b * y[1], 12.0)
        else:
            # y = 0 at λ = 0 too: look for the return after the turning point (p < 0).
            lam = _first_root(sol, lambda y: y[0] if y[1] < 0 else 1, lam_max, n=192)
        return -sol(lam)[1]
