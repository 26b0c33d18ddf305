"""The moment equations of the Sonine expansion to order K, and the scaling state of a gas
with constant ε in each approximation.

With f̃ = φ(1 + a2 S2 + … + aK SK) the even moments are ⟨c^{2k}⟩ = ν_{0,2k} +
Σ_{j=2}^{k} a_j ν_{j,2k} (:func:`granulargas.theory.sonine.nu_exact`), and the Boltzmann
equation in thermal units gives for each k >= 2 (eq. ``eqa2`` is k = 2):

    Σ_j ν_{j,2k} ȧ_j = B [(2k/3) μ2 ⟨c^{2k}⟩ − μ_{2k}],      u̇ = −(2/3) B u μ2,

with B = (8π)^{-1/2} u^{1/2} τ_c(0)^{-1} and μ_p of the truncated distribution
(:func:`granulargas.theory.moments.sonine_kernel`): K − 1 equations for a2 … aK, lower
triangular in the ȧ_j. The residual F_k(a) = (2k/3) μ2 ⟨c^{2k}⟩ − μ_{2k} vanishes in the
scaling state of a gas with constant ε (:func:`scaling_state`) in one of two variants:

* ``"linear"``: F_k linearised in the a_j (van Noije & Ernst's a2 at order 2; the linear a2, a3
  of Brilliantov & Pöschel, EPL 73, 424 (2006), at order 3);
* ``"quadratic"``: F_k as it is, with the quadratic terms of μ_p that the truncated product
  distribution has: the stationary point of the equations that
  :func:`granulargas.theory.kinetics.solve` integrates at the same order.

What an order neglects: the next coefficient a_{K+1} shifts the stationary a_j by
S_j a_{K+1} + O(a_{K+1}²) with S = −(∂F/∂a)^{-1} ∂F/∂a_{K+1} at the solution, F taken at order
K + 1 but only for k = 2 … K (:attr:`ScalingState.sensitivity`). A bound of the truncation
error from a measured a_{K+1} is then |S_j| |a_{K+1}| (coefficients beyond K + 1 neglected in
their turn).

May import: what the theory may (:mod:`granulargas.theory`); here checks, models, moments and
sonine.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from scipy import optimize

from granulargas import checks, io, models
from granulargas.theory import moments, sonine

VARIANTS = ("linear", "quadratic")


@cache
def moment_matrix(order: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, ν0) of ⟨c^{2k}⟩ = ν0_k + Σ_j N_kj a_j for k, j = 2 … order: N lower triangular with
    N_kj = ν_{j,2k}, ν0_k = ν_{0,2k} (float64 from the exact rationals)."""
    ks = range(2, order + 1)
    n = np.array([[float(sonine.nu_exact(j, 2 * k)) for j in ks] for k in ks])
    nu0 = np.array([float(sonine.nu_exact(0, 2 * k)) for k in ks])
    return n, nu0


@dataclass(frozen=True)
class Equations:
    """The moment equations of order K with given μ_p polynomials.

    ``mu``: the :class:`~granulargas.theory.moments.SoninePolynomial` of μ_2, μ_4, …, μ_{2K}
    in the coefficients (a2 … a_{K'}), K' >= K (K' = K + 1 for the sensitivity to the next
    coefficient, whose value is then passed as the last entry of ``a``)."""

    order: int
    mu: tuple

    def residual(self, a) -> np.ndarray:
        """F_k(a) = (2k/3) μ2 ⟨c^{2k}⟩ − μ_{2k}, k = 2 … K, shape (K − 1,)."""
        a = np.asarray(a, dtype=float)
        n, nu0 = moment_matrix(self.order)
        moment = nu0 + n @ a[: self.order - 1]
        mu2 = self.mu[0](a)
        ks = np.arange(2, self.order + 1)
        return 2.0 * ks / 3.0 * mu2 * moment - np.array([m(a) for m in self.mu[1:]])

    def jacobian(self, a) -> np.ndarray:
        """∂F_k/∂a_j at ``a``, shape (K − 1, len(a))."""
        a = np.asarray(a, dtype=float)
        n, nu0 = moment_matrix(self.order)
        moment = nu0 + n @ a[: self.order - 1]
        mu2 = self.mu[0](a)
        dmu2 = self.mu[0].gradient(a)
        ks = np.arange(2, self.order + 1)
        jac = 2.0 * ks[:, None] / 3.0 * (dmu2[None, :] * moment[:, None])
        jac[:, : self.order - 1] += 2.0 * ks[:, None] / 3.0 * mu2 * n
        return jac - np.array([m.gradient(a) for m in self.mu[1:]])

    def rates(self, a) -> np.ndarray:
        """ȧ/B = N^{-1} F(a): the time derivatives of a2 … aK in units of B."""
        n, _ = moment_matrix(self.order)
        return np.linalg.solve(n, self.residual(a))


def constant_equations(epsilon: float, order: int, coefficients: int | None = None) -> Equations:
    """The :class:`Equations` of order ``order`` for constant ε, μ_p in the coefficients
    a2 … a_{coefficients} (default ``order``)."""
    coefficients = order if coefficients is None else coefficients
    mus = []
    for k in range(1, order + 1):
        kern = moments.sonine_kernel(2 * k, coefficients)
        mus.append(
            moments.sonine_polynomial(
                kern, moments.maxwell_integrals(moments.kernel_pairs(kern), epsilon)
            )
        )
    return Equations(order, tuple(mus))


@dataclass(frozen=True)
class ScalingState:
    """The scaling state of a gas with constant ε in the Sonine approximation of ``order``.

    ``a``: (a2, …, a_order), float64; ``variant``: "linear" or "quadratic" (module
    docstring); ``mu2``: μ2 there, so that the cooling rate is ζ = (2/3) B μ2 and Haff's
    γ0 = μ2/(6√(2π)) per τ_c(0); :attr:`sensitivity`: S_j = ∂a_j/∂a_{order+1} (the shift of
    each coefficient per unit of the next one, which this order sets to zero; computed on
    first use, as it needs the kernels of the next order); ``attrs``: the parameters and
    provenance."""

    epsilon: float
    order: int
    variant: str
    a: tuple
    mu2: float
    attrs: dict = field(default_factory=dict, compare=False)

    @functools.cached_property
    def sensitivity(self) -> tuple:
        """(∂a_2/∂a_{K+1}, …, ∂a_K/∂a_{K+1}) at this state, K = ``order``."""
        nxt = constant_equations(self.epsilon, self.order, coefficients=self.order + 1)
        at = np.append(np.zeros(self.order - 1) if self.variant == "linear" else self.a, 0.0)
        jac = nxt.jacobian(at)
        return tuple(float(x) for x in np.linalg.solve(jac[:, :-1], -jac[:, -1]))

    def __getattr__(self, name):
        if name.startswith("a") and name[1:].isdigit():
            k = int(name[1:])
            if 2 <= k <= self.order:
                return self.a[k - 2]
            if k > self.order:
                return 0.0
        raise AttributeError(name)

    def truncation_bound(self, a_next) -> np.ndarray:
        """|S_j| |a_{order+1}| for each a_j: what a next coefficient ``a_next`` (for instance
        measured in a simulation, with its error added) shifts them by to first order."""
        return np.abs(np.asarray(self.sensitivity)) * abs(checks.scalar("a_next", a_next))

    def to_dict(self) -> dict:
        out = {"epsilon": self.epsilon, "order": self.order, "variant": self.variant}
        out.update({f"a{k}": float(v) for k, v in enumerate(self.a, start=2)})
        out["mu2"] = self.mu2
        out.update(
            {f"da{k}_da{self.order + 1}": float(s) for k, s in enumerate(self.sensitivity, 2)}
        )
        return out


def scaling_epsilon(restitution) -> float:
    """The ε whose scaling state a gas of ``restitution`` reaches: a number ε in (0, 1], a
    law's ``constant_epsilon``, or for a law whose ε depends on the impact speed its limit
    ε0 = ε(v → 0) (taken as ε at v = 0) if that is below 1: the gas cools, its impacts slow
    down, and it tends to the scaling state of the constant ε0. A law with ε → 1 at low speeds
    (viscoelastic, power-law and elastic–plastic contacts) has none: ``ValueError``."""
    if isinstance(restitution, models.RestitutionLaw):
        eps = restitution.constant_epsilon
        if eps is not None:
            return float(eps)
        try:
            eps0 = float(np.ravel(restitution(np.zeros(1)))[0])
        except ValueError as exc:
            raise ValueError(
                f"restitution: the scaling state needs ε at v → 0, which the law refuses ({exc})"
            ) from exc
        if not eps0 < 1.0:
            raise ValueError(
                "restitution: this gas has no scaling state: its ε depends on the impact speed "
                "and tends to 1 as the gas cools (ε(0) = 1), so its cooling slows down and its "
                "a_k tend to 0; integrate it with granulargas.kinetics.solve(law, t, "
                "order=...)"
            )
        return eps0
    if isinstance(restitution, bool) or not isinstance(restitution, int | float | np.floating):
        raise ValueError(
            "restitution must be a restitution law (granulargas.Constant, ...) or a number ε in "
            "(0, 1]"
        )
    return checks.scalar("epsilon", restitution, low=0.0, high=1.0, low_open=True)


def scaling_state(restitution, order: int = 3, linear: bool = True) -> ScalingState:
    """The stationary a2 … a_order of a gas with constant ε (``restitution``: ε in (0, 1], a
    law with a constant ε, or a law that tends to one below 1 at low speeds,
    :func:`scaling_epsilon`) in the Sonine approximation of ``order`` (2 … 5), linear in the
    coefficients (``linear=True``) or with the quadratic terms of μ_p.

    The linear variant solves F(0) + (∂F/∂a)(0) a = 0. The quadratic one starts Newton's
    method (scipy's hybrid root finder) from the linear solution and refuses a root it cannot
    reach to 1e-12 of the largest μ_p (``RuntimeError``): the root continued from the linear
    one, which near ε → 1 is the only one with small a."""
    eps = scaling_epsilon(restitution)
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER - 1)
    if not isinstance(linear, bool):
        raise ValueError(f"linear must be True or False, got {linear!r}")
    eq = constant_equations(eps, order)
    zero = np.zeros(order - 1)
    a = np.linalg.solve(eq.jacobian(zero), -eq.residual(zero))
    if not linear:
        sol = optimize.root(eq.residual, a, jac=eq.jacobian, method="hybr", tol=1e-15)
        # the residual is a difference of terms of the size of μ_{2K}: rounding sets its floor
        scale = max(max(abs(m(sol.x)) for m in eq.mu), 1e-300)
        if not sol.success and np.max(np.abs(eq.residual(sol.x))) > 1e-12 * scale:
            raise RuntimeError(f"no quadratic scaling state found at ε = {eps}: {sol.message}")
        a = sol.x
    return ScalingState(
        epsilon=eps,
        order=order,
        variant="linear" if linear else "quadratic",
        a=tuple(float(x) for x in a),
        mu2=float(eq.mu[0](a)),
        attrs={
            "epsilon": eps,
            "order": order,
            "linear": linear,
            **(
                {"law": restitution.to_dict()}
                if isinstance(restitution, models.RestitutionLaw)
                else {}
            ),
            **io.provenance(),
        },
    )


def scaling_table(epsilons=None, orders=(2, 3, 4), variants=VARIANTS):
    """a2, a3, … of the scaling state for each ε, order and variant as an ``xarray.Dataset``
    on (``epsilon``, ``order``, ``variant``); coefficients beyond an order are NaN. Default ε:
    0.30, 0.35, …, 0.95 and 0.99."""
    import xarray as xr

    if epsilons is None:
        eps = np.append(np.round(np.arange(0.30, 0.951, 0.05), 2), 0.99)
    else:
        eps = checks.array("epsilons", epsilons, min_value=0.0, max_value=1.0, ndim=1)
        if eps.size == 0 or np.any(eps <= 0.0):
            raise ValueError("epsilons must be a non-empty 1-D sequence of ε in (0, 1]")
    orders = tuple(checks.integer("order", o, low=2, high=moments.MAX_ORDER - 1) for o in orders)
    if not orders:
        raise ValueError("orders must name at least one order in [2, 5]")
    for v in variants:
        checks.choice("variant", v, VARIANTS)
    top = max(orders)
    data = np.full((top - 1, eps.size, len(orders), len(variants)), np.nan)
    for i, e in enumerate(eps):
        for j, o in enumerate(orders):
            for k, v in enumerate(variants):
                state = scaling_state(float(e), o, linear=(v == "linear"))
                data[: o - 1, i, j, k] = state.a
    coords = {"epsilon": eps, "order": list(orders), "variant": list(variants)}
    dims = ("epsilon", "order", "variant")
    variables = {
        f"a{n}": (dims, data[n - 2], {"units": "1", "long_name": f"Sonine coefficient a{n}"})
        for n in range(2, top + 1)
    }
    return xr.Dataset(
        variables, coords=coords, attrs={"title": "scaling state of constant ε", **io.provenance()}
    )


__all__ = [
    "VARIANTS",
    "Equations",
    "ScalingState",
    "constant_equations",
    "moment_matrix",
    "scaling_epsilon",
    "scaling_state",
    "scaling_table",
]
