"""Kinetic theory of the homogeneous cooling state (paper, section 3).

Units: time in the initial mean collision time τ_c(0), temperature u = T/T0, m = 1, velocities
in (T0/m)^{1/2}; δ = A κ^{2/5} T0^{1/10}, δ'(t) = δ (2u)^{1/10}.

Equations (eqs. ``dTdt``, ``eqa2`` with B = (8π)^{-1/2} τ_c(0)^{-1} u^{1/2}):

    u̇  = −(2/3) (8π)^{-1/2} u^{3/2} μ2(δ', a2)
    ȧ2 = (8π)^{-1/2} u^{1/2} [(4/3) μ2 (1 + a2) − (4/15) μ4]

with μ2, μ4 from :mod:`granulargas.theory.moments`:

* ``model="paper"``: the second-order tables A_kn, B_kn (as computed, i.e. with the paper's
  misprints corrected); this reproduces eqs. ``genseteq1``, ``genseteq2``;
* ``model="full"``: μ2, μ4 of the truncated Sonine distribution with the exact ε(v) of a
  :class:`~granulargas.models.Viscoelastic` model, not expanded in δ';
* ``model="constant"``: constant ``epsilon``.

Besides, 𝒩(t), the collisions per particle, is integrated along: d𝒩/dt = u^{1/2} R(a2), with
R the collision-frequency ratio of the Sonine distribution (:func:`moments.frequency_ratio`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from numpy.polynomial import chebyshev
from scipy import special
from scipy.integrate import cumulative_simpson, solve_ivp

from granulargas import checks, io, models
from granulargas.theory import constants, hierarchy, moments
from granulargas.theory.moments import haff_a2, moment_coefficients

#: (8π)^{-1/2}: B(t) = (8π)^{-1/2} τ_c(0)^{-1} u^{1/2}.
_B0 = 1.0 / math.sqrt(8.0 * math.pi)

MODELS = ("paper", "full", "constant")


def tau0(delta) -> float:
    """τ0 = [(16/5) q0 δ]^{-1} in units of τ_c(0) (eq. ``tau0``)."""
    delta = checks.scalar("delta", delta, low=0.0, low_open=True)
    return 1.0 / (16.0 / 5.0 * constants.Q0 * delta)


#: The latest time the equations are solved to, τ_c(0): far beyond the end of any
#: homogeneous cooling state (u ≈ 1e-50 for viscoelastic spheres), short of the range where
#: e^s (t = e^s − 1) overflows (t = 1e300 did) and where the full model's moments at the tiny
#: δ′ of late times slow the integration down (seconds at 1e30, 30 s at 1e60, δ = 0.3).
T_MAX = 1e30


def time_grid(t) -> np.ndarray:
    """``t`` checked as the kinetic equations take it: a non-empty, strictly increasing 1-D
    array of times in [0, :data:`T_MAX`] (τ_c(0); float64)."""
    arr = np.atleast_1d(checks.array("t", t, ndim=None, max_value=T_MAX))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times, got shape {arr.shape}")
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        raise ValueError("t must be strictly increasing")
    return arr


# ---------------------------------------------------------------------------------------------
# μ2, μ4 for the three models
# ---------------------------------------------------------------------------------------------


@cache
def _paper_tables() -> tuple[np.ndarray, np.ndarray]:
    a, b = moment_coefficients()
    ta = np.array([[a[(k, n)] for n in range(3)] for k in range(3)])
    tb = np.array([[b[(k, n)] for n in range(3)] for k in range(3)])
    return ta, tb


def _mu_paper(dp: float, a2: float) -> tuple[float, float]:
    ta, tb = _paper_tables()
    dk = np.array([1.0, dp, dp * dp])
    an = np.array([1.0, a2, a2 * a2])
    return float(dk @ ta @ an), float(dk @ tb @ an)


def first_sonine_moments(solution: KineticSolution):
    """The tabulated μ2, μ4 and τ_E/τ_v of the first Sonine approximation with the exact ε
    over the δ′ range of a ``"full"`` solution (its ``full_moments`` at order 2; built for a
    solution of higher order, for the first-approximation τ_v of
    :func:`granulargas.theory.diffusion.diffusion_coefficient`)."""
    if not isinstance(solution, KineticSolution) or solution.model != "full":
        raise ValueError("solution must be a KineticSolution of model 'full'")
    if solution.full_moments is not None:
        return solution.full_moments
    dp_max = max(solution.delta * (2.0 * 1.5 * float(np.max(solution.u))) ** 0.1, 1e-12)
    return _FullMoments(solution.delta, solution.end, dp_max)


def _tabulate_excess(pairs, end: str, dp_max: float, degree: int):
    """(√δ'_max, Chebyshev coefficients (pairs, degree + 1)) of ΔI_jm(δ') =
    ∫ g^{m+1} e^{−g²/2} (ε(δ' g^{1/5})^j − 1) dg on [0, √δ'_max] in √δ' (see
    :class:`_FullMoments`)."""
    s_max = math.sqrt(max(dp_max, 1e-300))
    n = degree + 1
    tnodes = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    s = 0.5 * s_max * (tnodes + 1.0)
    values = np.empty((len(pairs), n))
    for i, dp in enumerate(s * s):
        model = models.Viscoelastic(float(dp), method="exact", end=end)
        ints = moments.quadrature_integrals(model, pairs, minus_one=True)
        values[:, i] = [ints[pq] for pq in pairs]
    return s_max, chebyshev.chebfit(tnodes, values.T, degree).T


class _FullMoments:
    """μ2, μ4 (and τ_E/τ_v) with the exact ε, as polynomials in a2 whose coefficients are
    integrals over the normal relative velocity.

    The elastic part (ε = 1) is exact (the rational tables A_0n, B_0n); only the integrals of
    ε^j − 1, ΔI_jm(δ') = ∫ g^{m+1} e^{−g²/2} (ε(δ' g^{1/5})^j − 1) dg, are tabulated, once per
    run, as Chebyshev interpolants in √δ' on [0, √δ'_max] (ε contains β^{5/2}, so ΔI is
    smooth in √δ', not in δ'). Interpolating the full integrals instead would leave a rounding
    residue of 1e-16 where μ2 itself is of order δ', which stalls the solver at small δ.
    """

    DEGREE = 28

    def __init__(self, delta: float, end: str, dp_max: float):
        self.end = end
        kernels = {
            2: moments.collision_kernel_arrays(2),
            4: moments.collision_kernel_arrays(4),
            "v": moments.kernel_arrays(moments.velocity_kernel()),
        }
        self.kernels = kernels
        pairs = sorted({(j, m) for k in kernels.values() for j, m in zip(k[1], k[2], strict=True)})
        self.index = {pq: i for i, pq in enumerate(pairs)}
        self.s_max, self.coef = _tabulate_excess(pairs, end, dp_max, self.DEGREE)
        units = moments.table_units()[0]
        a_exact, b_exact = moments.moment_coefficients_exact()
        self.elastic = {
            2: np.array([float(a_exact[(0, k)]) * units for k in range(3)]),
            4: np.array([float(b_exact[(0, k)]) * units for k in range(3)]),
        }

    def _delta_integrals(self, dp: float) -> np.ndarray:
        if dp <= 0.0:
            return np.zeros(len(self.index))
        t = 2.0 * math.sqrt(dp) / self.s_max - 1.0
        return chebyshev.chebval(t, self.coef.T)

    def _sum(self, key, ints: np.ndarray, a2: float) -> float:
        n, j, m, c = self.kernels[key]
        vals = np.array([ints[self.index[(jj, mm)]] for jj, mm in zip(j, m, strict=True)])
        return float(np.sum(c * a2**n * vals))

    def __call__(self, dp: float, a2: float) -> tuple[float, float]:
        ints = self._delta_integrals(dp)
        powers = np.array([1.0, a2, a2 * a2])
        return (
            float(self.elastic[2] @ powers) + self._sum(2, ints, a2),
            float(self.elastic[4] @ powers) + self._sum(4, ints, a2),
        )

    def tau_v_ratio(self, dp: float, a2: float) -> float:
        """τ_E/τ_v (see :func:`moments.tau_v_ratio`) with the exact ε: its elastic part
        1 + 3a2/16 + 9a2²/1024 plus the tabulated correction."""
        ints = self._delta_integrals(dp)
        return moments.tau_v_ratio(a2) - self._sum("v", ints, a2) / 2.0


def _mu_constant_factory(epsilon: float):
    c2 = moments.mu_constant_polynomial(2, epsilon)
    c4 = moments.mu_constant_polynomial(4, epsilon)

    def mu(_dp: float, a2: float) -> tuple[float, float]:
        return (
            float(c2[0] + c2[1] * a2 + c2[2] * a2 * a2),
            float(c4[0] + c4[1] * a2 + c4[2] * a2 * a2),
        )

    return mu


class _SonineMoments:
    """μ_2 … μ_{2K} of f̃ = φ(1 + a2 S2 + … + aK SK) as
    :class:`~granulargas.theory.moments.SoninePolynomial` s at δ' (order K >= 3), for constant
    ε or the exact viscoelastic ε (then, as in :class:`_FullMoments`, the elastic part exact and
    the integrals of ε^j − 1 tabulated in √δ'); and the collision-frequency ratio R(a)."""

    DEGREE = _FullMoments.DEGREE

    def __init__(
        self,
        order: int,
        *,
        epsilon=None,
        end: str = "force",
        dp_max: float = 0.0,
        n_moments: int | None = None,
    ):
        # n_moments: μ_2 … μ_{2 n_moments} only (default: order); fewer for the sensitivity
        # of an order-K solution to a_{K+1}, which needs μ_p of order K + 1 up to p = 2K
        self.order = order
        top = order if n_moments is None else n_moments
        kernels = [moments.sonine_kernel(2 * k, order) for k in range(1, top + 1)]
        pairs = sorted(set().union(*(moments.kernel_pairs(k) for k in kernels)))
        self.index = {pq: i for i, pq in enumerate(pairs)}
        base = moments.maxwell_integrals(pairs, 1.0 if epsilon is None else epsilon)
        self.base = [moments.sonine_polynomial(k, base) for k in kernels]
        self.constant = epsilon is not None
        if not self.constant:
            # the coefficient of each monomial is linear in the ΔI: a matrix per moment
            self.maps = []
            for kern, poly in zip(kernels, self.base, strict=True):
                rows = {tuple(n): r for r, n in enumerate(poly.exponents.tolist())}
                mat = np.zeros((len(rows), len(pairs)))
                for (n, j, m), kappa in kern.items():
                    mat[rows[n], self.index[(j, m)]] += float(kappa)
                self.maps.append(math.sqrt(2.0 * math.pi) * mat)
            self.s_max, self.coef = _tabulate_excess(pairs, end, dp_max, self.DEGREE)
        freq = moments.sonine_frequency_kernel(order)
        self.frequency = moments.sonine_polynomial(
            freq, moments.maxwell_integrals(moments.kernel_pairs(freq))
        )
        self.frequency0 = self.frequency(np.zeros(order - 1))

    def polynomials(self, dp: float) -> tuple:
        if self.constant or dp <= 0.0:
            return tuple(self.base)
        t = 2.0 * math.sqrt(dp) / self.s_max - 1.0
        excess = chebyshev.chebval(t, self.coef.T)
        return tuple(
            moments.SoninePolynomial(b.exponents, b.coefficients + mat @ excess)
            for b, mat in zip(self.base, self.maps, strict=True)
        )

    def equations(self, dp: float) -> hierarchy.Equations:
        return hierarchy.Equations(self.order, self.polynomials(dp))

    def frequency_ratio(self, a) -> float:
        return self.frequency(a) / self.frequency0


# ---------------------------------------------------------------------------------------------
# the solver
# ---------------------------------------------------------------------------------------------


@dataclass
class KineticSolution:
    """Solution of the kinetic equations.

    Arrays (float64, shape (len(t),)): ``t`` [τ_c(0)], ``u`` = T/T0, ``a2``,
    ``collisions_per_particle`` 𝒩(t), ``mu2``, ``mu4``; from ``order`` 3 on also ``a3`` (and
    ``a4``, … up to the order), kept in ``a_higher`` (shape (len(t), order − 2)). Scalars:
    ``delta``, ``epsilon`` (constant model), ``model``, ``end``, ``order``.
    """

    t: np.ndarray
    u: np.ndarray
    a2: np.ndarray
    collisions_per_particle: np.ndarray
    mu2: np.ndarray
    mu4: np.ndarray
    delta: float | None
    model: str
    epsilon: float | None = None
    end: str = "force"
    attrs: dict = field(default_factory=dict)
    #: the tabulated exact-ε integrals of a "full" solution (for τ_v in diffusion)
    full_moments: object = field(default=None, repr=False, compare=False)
    order: int = 2
    a_higher: np.ndarray | None = None

    def coefficient(self, k: int) -> np.ndarray:
        """a_k(t) for k = 2 … order (float64, shape (len(t),))."""
        k = checks.integer("k", k, low=2, high=self.order)
        return self.a2 if k == 2 else self.a_higher[:, k - 3]

    def __getattr__(self, name):
        # a3, a4, ... of a solution of higher order
        if name.startswith("a") and name[1:].isdigit() and int(name[1:]) >= 3:
            k = int(name[1:])
            if k <= self.__dict__.get("order", 2):
                return self.coefficient(k)
            raise AttributeError(
                f"a solution of order {self.__dict__.get('order', 2)} has no {name}; "
                f"solve with order={k} or more"
            )
        raise AttributeError(name)

    def to_dataset(self):
        """The solution as an ``xarray.Dataset`` on coordinate ``t``, with parameters and
        provenance in its attributes."""
        import xarray as xr

        data = {
            "u": (
                "t",
                self.u,
                {**io.reduced_units("T/T0"), "long_name": "reduced temperature T/T0"},
            ),
            "a2": ("t", self.a2, {"units": "1", "long_name": "second Sonine coefficient"}),
            "collisions_per_particle": (
                "t",
                self.collisions_per_particle,
                {"units": "1", "long_name": "collisions per particle N(t)"},
            ),
            "mu2": (
                "t",
                self.mu2,
                {"units": "1", "long_name": "moment mu_2 of the collision integral"},
            ),
            "mu4": (
                "t",
                self.mu4,
                {"units": "1", "long_name": "moment mu_4 of the collision integral"},
            ),
        }
        for k in range(3, self.order + 1):
            data[f"a{k}"] = (
                "t",
                self.coefficient(k),
                {"units": "1", "long_name": f"Sonine coefficient a{k}"},
            )
        attrs = {
            "Conventions": io.CF_CONVENTIONS,
            "title": f"granulargas: kinetic theory of the homogeneous cooling state ({self.model})",
            "model": self.model,
            "order": self.order,
            "end": self.end,
            **({"delta": self.delta} if self.delta is not None else {}),
            **({"epsilon": self.epsilon} if self.epsilon is not None else {}),
            **self.attrs,
            **io.provenance(),
        }
        t = ("t", self.t, dict(io.TIME_ATTRS))
        return xr.Dataset(data, coords={"t": t}, attrs=attrs)


def solve(
    delta=None,
    t=None,
    model: str = "paper",
    *,
    epsilon=None,
    end: str = "force",
    u0: float = 1.0,
    a2_0: float = 0.0,
    rtol: float = 1e-12,
    order: int = 2,
) -> KineticSolution:
    """Solve the coupled equations for u(t) and a2(t) (eqs. ``genseteq1``, ``genseteq2``), or
    with ``order`` >= 3 for u(t), a2(t), a3(t), … (:mod:`granulargas.theory.hierarchy`).

    Parameters
    ----------
    delta : float
        Dissipative parameter δ in [0, 0.5] (models "paper", "full"; not for "constant").
    t : array_like, shape (n,)
        Output times in units of τ_c(0), >= 0 and strictly increasing.
    model : {"paper", "full", "constant"}
    epsilon : float
        Constant restitution coefficient in (0, 1] (model "constant").
    end : {"force", "overlap"}
        End condition of the exact collision (model "full").
    u0, a2_0 : float
        Initial values u(0) > 0 and a2(0) (a3(0), … are 0).
    order : int
        The Sonine approximation: 2 (a2 only; the paper's and the first-Sonine equations) to
        5 (a2 … a5), for the models "full" and "constant"; "paper" has order 2 only.

    The equations are integrated in s = ln(1 + t) with y = (ln u, a2, 𝒩) by LSODA (rtol
    1e-12): a2 relaxes on the collision time while u evolves on τ0, so the system is stiff at
    late times, where LSODA switches to its implicit method.
    """
    checks.choice("model", model, MODELS)
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER - 1)
    if model == "paper" and order != 2:
        raise ValueError(
            "order must be 2 for model='paper' (its tables are the second-order expansion); "
            "use model='full' for higher orders"
        )
    times = time_grid(t)
    u0 = checks.scalar("u0", u0, low=0.0, low_open=True)
    a2_0 = checks.scalar("a2_0", a2_0, low=-1.0, high=1.0)
    rtol = checks.scalar("rtol", rtol, low=1e-14, high=1e-3)
    if model == "constant":
        if epsilon is None:
            raise ValueError("epsilon must be given for model='constant'")
        if delta is not None:
            raise ValueError("delta is not used by model='constant'; give epsilon only")
        epsilon = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
        mu = _mu_constant_factory(epsilon)
        delta_value = 0.0
    else:
        if delta is None:
            raise ValueError(f"delta must be given for model={model!r}")
        if epsilon is not None:
            raise ValueError(f"epsilon is not used by model={model!r}; give delta only")
        # the second-order tables stop describing a gas well before δ = 0.5 (at δ ≈ 0.7 the
        # truncated μ2 turns negative early on and the equations blow up)
        delta_value = checks.scalar("delta", delta, low=0.0, high=0.5)
        checks.choice("end", end, checks.ALLOWED_ENDS)
        if model == "paper":
            mu = _mu_paper
        else:
            # δ' only decreases as the gas cools; cover u up to 1.5 u0 for heated starts
            dp_max = max(delta_value * (2.0 * 1.5 * u0) ** 0.1, 1e-12)
            mu = _FullMoments(delta_value, end, dp_max) if order == 2 else None
    if order > 2:
        if model == "constant":
            higher = _SonineMoments(order, epsilon=epsilon)
        else:
            higher = _SonineMoments(order, end=end, dp_max=dp_max)
        return _solve_higher(higher, times, model, delta_value, epsilon, end, u0, a2_0, rtol)

    def rhs(s, y):
        log_u, a2, _ = y
        u = math.exp(log_u)
        dp = delta_value * (2.0 * u) ** 0.1
        m2, m4 = mu(dp, a2)
        b = _B0 * math.sqrt(u)
        dt_ds = math.exp(s)  # t = e^s − 1
        return [
            -2.0 / 3.0 * b * m2 * dt_ds,
            b * (4.0 / 3.0 * m2 * (1.0 + a2) - 4.0 / 15.0 * m4) * dt_ds,
            math.sqrt(u) * moments.frequency_ratio(a2) * dt_ds,
        ]

    s_eval = np.log1p(times)
    sol = _integrate(rhs, s_eval, [math.log(u0), a2_0, 0.0], rtol, [rtol, 1e-14, rtol])
    u = np.exp(sol.y[0])
    a2 = sol.y[1]
    dp = delta_value * (2.0 * u) ** 0.1
    m2m4 = np.array([mu(d, a) for d, a in zip(dp, a2, strict=True)])
    return KineticSolution(
        u=u,
        a2=a2,
        collisions_per_particle=sol.y[2],
        mu2=m2m4[:, 0],
        mu4=m2m4[:, 1],
        attrs={"u0": u0, "a2_0": a2_0, "rtol": rtol},
        full_moments=mu if model == "full" else None,
        **_identity(times, model, delta_value, epsilon, end),
    )


def _integrate(rhs, s_eval, y0, rtol, atol):
    """LSODA from s = 0 to the last of ``s_eval``; the grid t = [0] alone is the initial
    state (an empty span, on which LSODA would never end)."""
    if s_eval[-1] <= 0.0:
        return _InitialState(np.asarray(y0, dtype=float)[:, None])
    sol = solve_ivp(rhs, (0.0, float(s_eval[-1])), y0, method="LSODA", t_eval=s_eval,
                    rtol=rtol, atol=atol)  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the kinetic equations could not be integrated: {sol.message}")
    return sol


@dataclass
class _InitialState:
    y: np.ndarray


def _identity(times, model, delta_value, epsilon, end) -> dict:
    """What a solution records of its request, whatever the order."""
    return {
        "t": times,
        "delta": None if model == "constant" else delta_value,
        "model": model,
        "epsilon": epsilon if model == "constant" else None,
        "end": end,
    }


def _solve_higher(mu, times, model, delta_value, epsilon, end, u0, a2_0, rtol) -> KineticSolution:
    """:func:`solve` at order K >= 3: y = (ln u, a2, …, aK, 𝒩) in s = ln(1 + t)."""
    order = mu.order

    def rhs(s, y):
        u = math.exp(y[0])
        a = y[1:order]
        eq = mu.equations(delta_value * (2.0 * u) ** 0.1)
        b = _B0 * math.sqrt(u)
        dt_ds = math.exp(s)
        return [
            -2.0 / 3.0 * b * eq.mu[0](a) * dt_ds,
            *(b * dt_ds * eq.rates(a)),
            math.sqrt(u) * mu.frequency_ratio(a) * dt_ds,
        ]

    s_eval = np.log1p(times)
    y0 = [math.log(u0), a2_0, *([0.0] * (order - 2)), 0.0]
    sol = _integrate(rhs, s_eval, y0, rtol, [rtol, *([1e-14] * (order - 1)), rtol])
    u = np.exp(sol.y[0])
    coeffs = sol.y[1:order].T
    dp = delta_value * (2.0 * u) ** 0.1
    m2m4 = np.array(
        [[p(a) for p in mu.polynomials(d)[:2]] for d, a in zip(dp, coeffs, strict=True)]
    )
    return KineticSolution(
        u=u,
        a2=coeffs[:, 0].copy(),
        collisions_per_particle=sol.y[order],
        mu2=m2m4[:, 0],
        mu4=m2m4[:, 1],
        attrs={"u0": u0, "a2_0": a2_0, "rtol": rtol, "order": order},
        order=order,
        a_higher=coeffs[:, 1:].copy(),
        **_identity(times, model, delta_value, epsilon, end),
    )


def truncation_sensitivity(solution: KineticSolution) -> np.ndarray:
    """S_j(t) = ∂a_j/∂a_{K+1} along a solution of order K (model "full" or "constant"),
    quasi-statically: the shift of the stationary point of the order-K equations at δ'(t),
    a(t) per unit of the next coefficient, S = −(∂F/∂a)^{-1} ∂F/∂a_{K+1} with μ_p of order
    K + 1 (:mod:`granulargas.theory.hierarchy`). Shape (len(t), K − 1), float64.

    Quasi-static means that a(t) follows a slowly changing a_{K+1}; where a_{K+1} grows on the
    relaxation time of a (the first collisions), the actual shift lags behind and is smaller
    for a monotonic growth, so |S| |a_{K+1}| then bounds it from above."""
    if not isinstance(solution, KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    if solution.model == "paper":
        raise ValueError("solution: the sensitivity needs model 'full' or 'constant'")
    k = solution.order
    dp = (solution.delta or 0.0) * (2.0 * solution.u) ** 0.1
    if solution.model == "constant":
        nxt = _SonineMoments(k + 1, epsilon=solution.epsilon, n_moments=k)
    else:
        nxt = _SonineMoments(
            k + 1, end=solution.end, dp_max=max(float(dp.max()), 1e-12), n_moments=k
        )
    coeffs = np.column_stack([solution.coefficient(j) for j in range(2, k + 1)])
    out = np.empty((solution.t.size, k - 1))
    for i, (d, a) in enumerate(zip(dp, coeffs, strict=True)):
        eq = hierarchy.Equations(k, nxt.polynomials(float(d)))
        jac = eq.jacobian(np.append(a, 0.0))
        out[i] = np.linalg.solve(jac[:, :-1], -jac[:, -1])
    return out


def scaling_state(restitution, order: int = 3, linear: bool = True) -> hierarchy.ScalingState:
    """The scaling state of a gas with constant ε in the Sonine approximation of ``order``
    (:func:`granulargas.theory.hierarchy.scaling_state`)."""
    return hierarchy.scaling_state(restitution, order=order, linear=linear)


# ---------------------------------------------------------------------------------------------
# analytic forms
# ---------------------------------------------------------------------------------------------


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


__all__ = [  # noqa: RUF022
    "A2Features",
    "KineticSolution",
    "first_sonine_moments",
    "a2_features",
    "MODELS",
    "a2_linear",
    "a2_long_time",
    "a2_short_time",
    "collisions_zero_order",
    "haff_a2",
    "haff_u",
    "moment_coefficients",
    "solve",
    "tail_exponent",
    "tail_exponent_constant",
    "scaling_state",
    "tau0",
    "temperature_time",
    "truncation_sensitivity",
    "time_grid",
    "u1_long_time",
    "u_first_order",
    "u_zero_order",
]


# ---------------------------------------------------------------------------------------------
# features of a2(t)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class A2Features:
    """Features of a2(t) (times in τ_c(0)).

    ``extrema``: tuple of (t, a2, "max" | "min") in time order, refined by a parabola in ln t
    through the three grid points around each; ``sign_changes``: times where a2 changes sign
    (linear interpolation; the start a2(0) = 0 is not counted); ``stages``: the paper's stages
    as (name, t_start, t_end): "fast" (to the first extremum, a few collisions), for
    δ >= 0.15 "intermediate" (from the first, positive, maximum to the negative minimum), and
    "slow" (the decay to zero on the scale τ0, from the last extremum on).
    """

    extrema: tuple
    sign_changes: tuple
    stages: tuple


def a2_features(t, a2, rtol: float = 1e-9) -> A2Features:
    """Locate the extrema, sign changes and stages of a2(t) on a grid (t strictly increasing,
    best log-spaced; 1-D arrays of equal length). Changes of a2 smaller than
    ``rtol`` · max|a2| between grid points count as flat (no extremum in the plateau of a
    constant-ε gas); a sign change through an exact zero is counted once."""
    times = time_grid(t)
    a = checks.array("a2", a2, min_value=None, ndim=1)
    if a.shape != times.shape:
        raise ValueError(f"t and a2 must have equal shapes, got {times.shape} and {a.shape}")
    rtol = checks.scalar("rtol", rtol, low=0.0, high=1e-2)
    tol = rtol * float(np.max(np.abs(a))) if a.size else 0.0
    da = np.diff(a)
    trend = np.where(da > tol, 1, np.where(da < -tol, -1, 0))
    extrema = []
    last, last_i = 0, 0
    for i, tr in enumerate(trend):
        if tr == 0:
            continue
        if last != 0 and tr != last:
            # the extremum lies at the grid point where the trend turned (after any plateau)
            k = last_i + 1 + int(np.argmax(a[last_i + 1 : i + 1] * last))
            kind = "max" if last > 0 else "min"
            t_ext, a_ext = float(times[k]), float(a[k])
            if 0 < k < len(a) - 1 and times[k - 1] > 0:
                x = np.log(times[k - 1 : k + 2])
                c = np.polyfit(x, a[k - 1 : k + 2], 2)
                if c[0] != 0:
                    x0 = -c[1] / (2 * c[0])
                    if x[0] <= x0 <= x[2]:
                        t_ext, a_ext = float(np.exp(x0)), float(np.polyval(c, x0))
            extrema.append((t_ext, a_ext, kind))
        last, last_i = tr, i
    # sign changes: between successive nonzero values of opposite sign
    nz = np.flatnonzero(np.abs(a) > tol)
    changes = []
    for i, j in itertools.pairwise(nz):
        if np.sign(a[i]) != np.sign(a[j]):
            if j == i + 1:
                frac = a[i] / (a[i] - a[j])
                changes.append(float(times[i] + frac * (times[j] - times[i])))
            else:
                changes.append(float(times[(i + j) // 2]))
    stages = []
    if extrema:
        first = extrema[0]
        stages.append(("fast", float(times[0]), first[0]))
        if first[1] > 0 and len(extrema) > 1:
            stages.append(("intermediate", first[0], extrema[1][0]))
        stages.append(("slow", extrema[-1][0] if len(extrema) > 1 else first[0], float(times[-1])))
    return A2Features(tuple(extrema), tuple(changes), tuple(stages))
