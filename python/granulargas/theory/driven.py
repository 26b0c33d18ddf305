"""The kinetic theory of a driven gas, for any restitution law: the drive's terms in the moment
equations, and the steady state where the drive's heating balances the collisions' cooling.

Units as in :mod:`granulargas.theory.kinetics`: m = 1, T0 = 1, u = T/T0, velocities in
(T0/m)^{1/2}, time in τ_c(0). A drive (:mod:`granulargas.forcing`) is known here by its two
numbers only, the friction γ [1/τ_c(0)] and the noise ξ0² [(T0/m)/τ_c(0)] of its
Fokker–Planck operator ∂f/∂t|drive = γ ∇_v·(v f) + (ξ0²/2) ∇_v² f.

The drive's terms
-----------------
For ψ(v), d⟨ψ⟩/dt|drive = −γ ⟨v·∇ψ⟩ + (ξ0²/2) ⟨∇²ψ⟩ (by parts). With ψ = v^{2p} in 3D,
v·∇v^{2p} = 2p v^{2p} and ∇²v^{2p} = 2p(2p + 1) v^{2p−2}, so (:func:`moment_rate`)

    d⟨v^{2p}⟩/dt|drive = −2pγ ⟨v^{2p}⟩ + p(2p + 1) ξ0² ⟨v^{2p−2}⟩,

and p = 1 (⟨v²⟩ = 3u) gives du/dt|drive = ξ0² − 2γu (:meth:`granulargas.forcing.Drive.heating`).
In the Sonine variables of :mod:`granulargas.theory.hierarchy` (c = v/v0, v0 = (2u)^{1/2},
M_k = ⟨c^{2k}⟩ = ν_{0,2k} + Σ_j ν_{j,2k} a_j) the drive adds to dM_k/dt

    (1/v0^{2k}) d⟨v^{2k}⟩/dt|drive − k M_k (du/dt|drive)/u = (ξ0²/u) k [(2k + 1)/2 M_{k−1} − M_k]:

the friction cancels (it rescales every velocity alike, so it leaves the shape of f alone) and
the noise enters through ξ0²/u. As ν_{0,2k} = (2k + 1)/2 ν_{0,2(k−1)} the Maxwellian part
cancels too, and what is left is the Ornstein–Uhlenbeck operator of the rescaled noise, whose
eigenfunctions are the Sonine polynomials: the drive adds (:func:`shape_rates`)

    da_k/dt|drive = −k (ξ0²/u) a_k,      d ln u/dt|drive = ξ0²/u − 2γ,

exactly, with no coupling between the a_k and no truncation error (the tests derive both from
the Fokker–Planck operator with sympy). :func:`with_drive` adds them to the right-hand side
that :func:`granulargas.theory.kinetics.solve` integrates (in t, not in ln(1 + t)).

The steady state
----------------
With B = (8π)^{-1/2} u^{1/2} (per τ_c(0)) and the residuals F_k(a; u) = (2k/3) μ2 M_k − μ_{2k}
of the collisions (:class:`granulargas.theory.hierarchy.Equations`, μ_p of the law at u,
:class:`granulargas.theory.law_moments.LawMoments`), the steady state solves

    energy:  ξ0² − 2γu = ζ u,     ζ = (2/3) B μ2(u, a)     (ζ: the cooling rate, 1/τ_c(0)),
    shape:   G(a; u) = F(a; u) − (2γ/B + (2/3) μ2(u, a)) N K a = 0,

the shape equations N ȧ = B F − (ξ0²/u) N K a (N = (ν_{j,2k}), K = diag(2 … K)) with ξ0²/u
replaced by the energy balance. For white noise at order 2 G is 5μ2 − μ4 (van Noije &
Ernst's condition μ4 = 5μ2). Two variants, as for the scaling state:

* ``linear``: G linearised in the a_k at fixed u, G(0; u) + ∂_aG(0; u) a = 0 (the product
  μ2(a) a taken as μ2(0) a); for constant ε and white noise at order 2 this is van Noije &
  Ernst's a2 = 16(1 − ε)(1 − 2ε²)/(241 − 177ε + 30ε²(1 − ε)) (Granular Matter 1, 57 (1998));
* ``quadratic``: G as it is, the stationary point of the equations that ``solve`` integrates
  at the same order (the root continued from the linear one).

Either way u solves the energy balance with μ2(u, a(u)) as the order's polynomial in a, by
bracketing in ln u and Brent's method; a law whose ε depends on the impact speed has its a
depend on u (for viscoelastic spheres through δ′ = δ (2u)^{1/10}), so that T_st and a2 depend
on ξ0. A drive with no noise has no steady state (a friction alone only cools), nor has a gas
whose collisions do not cool it (ε ≡ 1 under white noise): both are refused.

May import: what the theory may (:mod:`granulargas.theory`); here checks, io, models, forcing,
hierarchy, law_moments and moments.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from granulargas import checks, forcing, io, models
from granulargas.theory import hierarchy, law_moments, moments

#: (8π)^{-1/2}: B = (8π)^{-1/2} τ_c(0)^{-1} u^{1/2}.
B0 = 1.0 / math.sqrt(8.0 * math.pi)
#: The variants of :func:`steady_state` (module docstring).
VARIANTS = ("linear", "quadratic")
#: The relative step of the finite-difference Jacobian of :func:`with_drive` (√ of the
#: rounding).
_FD_STEP = 1.5e-8
#: The range of ln u in which :func:`steady_state` looks for the energy balance.
LOG_U_RANGE = (-300.0, 300.0)


# ---------------------------------------------------------------------------------------------
# the drive's terms
# ---------------------------------------------------------------------------------------------


def moment_rate(p: int, friction: float, noise: float, moment, lower_moment):
    """d⟨v^{2p}⟩/dt from the drive alone, −2pγ ⟨v^{2p}⟩ + p(2p + 1) ξ0² ⟨v^{2p−2}⟩, in 3D.

    ``p`` >= 1; ``friction`` γ [1/τ_c(0)], ``noise`` ξ0² [(T0/m)/τ_c(0)]; ``moment`` ⟨v^{2p}⟩
    and ``lower_moment`` ⟨v^{2p−2}⟩ in (T0/m)^p and (T0/m)^{p−1} (scalars or arrays of one
    shape). The result is in (T0/m)^p/τ_c(0)."""
    p = checks.integer("p", p, low=1)
    return -2.0 * p * friction * np.asarray(moment) + p * (2 * p + 1) * noise * np.asarray(
        lower_moment
    )


def log_temperature_rate(drive, u):
    """d ln u/dt from the drive alone, ξ0²/u − 2γ [1/τ_c(0)], at u = T/T0 > 0 (scalar or
    array)."""
    d = forcing.as_drive(drive)
    return d.noise / np.asarray(u) - 2.0 * d.friction


def shape_rates(drive, u: float, a) -> np.ndarray:
    """da_k/dt from the drive alone, −k (ξ0²/u) a_k for k = 2 … K (module docstring), at
    u = T/T0 and a = (a2, …, aK); float64, shape (K − 1,), in 1/τ_c(0)."""
    d = forcing.as_drive(drive)
    a = np.asarray(a, dtype=float)
    k = np.arange(2, a.size + 2)
    return -k * (d.noise / u) * a


def with_drive(rhs, drive, order: int):
    """The kinetic equations of a driven gas in the time t itself [τ_c(0)]: ``rhs(s, y)``, the
    collisions' right-hand side in s = ln(1 + t) of y = (ln u, a2, …, aK, 𝒩) with K =
    ``order``, divided by dt/ds = 1 + t, plus the drive's terms (:func:`log_temperature_rate`,
    :func:`shape_rates`). None for a free drive (whose equations stay in s).

    Why t and not s: a driven gas becomes steady, and in s each rate carries the factor
    dt/ds = 1 + t, which multiplies the rounding of the balanced rates (about 1e-16 of the
    drive's) into values that the integrator's error control and its finite-difference
    Jacobian take for real ones (at t = 1e26 its trial steps overflowed u); in t the rates of
    the steady state stay at their rounding, and the implicit method steps over it with steps
    that grow with t. The function has a ``jacobian(t, y)`` attribute (finite differences with
    steps of the size of the variables) for the integrator."""
    d = forcing.as_drive(drive)
    if d.is_free:
        return None
    noise, friction = d.noise, d.friction
    k = np.arange(2, order + 1, dtype=float)

    def driven(t, y):
        out = np.array(rhs(math.log1p(t), y), dtype=float) / (1.0 + t)
        rate = noise / math.exp(y[0])
        out[0] += rate - 2.0 * friction
        out[1:order] -= k * rate * np.asarray(y[1:order])
        return out

    def jacobian(t, y):
        # forward differences in ln u and the a_k (nothing depends on 𝒩), with steps of the
        # size of the variables; LSODA's own scale its steps with its step in t, which the
        # steady state lets grow to the time itself (steps in ln u of hundreds at t ~ 1e28)
        y = np.asarray(y, dtype=float)
        f0 = driven(t, y)
        jac = np.zeros((y.size, y.size))
        for j in range(order):
            step = _FD_STEP * max(1.0, abs(y[j]))
            yj = y.copy()
            yj[j] += step
            jac[:, j] = (driven(t, yj) - f0) / step
        return jac

    driven.jacobian = jacobian
    return driven


def drive_attributes(drive) -> dict:
    """A drive as result attributes: ``drive`` (its kind), ``drive_<param>`` for each of its
    parameters, and its ``friction`` γ and ``noise`` ξ0²; empty for a free drive."""
    d = forcing.as_drive(drive)
    if d.is_free:
        return {}
    return {
        "drive": d.kind,
        **{f"drive_{k}": float(v) for k, v in d.params().items()},
        "friction": float(d.friction),
        "noise": float(d.noise),
    }


# ---------------------------------------------------------------------------------------------
# the steady state
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SteadyState:
    """The steady state of a driven gas in the Sonine approximation of ``order``.

    ``u``: T_st/T0; ``a``: (a2, …, a_order), also as attributes ``a2``, ``a3``, … (0 beyond
    the order); ``mu2``: μ2 there; ``cooling_rate``: ζ = (2/3)(8π)^{-1/2} u^{1/2} μ2
    [1/τ_c(0)], the collisions' du/dt being −ζu, which the drive's ξ0² − 2γu balances;
    ``collision_frequency``: collisions per particle per τ_c(0), u^{1/2} R(a)
    (:func:`granulargas.theory.moments.frequency_ratio`); ``epsilon_effective``: the constant ε
    whose Maxwellian cools at the law's Maxwellian rate at u,
    (1 − μ2(u, 0)/√(2π))^{1/2} (the law's ε itself for a constant law); ``drive``, ``law``,
    ``order``, ``variant`` ("linear" or "quadratic"); ``attrs``: the parameters, the
    relative residual of the energy balance, and provenance."""

    u: float
    a: tuple
    mu2: float
    cooling_rate: float
    collision_frequency: float
    epsilon_effective: float
    drive: object
    law: object
    order: int
    variant: str
    attrs: dict = field(default_factory=dict, compare=False)

    def __getattr__(self, name):
        if name.startswith("a") and name[1:].isdigit():
            k = int(name[1:])
            order = self.__dict__.get("order", 2)
            if 2 <= k <= order:
                return self.__dict__["a"][k - 2]
            if k > order:
                return 0.0
        raise AttributeError(name)

    @property
    def temperature(self) -> float:
        """T_st/T0, the same as ``u``."""
        return self.u

    def to_dict(self) -> dict:
        """The state as numbers and strings (the law's and the drive's dicts nested)."""
        out = {"u": self.u, "order": self.order, "variant": self.variant}
        out.update({f"a{k}": float(v) for k, v in enumerate(self.a, start=2)})
        out.update(
            {
                "mu2": self.mu2,
                "cooling_rate": self.cooling_rate,
                "collision_frequency": self.collision_frequency,
                "epsilon_effective": self.epsilon_effective,
                "law": self.law.to_dict(),
                "drive": self.drive.to_dict(),
            }
        )
        return out


def _as_law(law):
    """A law, or a number ε in (0, 1] as :class:`~granulargas.models.Constant`."""
    if isinstance(law, models.RestitutionLaw):
        return law
    if isinstance(law, numbers.Real) and not isinstance(law, bool):
        return models.Constant(checks.scalar("law", law, low=0.0, high=1.0, low_open=True))
    return models.check_law("law", law)


class _Balance:
    """The steady equations of one law, drive, order and variant (module docstring): the
    shape a(u) at fixed u and the energy balance's relative residual along ln u."""

    def __init__(self, law, drive, order: int, linear: bool, u_max: float):
        self.mom = law_moments.LawMoments(law, order, u_max=u_max)
        self.noise, self.friction = drive.noise, drive.friction
        self.order, self.linear = order, linear
        n, _ = hierarchy.moment_matrix(order)
        self.nk = n * np.arange(2, order + 1)[None, :]  # N K
        self._shapes: dict = {}

    def _g(self, eq, r, a):
        return eq.residual(a) - (r + 2.0 / 3.0 * eq.mu[0](a)) * (self.nk @ a)

    def _g_jacobian(self, eq, r, a):
        mu2 = eq.mu[0]
        return (
            eq.jacobian(a)
            - (r + 2.0 / 3.0 * mu2(a)) * self.nk
            - 2.0 / 3.0 * np.outer(self.nk @ a, mu2.gradient(a))
        )

    def shape(self, u: float) -> tuple:
        """(a(u), the equations at u): the a that solve the shape equations at fixed u."""
        got = self._shapes.get(u)
        if got is not None:
            return got
        eq = self.mom.equations(u)
        r = 2.0 * self.friction / (B0 * math.sqrt(u))
        zero = np.zeros(self.order - 1)
        g0 = self._g(eq, r, zero)
        a = zero if not np.any(g0) else np.linalg.solve(self._g_jacobian(eq, r, zero), -g0)
        if not self.linear and np.any(self._g(eq, r, a)):
            sol = optimize.root(
                lambda x: self._g(eq, r, x),
                a,
                jac=lambda x: self._g_jacobian(eq, r, x),
                method="hybr",
                tol=1e-15,
            )
            scale = max(max(abs(m(sol.x)) for m in eq.mu), 1e-300)
            if not sol.success and np.max(np.abs(self._g(eq, r, sol.x))) > 1e-12 * scale:
                raise RuntimeError(f"no quadratic steady state found at u = {u:.6g}: {sol.message}")
            a = sol.x
        self._shapes[u] = (a, eq)
        return a, eq

    def heating_ratio(self, x: float) -> float:
        """(2γu + ζu)/ξ0² at ln u = ``x``: 1 in the steady state."""
        u = math.exp(x)
        a, eq = self.shape(u)
        return (2.0 * self.friction * u + 2.0 / 3.0 * B0 * u**1.5 * eq.mu[0](a)) / self.noise


def _no_steady_state(drive, why: str) -> ValueError:
    return ValueError(
        f"drive: {drive.label()} (γ = {drive.friction:g}, ξ0² = {drive.noise:g}) has no steady "
        f"state here: {why}"
    )


def _bracket(balance: _Balance, drive, x0: float) -> tuple[float, float]:
    """(lo, hi) in ln u with the heating ratio below 1 at lo and above 1 at hi."""
    lo_end, hi_end = LOG_U_RANGE
    step = 0.5
    lo, hi = x0 - step, x0 + step
    try:
        while balance.heating_ratio(hi) <= 1.0:
            lo, hi, step = hi, hi + 2.0 * step, 2.0 * step
            if hi > hi_end:
                raise _no_steady_state(
                    drive,
                    "the collisions do not take out the energy the drive puts in at any "
                    f"T/T0 up to e^{hi_end:g} (a gas that does not cool, ε ≡ 1, heats without "
                    "bound under white noise)",
                )
        step = 0.5
        while balance.heating_ratio(lo) >= 1.0:
            hi, lo, step = lo, lo - 2.0 * step, 2.0 * step
            if lo < lo_end:
                raise _no_steady_state(drive, f"no balance at T/T0 down to e^{lo_end:g}")
    except (ValueError, FloatingPointError, OverflowError) as exc:
        if str(exc).startswith("drive:"):
            raise
        raise _no_steady_state(
            drive, f"the law cannot be evaluated on the way to the balance ({exc})"
        ) from exc
    return lo, hi


def steady_state(law, drive, order: int = 2, linear: bool = True) -> SteadyState:
    """The steady state of a gas of ``law`` under ``drive`` in the Sonine approximation of
    ``order`` (2 … 5), linear in the a_k (``linear=True``) or with their quadratic terms
    (module docstring).

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw, or a number ε in (0, 1] (a constant law)
    drive : granulargas.forcing.Drive
        With noise ξ0² > 0 (a white noise, a Langevin bath); a free drive is refused.
    order : int
        The Sonine order K: a = (a2, …, aK).
    linear : bool
        The variant.

    The energy balance is solved in ln u to a relative 1e-15 from a first guess (u = 1, moved
    by the ratio of heating to cooling there); ``ValueError`` where no balance exists in
    :data:`LOG_U_RANGE`, ``RuntimeError`` where the quadratic shape equations have no root
    continued from the linear one."""
    law = _as_law(law)
    if drive is None or not isinstance(drive, forcing.Drive):
        forcing.as_drive(drive)  # names the parameter for a non-drive
        raise ValueError(
            "drive: free cooling (drive=None) has no steady state; give a drive with noise "
            "ξ0² > 0 (granulargas.forcing.WhiteNoise, Langevin)"
        )
    if not drive.noise > 0.0:
        raise ValueError(
            f"drive: {drive.label()} has no noise (ξ0² = {drive.noise:g}), so no steady state: "
            "without noise the gas only cools; give a drive with ξ0² > 0 "
            "(granulargas.forcing.WhiteNoise, Langevin)"
        )
    order = checks.integer("order", order, low=2, high=moments.MAX_ORDER - 1)
    if not isinstance(linear, bool):
        raise ValueError(f"linear must be True or False, got {linear!r}")
    balance = _Balance(law, drive, order, linear, u_max=1.0)
    # a first guess: the cooling ∝ u^{3/2} at u = 1, the friction's balance ξ0²/(2γ)
    ratio = balance.heating_ratio(0.0)
    cool = ratio - 2.0 * drive.friction / drive.noise
    guesses = []
    if cool > 0.0:
        guesses.append(-2.0 / 3.0 * math.log(cool))
    if drive.friction > 0.0:
        guesses.append(math.log(drive.noise / (2.0 * drive.friction)))
    x0 = min(guesses) if guesses else 0.0
    x0 = min(max(x0, LOG_U_RANGE[0] + 1.0), LOG_U_RANGE[1] - 1.0)
    lo, hi = _bracket(balance, drive, x0)
    x = optimize.brentq(
        lambda y: balance.heating_ratio(y) - 1.0, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500
    )
    u = math.exp(x)
    a, eq = balance.shape(u)
    mu2 = float(eq.mu[0](a))
    if mu2 == 0.0 and drive.friction > 0.0:
        # collisions that do not cool (ε ≡ 1): the bath's own balance, exactly
        u = drive.noise / (2.0 * drive.friction)
        a, eq = balance.shape(u)
    zeta = 2.0 / 3.0 * B0 * math.sqrt(u) * mu2
    residual = (drive.noise - 2.0 * drive.friction * u - zeta * u) / drive.noise
    mu2_maxwell = float(eq.mu[0](np.zeros(order - 1)))
    eps_eff = math.sqrt(max(1.0 - mu2_maxwell / math.sqrt(2.0 * math.pi), 0.0))
    return SteadyState(
        u=u,
        a=tuple(float(v) for v in a),
        mu2=mu2,
        cooling_rate=zeta,
        collision_frequency=math.sqrt(u) * float(balance.mom.frequency_ratio(a)),
        epsilon_effective=law.constant_epsilon if law.constant_epsilon is not None else eps_eff,
        drive=drive,
        law=law,
        order=order,
        variant="linear" if linear else "quadratic",
        attrs={
            "order": order,
            "linear": linear,
            "energy_balance_residual": residual,
            "moment_table_error": balance.mom.error,
            **drive_attributes(drive),
            **io.provenance(),
        },
    )


def maxwellian_temperature(law, drive) -> float:
    """T_st/T0 of the energy balance with the distribution held Maxwellian (a = 0),
    ξ0² − 2γu = (2/3)(8π)^{-1/2} u^{3/2} μ2(u, 0): the cheap estimate (for constant ε and
    white noise the closed form u = [3ξ0²/(1 − ε²)]^{2/3})."""
    law = _as_law(law)
    d = forcing.as_drive(drive)
    if not d.noise > 0.0:
        raise ValueError(f"drive: {d.label()} has no noise (ξ0² = 0), so no steady state")
    mu2 = law_moments.maxwell_mu2(law)

    def ratio(x):
        u = math.exp(x)
        return (2.0 * d.friction * u + 2.0 / 3.0 * B0 * u**1.5 * mu2(u)) / d.noise - 1.0

    lo, hi = -1.0, 1.0
    while ratio(hi) <= 0.0:
        lo, hi = hi, 2.0 * hi
        if hi > LOG_U_RANGE[1]:
            raise _no_steady_state(d, "the collisions do not cool the gas")
    while ratio(lo) >= 0.0:
        hi, lo = lo, 2.0 * lo
        if lo < LOG_U_RANGE[0]:
            raise _no_steady_state(d, "no balance at low temperatures")
    return math.exp(optimize.brentq(ratio, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500))


__all__ = [
    "B0",
    "LOG_U_RANGE",
    "VARIANTS",
    "SteadyState",
    "drive_attributes",
    "log_temperature_rate",
    "maxwellian_temperature",
    "moment_rate",
    "shape_rates",
    "steady_state",
    "with_drive",
]
