"""Kinetic theory of the homogeneous cooling state (paper, section 3), for any restitution law.

Units: time in the initial mean collision time τ_c(0), temperature u = T/T0, m = 1, velocities
in (T0/m)^{1/2}; a law ε(v) is met at the impact speed v = g (2u)^{1/2} of a pair with normal
relative speed g in thermal units; for viscoelastic spheres δ = A κ^{2/5} T0^{1/10} and
δ'(t) = δ (2u)^{1/10}.

Equations (eqs. ``dTdt``, ``eqa2`` with B = (8π)^{-1/2} τ_c(0)^{-1} u^{1/2}):

    u̇  = −(2/3) (8π)^{-1/2} u^{3/2} μ2(u, a2)
    ȧ2 = (8π)^{-1/2} u^{1/2} [(4/3) μ2 (1 + a2) − (4/15) μ4]

(and at order K the equations of :mod:`granulargas.theory.hierarchy` for a2 … aK), with μ_p
of the truncated Sonine distribution:

* ``solve(law, t, order=K)``: the exact ε(v) of a restitution law
  (:class:`granulargas.models.RestitutionLaw`), μ_p from :mod:`granulargas.theory.law_moments`
  (elastic part exact, the excess integrals by quadrature, tabulated along ln u);
* the legacy forms: ``model="paper"`` (``solve(delta, t)``), the paper's second-order tables
  A_kn, B_kn in δ′ (with its misprints corrected), which reproduce eqs. ``genseteq1``,
  ``genseteq2`` — an approximation of its own, not a law; ``model="full"`` (δ) and
  ``model="constant"`` (``epsilon``), which are the laws ``Viscoelastic(delta, end=end)`` and
  ``Constant(epsilon)`` solved as above.

Besides, 𝒩(t), the collisions per particle, is integrated along: d𝒩/dt = u^{1/2} R(a), with
R the collision-frequency ratio of the Sonine distribution
(:func:`~granulargas.theory.moments.frequency_ratio`).
:func:`estimate` is the cheap Maxwellian (a = 0) form of u(t) and 𝒩(t) for any law.

A driven gas: ``solve(law, t, order=K, drive=...)`` adds a forcing's terms to the same
equations, and :func:`steady_state` is the state where it balances the cooling
(:mod:`granulargas.theory.driven`).
"""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from numpy.polynomial import chebyshev
from scipy.integrate import solve_ivp

from granulargas import checks, forcing, io, models
from granulargas.theory import driven, hierarchy, law_moments, moments

# the closed-form solutions live in asymptotics; their names are also kinetics's
from granulargas.theory.asymptotics import (
    a2_linear,
    a2_long_time,
    a2_short_time,
    collisions_zero_order,
    haff_u,
    tail_exponent,
    tail_exponent_constant,
    tau0,
    temperature_time,
    u1_long_time,
    u_first_order,
    u_zero_order,
)
from granulargas.theory.driven import SteadyState, steady_state
from granulargas.theory.mixture import temperature_ratios  # a mixture's scaling state
from granulargas.theory.moments import haff_a2, moment_coefficients

#: (8π)^{-1/2}: B(t) = (8π)^{-1/2} τ_c(0)^{-1} u^{1/2}.
_B0 = 1.0 / math.sqrt(8.0 * math.pi)

#: The legacy models of :func:`solve` (module docstring).
MODELS = ("paper", "full", "constant")
#: The parameter each legacy model takes: δ, or a constant ε.
_LEGACY_PARAMETER = {"paper": "delta", "full": "delta", "constant": "epsilon"}


#: The latest time the equations are solved to, τ_c(0): far beyond the end of any
#: homogeneous cooling state (u ≈ 1e-50 for viscoelastic spheres), short of the range where
#: e^s (t = e^s − 1) overflows (t = 1e300 did) and where the full model's moments at the tiny
#: δ′ of late times slow the integration down (seconds at 1e30, 30 s at 1e60, δ = 0.3).
T_MAX = 1e30


def time_grid(t) -> np.ndarray:
    """``t`` checked as the kinetic equations take it: a non-empty, strictly increasing 1-D
    array of times in [0, :data:`T_MAX`] (τ_c(0); float64)."""
    return checks.times("t", t, T_MAX)


# ---------------------------------------------------------------------------------------------
# μ2, μ4: the paper's tables, and the δ′ tabulation of the viscoelastic law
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


def first_sonine_moments(solution: KineticSolution) -> law_moments.LawMoments:
    """The moments of the first Sonine approximation (order 2: μ2, μ4, τ_E/τ_v as functions
    of u and a2, :class:`~granulargas.theory.law_moments.LawMoments`) of a solution's law: its
    own for a solution of order 2, built for one of higher order (for the first-approximation
    τ_v of :func:`granulargas.theory.diffusion.diffusion_coefficient`)."""
    if not isinstance(solution, KineticSolution) or solution.model == "paper":
        raise ValueError(
            "solution must be a KineticSolution of a law (solve(law, t) or model 'full' or "
            "'constant'; the 'paper' model has no exact ε)"
        )
    if solution.order == 2 and solution.moments is not None:
        return solution.moments
    return law_moments.LawMoments(solution.law, 2, u_max=float(np.max(solution.u)))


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
    """μ2, μ4 (and τ_E/τ_v) of the viscoelastic law as functions of δ′ and a2: the route the
    solver took before it took any law, kept as an independent check of
    :class:`~granulargas.theory.law_moments.LawMoments` (its other variable, δ′ instead of
    ln u, and its other quadrature, Gauss–Legendre in g^{1/5}).

    The elastic part (ε = 1) is exact (the rational tables A_0n, B_0n); only the integrals of
    ε^j − 1, ΔI_jm(δ') = ∫ g^{m+1} e^{−g²/2} (ε(δ' g^{1/5})^j − 1) dg, are tabulated, once per
    run, as Chebyshev interpolants in √δ' on [0, √δ'_max] (ε contains β^{5/2}, so ΔI is
    smooth in √δ', not in δ').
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


# ---------------------------------------------------------------------------------------------
# the solver
# ---------------------------------------------------------------------------------------------


def law_attributes(law) -> dict:
    """A law's :meth:`~granulargas.models.RestitutionLaw.to_dict` as result attributes:
    numbers and strings as they are, lists as float64 arrays, booleans as 0/1, a nested dict
    flattened with ``key_subkey``, None left out."""
    out: dict = {}

    def put(key, value):
        if value is None:
            return
        if isinstance(value, dict):
            for k, v in value.items():
                put(f"{key}_{k}", v)
        elif isinstance(value, bool | np.bool_):
            out[key] = int(value)
        elif isinstance(value, list | tuple | np.ndarray):
            out[key] = np.asarray(value, dtype=float)
        else:
            out[key] = value

    for key, value in law.to_dict().items():
        put(key, value)
    return out


@dataclass
class KineticSolution:
    """Solution of the kinetic equations.

    Arrays (float64, shape (len(t),)): ``t`` [τ_c(0)], ``u`` = T/T0, ``a2``,
    ``collisions_per_particle`` 𝒩(t), ``mu2``, ``mu4``; from ``order`` 3 on also ``a3`` (and
    ``a4``, … up to the order), kept in ``a_higher`` (shape (len(t), order − 2)). ``law``: the
    restitution law (for ``model="paper"`` the viscoelastic law its tables expand). Scalars
    kept from the legacy forms: ``delta`` (δ of a viscoelastic law, else None), ``epsilon``
    (a constant law's ε, else None), ``model`` ("paper"; "full" for a law whose ε depends on
    v, "constant" for a constant one), ``end``, ``order``. ``moments``: the tabulated
    :class:`~granulargas.theory.law_moments.LawMoments` the solver used (None for "paper").
    ``drive``: the :class:`~granulargas.forcing.Drive` of a driven solution, None for free
    cooling.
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
    moments: object = field(default=None, repr=False, compare=False)
    order: int = 2
    a_higher: np.ndarray | None = None
    law: object = None
    drive: object = None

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
        """The solution as an ``xarray.Dataset`` on coordinate ``t``, with parameters (the
        law's dict flattened, :func:`law_attributes`) and provenance in its attributes."""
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
            **({"delta": self.delta} if self.delta is not None else {}),
            **({"epsilon": self.epsilon} if self.epsilon is not None else {}),
            **(law_attributes(self.law) if self.law is not None else {"end": self.end}),
            **self.attrs,
            **io.provenance(),
        }
        t = ("t", self.t, dict(io.TIME_ATTRS))
        return xr.Dataset(data, coords={"t": t}, attrs=attrs)


def solve(
    law=None,
    t=None,
    model: str | None = None,
    *,
    delta=None,
    epsilon=None,
    end: str | None = None,
    u0: float = 1.0,
    a2_0: float = 0.0,
    rtol: float = 1e-12,
    order: int = 2,
    drive=None,
    a3_0: float = 0.0,
) -> KineticSolution:
    """Solve the kinetic equations for u(t), a2(t), …, 𝒩(t) of a restitution law (module
    docstring), in the Sonine approximation of ``order``.

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw, or a number δ (legacy)
        The law (``model`` then None). A number is the legacy δ of ``model`` "paper" (the
        default) or "full", in [0, 0.5]; None with ``delta=`` or ``epsilon=`` the same.
    t : array_like, shape (n,)
        Output times in units of τ_c(0), >= 0 and strictly increasing, at most :data:`T_MAX`.
    model : {"paper", "full", "constant"}, optional
        Legacy forms only: "paper" (the paper's tables; δ), "full" (= the law
        ``Viscoelastic(delta, end=end)``), "constant" (= ``Constant(epsilon)``).
    delta, epsilon : float, optional
        Legacy: δ in [0, 0.5] ("paper", "full"); constant ε in (0, 1] ("constant").
    end : {"force", "overlap"}, optional
        Legacy: the end condition of the viscoelastic collision (default "force").
    u0, a2_0 : float
        Initial values u(0) > 0 and a2(0) in [−1, 1].
    rtol : float
        Relative tolerance of the integration, in [1e-14, 1e-3].
    order : int
        The Sonine approximation: 2 (a2 only; the paper's and the first-Sonine equations) to
        5 (a2 … a5); "paper" has order 2 only.
    drive : granulargas.forcing.Drive, optional
        A forcing (:mod:`granulargas.theory.driven`: d ln u/dt gains ξ0²/u − 2γ, da_k/dt
        gains −k (ξ0²/u) a_k); None is free cooling.
    a3_0 : float
        Initial a3(0) in [−1, 1] (order >= 3; a4(0), … are 0).

    The equations are integrated in s = ln(1 + t) with y = (ln u, a2, …, 𝒩) by LSODA: the a_k
    relax on the collision time while u evolves on the cooling time, so the system is stiff at
    late times, where LSODA switches to its implicit method. With a drive they are integrated
    in t itself (:func:`granulargas.theory.driven.with_drive`): the gas becomes steady, and in
    s the factor dt/ds = 1 + t would magnify the rounding of its balanced rates.
    ``attrs["moment_table_error"]``
    of a law's solution: the a-posteriori relative error of its tabulated moments.
    """
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER - 1)
    extra = {"drive": forcing.as_drive(drive), "a3_0": checks.scalar("a3_0", a3_0, low=-1.0,
                                                                       high=1.0)}  # fmt: skip
    if order == 2 and extra["a3_0"] != 0.0:
        raise ValueError(f"a3_0 = {a3_0!r} needs order >= 3 (order 2 has no a3)")
    if isinstance(law, models.RestitutionLaw):
        if model is not None or delta is not None or epsilon is not None or end is not None:
            raise ValueError(
                "model, delta, epsilon and end are for the legacy forms solve(delta, t, "
                "model=...); a law is solved with its own ε(v): give solve(law, t, order=...)"
            )
        times, u0, a2_0, rtol = _request(t, u0, a2_0, rtol)
        return _solve_law(law, times, order, u0, a2_0, rtol, _law_identity(law), **extra)
    if law is not None:
        if isinstance(law, bool) or not isinstance(law, numbers.Real):
            raise ValueError(
                "law must be a restitution law (granulargas.models.RestitutionLaw, e.g. "
                f"granulargas.PowerLaw) or, in the legacy form, a number δ; got {law!r}"
            )
        if delta is not None:
            raise ValueError("delta is given twice: as the first argument and as delta=")
        delta = law
    model = "paper" if model is None else model
    checks.choice("model", model, MODELS)
    end = "force" if end is None else end
    if model == "paper" and order != 2:
        raise ValueError(
            "order must be 2 for model='paper' (its tables are the second-order expansion); "
            "use model='full' for higher orders"
        )
    times, u0, a2_0, rtol = _request(t, u0, a2_0, rtol)
    if _LEGACY_PARAMETER[model] == "epsilon":
        if epsilon is None:
            raise ValueError(f"epsilon must be given for model={model!r}")
        if delta is not None:
            raise ValueError(f"delta is not used by model={model!r}; give epsilon only")
        epsilon = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True)
        identity = {"delta": None, "model": model, "epsilon": epsilon, "end": end}
        law = models.Constant(epsilon)
        return _solve_law(law, times, order, u0, a2_0, rtol, identity, **extra)
    if delta is None:
        raise ValueError(f"delta must be given for model={model!r}")
    if epsilon is not None:
        raise ValueError(f"epsilon is not used by model={model!r}; give delta only")
    # the second-order tables stop describing a gas well before δ = 0.5 (at δ ≈ 0.7 the
    # truncated μ2 turns negative early on and the equations blow up)
    delta_value = checks.scalar("delta", delta, low=0.0, high=0.5)
    checks.choice("end", end, checks.ALLOWED_ENDS)
    identity = {"delta": delta_value, "model": model, "epsilon": None, "end": end}
    law = models.Viscoelastic(delta_value, end=end)
    if model == "paper":
        return _solve_paper(law, times, u0, a2_0, rtol, identity, extra["drive"])
    return _solve_law(law, times, order, u0, a2_0, rtol, identity, **extra)


def _request(t, u0, a2_0, rtol):
    return (
        time_grid(t),
        checks.scalar("u0", u0, low=0.0, low_open=True),
        checks.scalar("a2_0", a2_0, low=-1.0, high=1.0),
        checks.scalar("rtol", rtol, low=1e-14, high=1e-3),
    )


def _law_identity(law) -> dict:
    """What a law's solution records in the legacy fields (class docstring)."""
    params = law.to_dict()
    eps = law.constant_epsilon
    return {
        "delta": params.get("delta"),
        "model": "full" if eps is None else "constant",
        "epsilon": eps,
        "end": params.get("end", "force"),
    }


def _solve_paper(law, times, u0, a2_0, rtol, identity, drive=None) -> KineticSolution:
    """The paper's model: μ2, μ4 from its tables at δ′ = δ (2u)^{1/10}."""
    delta = identity["delta"]

    def rhs(s, y):
        log_u, a2, _ = y
        u = math.exp(log_u)
        m2, m4 = _mu_paper(delta * (2.0 * u) ** 0.1, a2)
        b = _B0 * math.sqrt(u)
        dt_ds = math.exp(s)  # t = e^s − 1
        return [
            -2.0 / 3.0 * b * m2 * dt_ds,
            b * (4.0 / 3.0 * m2 * (1.0 + a2) - 4.0 / 15.0 * m4) * dt_ds,
            math.sqrt(u) * moments.frequency_ratio(a2) * dt_ds,
        ]

    s_eval = np.log1p(times)
    rhs, s_eval = _driven(rhs, drive, 2, s_eval, times)
    sol = _integrate(rhs, s_eval, [math.log(u0), a2_0, 0.0], rtol, [rtol, 1e-14, rtol])
    u = np.exp(sol.y[0])
    a2 = sol.y[1]
    dp = delta * (2.0 * u) ** 0.1
    m2m4 = np.array([_mu_paper(d, a) for d, a in zip(dp, a2, strict=True)])
    return KineticSolution(
        t=times,
        u=u,
        a2=a2,
        collisions_per_particle=sol.y[2],
        mu2=m2m4[:, 0],
        mu4=m2m4[:, 1],
        attrs={"u0": u0, "a2_0": a2_0, "rtol": rtol, **driven.drive_attributes(drive)},
        law=law,
        drive=None if drive is None or drive.is_free else drive,
        **identity,
    )


def _solve_law(
    law, times, order, u0, a2_0, rtol, identity, drive=None, a3_0=0.0
) -> KineticSolution:
    """A law's equations of ``order``: y = (ln u, a2, …, aK, 𝒩) in s = ln(1 + t), with the
    terms of ``drive`` (None or a free drive: none)."""
    mom = law_moments.LawMoments(law, order, u_max=u0)
    if order == 2:

        def rhs(s, y):
            u = math.exp(y[0])
            a2 = y[1]
            m2, m4 = mom.mu2_mu4(u, a2)
            b = _B0 * math.sqrt(u)
            dt_ds = math.exp(s)  # t = e^s − 1
            return [
                -2.0 / 3.0 * b * m2 * dt_ds,
                b * (4.0 / 3.0 * m2 * (1.0 + a2) - 4.0 / 15.0 * m4) * dt_ds,
                math.sqrt(u) * mom.frequency_ratio2(a2) * dt_ds,
            ]

    else:

        def rhs(s, y):
            u = math.exp(y[0])
            a = y[1:order]
            mu2, rates = mom.rates(u, a)
            b = _B0 * math.sqrt(u)
            dt_ds = math.exp(s)
            return [
                -2.0 / 3.0 * b * mu2 * dt_ds,
                *(b * dt_ds * rates),
                math.sqrt(u) * mom.frequency_ratio(a) * dt_ds,
            ]

    s_eval = np.log1p(times)
    y0 = [math.log(u0), a2_0, *([a3_0] * (order > 2)), *([0.0] * (order - 3)), 0.0]
    rhs, s_eval = _driven(rhs, drive, order, s_eval, times)
    sol = _integrate(rhs, s_eval, y0, rtol, [rtol, *([1e-14] * (order - 1)), rtol])
    u = np.exp(sol.y[0])
    coeffs = sol.y[1:order].T
    m2m4 = np.array(
        [[p(a) for p in mom.polynomials(ui)[:2]] for ui, a in zip(u, coeffs, strict=True)]
    )
    attrs = {"u0": u0, "a2_0": a2_0, "rtol": rtol, **({"order": order} if order > 2 else {})}
    attrs["moment_table_error"] = mom.error
    attrs.update({**({"a3_0": a3_0} if a3_0 != 0.0 else {}), **driven.drive_attributes(drive)})
    return KineticSolution(
        t=times,
        u=u,
        a2=coeffs[:, 0].copy(),
        collisions_per_particle=sol.y[order],
        mu2=m2m4[:, 0],
        mu4=m2m4[:, 1],
        attrs=attrs,
        moments=mom,
        order=order,
        a_higher=coeffs[:, 1:].copy() if order > 2 else None,
        law=law,
        drive=None if drive is None or drive.is_free else drive,
        **identity,
    )


def resolve(solution: KineticSolution, t) -> KineticSolution:
    """The same request as ``solution`` (law or paper model, order, u0, a2_0, a3_0, rtol,
    drive) solved at other times ``t``."""
    if not isinstance(solution, KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    times, u0, a2_0, rtol = _request(
        t,
        solution.attrs.get("u0", 1.0),
        solution.attrs.get("a2_0", 0.0),
        solution.attrs.get("rtol", 1e-12),
    )
    identity = {k: getattr(solution, k) for k in ("delta", "model", "epsilon", "end")}
    if solution.model == "paper":
        return _solve_paper(solution.law, times, u0, a2_0, rtol, identity, solution.drive)
    return _solve_law(solution.law, times, solution.order, u0, a2_0, rtol, identity,
                      solution.drive, solution.attrs.get("a3_0", 0.0))  # fmt: skip


def _driven(rhs, drive, order, s_eval, times):
    """(rhs, grid) to integrate: the equations in s on ``s_eval`` for free cooling, those of
    :func:`granulargas.theory.driven.with_drive` in t on ``times`` for a drive."""
    in_time = driven.with_drive(rhs, drive, order)
    return (rhs, s_eval) if in_time is None else (in_time, times)


def _integrate(rhs, s_eval, y0, rtol, atol):
    """LSODA from s = 0 to the last of ``s_eval``; the grid t = [0] alone is the initial
    state (an empty span, on which LSODA would never end)."""
    if s_eval[-1] <= 0.0:
        return _InitialState(np.asarray(y0, dtype=float)[:, None])
    sol = solve_ivp(rhs, (0.0, float(s_eval[-1])), y0, method="LSODA", t_eval=s_eval,
                    rtol=rtol, atol=atol, jac=getattr(rhs, "jacobian", None))  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the kinetic equations could not be integrated: {sol.message}")
    return sol


@dataclass
class _InitialState:
    y: np.ndarray


def truncation_sensitivity(solution: KineticSolution) -> np.ndarray:
    """S_j(t) = ∂a_j/∂a_{K+1} along a solution of order K (of a law, not the 'paper' model),
    quasi-statically: the shift of the stationary point of the order-K equations at u(t),
    a(t) per unit of the next coefficient, S = −(∂F/∂a)^{-1} ∂F/∂a_{K+1} with μ_p of order
    K + 1 (:mod:`granulargas.theory.hierarchy`). Shape (len(t), K − 1), float64.

    Quasi-static means that a(t) follows a slowly changing a_{K+1}; where a_{K+1} grows on the
    relaxation time of a (the first collisions), the actual shift lags behind and is smaller
    for a monotonic growth, so |S| |a_{K+1}| then bounds it from above."""
    if not isinstance(solution, KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    if solution.model == "paper":
        raise ValueError("solution: the sensitivity needs a law's solution, not model 'paper'")
    k = solution.order
    nxt = law_moments.LawMoments(solution.law, k + 1, n_moments=k, u_max=float(np.max(solution.u)))
    coeffs = np.column_stack([solution.coefficient(j) for j in range(2, k + 1)])
    out = np.empty((solution.t.size, k - 1))
    for i, (u, a) in enumerate(zip(solution.u, coeffs, strict=True)):
        eq = hierarchy.Equations(k, nxt.polynomials(float(u)))
        jac = eq.jacobian(np.append(a, 0.0))
        out[i] = np.linalg.solve(jac[:, :-1], -jac[:, -1])
    return out


def scaling_state(restitution, order: int = 3, linear: bool = True) -> hierarchy.ScalingState:
    """The scaling state of a gas with constant ε (or of a law whose ε tends to a constant
    below 1 at low speeds) in the Sonine approximation of ``order``
    (:func:`granulargas.theory.hierarchy.scaling_state`)."""
    return hierarchy.scaling_state(restitution, order=order, linear=linear)


# ---------------------------------------------------------------------------------------------
# cheap estimates for any law
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Estimate:
    """The Maxwellian estimate of a law's cooling (:func:`estimate`): ``t`` [τ_c(0)], ``u`` =
    T/T0 and ``collisions_per_particle`` 𝒩 (float64, shape (n,))."""

    t: np.ndarray
    u: np.ndarray
    collisions_per_particle: np.ndarray


def estimate(law, t) -> Estimate:
    """u(t) and 𝒩(t) of a law with the distribution held Maxwellian (a = 0): the cheap
    estimate for planning a run (well under a second for any law and t up to :data:`T_MAX`).

    u̇ = −(2/3)(8π)^{-1/2} u^{3/2} μ2(u, 0), d𝒩/dt = u^{1/2}, with μ2(u, 0) =
    √(2π) ∫ g³ e^{−g²/2} (1 − ε(g (2u)^{1/2})²) dg / 2 (:mod:`granulargas.theory.law_moments`);
    for a constant ε Haff's law u = (1 + γ0 t)^{-2}, 𝒩 = ln(1 + γ0 t)/γ0, γ0 = (1 − ε²)/6
    (γ0 t → 0: 𝒩 = t). It differs from :func:`solve` by the a2 terms of the cooling rate and
    the collision frequency (a few per cent at most in u for ε >= 0.5)."""
    law = models.check_law("law", law)
    times = time_grid(t)
    eps = law.constant_epsilon
    if eps is not None:
        gamma = (1.0 - eps * eps) / 6.0
        coll = np.log1p(gamma * times) / gamma if gamma > 0.0 else times.copy()
        return Estimate(times, (1.0 + gamma * times) ** -2.0, coll)
    sol = _maxwellian(law, np.log1p(times), None)
    return Estimate(times, np.exp(sol.y[0]), sol.y[1])


def cooling_time(law, u, t_max: float = T_MAX) -> float:
    """The time [τ_c(0)] at which :func:`estimate` reaches u = T/T0 (in (0, 1)); inf if it
    does not by ``t_max``."""
    law = models.check_law("law", law)
    target = checks.scalar("u", u, low=0.0, high=1.0, low_open=True, high_open=True)
    t_max = checks.scalar("t_max", t_max, low=0.0, low_open=True, high=T_MAX)
    eps = law.constant_epsilon
    if eps is not None:
        if eps == 1.0:
            return math.inf
        t = (target**-0.5 - 1.0) * 6.0 / (1.0 - eps * eps)
        return t if t <= t_max else math.inf
    sol = _maxwellian(law, np.array([math.log1p(t_max)]), math.log(target))
    return float(np.expm1(sol.t_events[0][0])) if sol.t_events[0].size else math.inf


def _maxwellian(law, s_eval, log_target):
    mu2 = law_moments.maxwell_mu2(law)

    def rhs(s, y):
        u = math.exp(y[0])
        dt_ds = math.exp(s)
        return [-2.0 / 3.0 * _B0 * math.sqrt(u) * mu2(u) * dt_ds, math.sqrt(u) * dt_ds]

    events = None
    if log_target is not None:

        def events(_s, y):
            return y[0] - log_target

        events.terminal = True
    if s_eval[-1] <= 0.0:
        return _InitialState(np.zeros((2, s_eval.size)))
    sol = solve_ivp(rhs, (0.0, float(s_eval[-1])), [0.0, 0.0], method="LSODA",
                    t_eval=None if events else s_eval, rtol=1e-8, atol=[1e-10, 1e-10],
                    events=events)  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the Maxwellian cooling could not be integrated: {sol.message}")
    return sol


__all__ = [  # noqa: RUF022
    "A2Features",
    "Estimate",
    "KineticSolution",
    "SteadyState",
    "cooling_time",
    "estimate",
    "law_attributes",
    "resolve",
    "first_sonine_moments",
    "a2_features",
    "MODELS",
    "haff_a2",
    "moment_coefficients",
    "solve",
    "scaling_state",
    "steady_state",
    "tau0",
    "temperature_ratios",
    "a2_linear",
    "a2_long_time",
    "a2_short_time",
    "collisions_zero_order",
    "haff_u",
    "tail_exponent",
    "tail_exponent_constant",
    "temperature_time",
    "u1_long_time",
    "u_first_order",
    "u_zero_order",
    "truncation_sensitivity",
    "time_grid",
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
