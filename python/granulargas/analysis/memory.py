"""Memory effects of a granular gas from the kinetic theory, for any restitution law and any
drive: the Mpemba effect and the Kovacs hump.

Units as in :mod:`granulargas.theory.kinetics`: m = 1, T0 = 1, u = T/T0, time in τ_c(0), the
mean collision time at T0. A drive (:mod:`granulargas.forcing`) is used only through its
protocol (friction γ [1/τ_c(0)], noise ξ0² [(T0/m)/τ_c(0)]); ``None`` is free cooling. The
curves are those of :func:`granulargas.theory.kinetics.solve` (Sonine order 2 by default), and
a steady state is :func:`granulargas.theory.driven.steady_state` of its quadratic variant,
the stationary point of the same equations.

The Mpemba effect (:func:`mpemba`, :func:`mpemba_region`)
----------------------------------------------------------
Two gases, A hotter than B, each with its own initial shape a2 (and a3), relax under the same
drive. Every sign change of u_A(t) − u_B(t) on the time grid is a crossing, refined by Brent's
method on the solver's u at any time (each trial integrates both gases from t = 0). Differences
below :data:`EQUAL_RTOL` of u are the solver's rounding and carry no sign. It is a Mpemba
crossing when, just after the first crossing, the gas that started farther from the end state
is the closer: in free cooling the initially hotter is then the colder; in a driven gas (both
relax to T_st; Lasanta, Vega Reyes, Prados & Santos, PRL 119, 148001 (2017)) the one farther
from T_st at t = 0 is then the closer to it — the hotter one if both start above T_st (the
"normal" effect), the colder one if both start below (the "inverse" effect, when heating).

The estimates (:class:`MpembaEstimate`). With the moment equations of order K written as
ẋ = R(x), x = (u, a2, …, aK) (:class:`Linearisation`),

    du/dt = ξ0² − 2γu − ζ(u, a) u,   ζ = (2/3)(8π)^{-1/2} u^{1/2} μ2(u, a),
    da_k/dt = (8π)^{-1/2} u^{1/2} [N⁻¹F(a; u)]_k − k (ξ0²/u) a_k,

and for a constant ε, μ2 = √(2π)(1 − ε²)(1 + 3a2/16 + 9a2²/1024), so ζ ∝ u^{1/2}(1 + 3a2/16)
and the cooling term ζu ∝ u^{3/2}(1 + 3a2/16): a larger a2 cools faster. Two routes:

* first order in t: D = u_A − u_B = Δu + D′(0) t + O(t²) with D′(0) = u̇_A(0) − u̇_B(0) from
  the initial states, so t₁ = Δu / (u̇_B(0) − u̇_A(0)) (inf where the hotter gas does not
  cool faster). At fixed Δa2 and Δu → 0, D′(0) → −(∂ζu/∂a2) Δa2 = −(1 − ε²)u^{3/2}Δa2/16
  (constant ε), so t₁ → 16Δu/((1 − ε²) u^{3/2} Δa2) and the crossing time is t₁(1 + O(t₁)).
* linear: x_A − x_B evolves by ẋ = J x with J = ∂R/∂x at a reference state (the steady state
  of a driven gas: exact to first order in both gases' distances from it; B's initial state
  for free cooling: frozen coefficients, good while the crossing is early), D(t) =
  [e^{Jt}(x_A − x_B)]_u. Its late-time sign is that of the slowest mode's amplitude
  c_s = Σ_j p_j Δx_j, so the linear theory has an odd number of crossings exactly where c_s
  and Δu have opposite signs: beyond the threshold Δa2* = −(p_u Δu + Σ_{k≥3} p_k Δa_k)/p_2
  (linear in Δu) — a large enough difference in a2 gives a crossing, and none without it.

The Kovacs hump (:func:`kovacs`)
--------------------------------
Prados & Trizac's protocol (PRL 112, 198001 (2014)): the gas starts in the steady state of
``drive_0``; at t = 0 the drive becomes ``drive_1`` until the time t_w at which u(t_w) equals
the steady u of ``drive_2`` (between the other two), found by Brent's method; then the drive is
``drive_2``. The gas has the temperature of the new steady state but not its shape,
a(t_w) ≠ a_st2, and u departs from u_st2 (the hump) before it returns. By the energy equation
just after the switch, du/dt = −[ζ(u_st2, a(t_w)) − ζ(u_st2, a_st2)] u_st2, so the hump has
the sign of a_st2 − a2(t_w) (at order 2): "normal" (u rises, as in molecular systems) where the
quench left a2 below its new steady value, "anomalous" (u first falls) where above. Linear
response (:class:`Linearisation` at the steady state of ``drive_2``): with x(0) = (0, a(t_w) −
a_st2), u − u_st2 = [e^{Jt} x(0)]_u; at order 2 this is
J_{u a} (a2(t_w) − a2_st2)(e^{λ₁t} − e^{λ₂t})/(λ₁ − λ₂), λ the eigenvalues of J: the height
is proportional to the mismatch a2(t_w) − a2_st2, with the sign of −J_{u a}(a2(t_w) − a2_st2)
(J_{u a} = −∂(ζu)/∂a2 < 0), to first order in it.

Layer 4 (analysis): imports the foundation, the mechanics and the theory.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize

from granulargas import checks, forcing, io, models
from granulargas.analysis.common import axes, fields_dict
from granulargas.theory import driven, kinetics, law_moments

#: The time grid of :func:`mpemba` and :func:`kovacs` when none is given: t = 0 and 50 points
#: a decade from 1e-3 to 1e4 τ_c(0).
DEFAULT_TIMES = np.concatenate([[0.0], np.logspace(-3.0, 4.0, 351)])
#: Differences of u smaller than this fraction of u are the solver's rounding (it runs at
#: rtol 1e-12): no sign, no crossing, no hump.
EQUAL_RTOL = 1e-9
#: The relative step of the finite-difference Jacobian of :class:`Linearisation`.
JACOBIAN_STEP = 1e-6
#: (8π)^{-1/2}: B = (8π)^{-1/2} u^{1/2} per τ_c(0).
B0 = driven.B0


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def _law(law) -> models.RestitutionLaw:
    if isinstance(law, (int, float)) and not isinstance(law, bool):
        return models.Constant(checks.scalar("law", law, low=0.0, high=1.0, low_open=True))
    return models.check_law("law", law)


def _state(name: str, value, order: int) -> tuple:
    """``value`` = (u, a2) or (u, a2, a3) checked: u > 0, |a_k| <= 1, a3 only at order >= 3."""
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(f"{name} must be a tuple (u, a2) or (u, a2, a3), got {value!r}") from None
    if len(items) not in (2, 3):
        raise ValueError(f"{name} must be a tuple (u, a2) or (u, a2, a3), got {value!r}")
    if len(items) == 3 and order < 3 and items[2] != 0.0:
        raise ValueError(f"{name}: a3 = {items[2]!r} needs order >= 3")
    u = checks.scalar(f"{name}[0] (u)", items[0], low=0.0, low_open=True)
    a = [checks.scalar(f"{name}[{k - 1}] (a{k})", v, low=-1.0, high=1.0)
         for k, v in enumerate(items[1:], start=2)]  # fmt: skip
    a += [0.0] * (order - 1 - len(a))
    return (u, *a[: order - 1])


def _times(t) -> np.ndarray:
    times = kinetics.time_grid(DEFAULT_TIMES if t is None else t)
    if times.size < 3:
        raise ValueError(f"t must have at least 3 times, got {times.size}")
    return times


def _solve(law, times, state, drive, order):
    return kinetics.solve(law, times, order=order, drive=drive, u0=state[0], a2_0=state[1],
                          a3_0=state[2] if order > 2 else 0.0)  # fmt: skip


def _u_at(law, t: float, state, drive, order) -> float:
    """u at the time ``t`` of the solution from ``state`` (an integration from t = 0)."""
    if t <= 0.0:
        return state[0]
    return float(_solve(law, np.array([0.0, t]), state, drive, order).u[-1])


def _steady(law, drive, order) -> driven.SteadyState | None:
    d = forcing.as_drive(drive)
    if not d.noise > 0.0:
        return None
    return kinetics.steady_state(law, d, order=order, linear=False)


def sign_changes(diff, scale, rtol: float = EQUAL_RTOL) -> list[tuple[int, int]]:
    """The brackets (i, j), i < j, of the sign changes of ``diff`` (1-D) between successive
    entries with |diff| > ``rtol`` · ``scale`` (the same shape; smaller ones carry no sign)."""
    d = np.asarray(diff, dtype=float)
    keep = np.flatnonzero(np.abs(d) > rtol * np.asarray(scale, dtype=float))
    return [(int(i), int(j)) for i, j in itertools.pairwise(keep)
            if np.sign(d[i]) != np.sign(d[j])]  # fmt: skip


# ---------------------------------------------------------------------------------------------
# the linearised equations
# ---------------------------------------------------------------------------------------------


class Linearisation:
    """The moment equations of ``order`` of a gas of ``law`` under ``drive`` as ẋ = R(x),
    x = (u, a2, …, aK) (module docstring), with μ_p from
    :class:`granulargas.theory.law_moments.LawMoments`, and their Jacobian.

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw
    drive : granulargas.forcing.Drive or None
    order : int
        The Sonine order K (2 … 5).
    u_max : float
        The highest u = T/T0 expected (the moment table's range)."""

    def __init__(self, law, drive, order: int = 2, u_max: float = 1.0):
        self.law = _law(law)
        self.drive = forcing.as_drive(drive)
        self.order = checks.integer("order", order, low=2, high=5)
        self.moments = law_moments.LawMoments(self.law, self.order, u_max=u_max)

    def rates(self, x) -> np.ndarray:
        """R(x) = (du/dt, da2/dt, …) [1/τ_c(0)] at x = (u, a2, …, aK); shape (K,)."""
        x = np.asarray(x, dtype=float)
        u, a = float(x[0]), x[1:]
        mu2, shape = self.moments.rates(u, a)
        b = B0 * math.sqrt(u)
        k = np.arange(2, self.order + 1)
        du = self.drive.heating(u) - 2.0 / 3.0 * b * u * mu2
        return np.concatenate([[du], b * shape - k * (self.drive.noise / u) * a])

    def jacobian(self, x) -> np.ndarray:
        """∂R/∂x at x by central differences (steps :data:`JACOBIAN_STEP` times u, and
        :data:`JACOBIAN_STEP` in each a_k); shape (K, K), in 1/τ_c(0) (per T0 in the u
        column)."""
        x = np.asarray(x, dtype=float)
        jac = np.empty((x.size, x.size))
        for j in range(x.size):
            h = JACOBIAN_STEP * (x[0] if j == 0 else 1.0)
            up, down = x.copy(), x.copy()
            up[j] += h
            down[j] -= h
            jac[:, j] = (self.rates(up) - self.rates(down)) / (2.0 * h)
        return jac


def linear_response(jac, x0, t) -> np.ndarray:
    """x(t) = e^{J t} x0 of the linear equations ẋ = J x: ``jac`` J (K, K) [1/τ_c(0)], ``x0``
    (K,), ``t`` times [τ_c(0)] (n,); float64, shape (n, K). By J's eigenvectors, or by
    ``scipy.linalg.expm`` at each time where they are ill-conditioned."""
    jac = np.asarray(jac, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    lam, vec = np.linalg.eig(jac)
    if np.linalg.cond(vec) > 1e8:
        return np.array([linalg.expm(jac * s) @ x0 for s in t])
    coef = np.linalg.solve(vec, x0.astype(complex))
    return ((np.exp(np.outer(t, lam)) * coef[None, :]) @ vec.T).real


def _linear_grid(jac) -> np.ndarray:
    rates = np.abs(np.linalg.eigvals(jac).real)
    rates = rates[rates > 0.0]
    if rates.size == 0:
        return np.logspace(-4.0, 4.0, 400)
    lo, hi = 1e-4 / rates.max(), min(60.0 / rates.min(), 1e12)
    return np.logspace(math.log10(lo), math.log10(max(hi, 10.0 * lo)), 400)


def _first_root(f, grid, values=None) -> float:
    """The first sign change of f on ``grid`` (``values``: f there, if known) refined by
    Brent's method (nan where none)."""
    values = np.array([f(s) for s in grid]) if values is None else np.asarray(values)
    scale = np.max(np.abs(values)) if values.size else 0.0
    for i, j in sign_changes(values, np.full(values.shape, scale), 1e-12):
        return float(optimize.brentq(f, grid[i], grid[j], xtol=1e-14, rtol=1e-12))
    return math.nan


def _extremum(f, grid, values=None) -> tuple[float, float]:
    """(t, f(t)) at the largest |f| on ``grid`` (``values``: f there, if known), refined
    between its neighbours."""
    values = np.array([f(s) for s in grid]) if values is None else np.asarray(values)
    i = int(np.argmax(np.abs(values)))
    if values[i] == 0.0 or i in (0, len(grid) - 1):
        return float(grid[i]), float(values[i])
    sign = math.copysign(1.0, values[i])
    res = optimize.minimize_scalar(
        lambda s: -sign * f(s), bounds=(grid[i - 1], grid[i + 1]), method="bounded",
        options={"xatol": 1e-10 * grid[i]},
    )  # fmt: skip
    if -res.fun > abs(values[i]):
        return float(res.x), float(f(res.x))
    return float(grid[i]), float(values[i])


# ---------------------------------------------------------------------------------------------
# the Mpemba effect
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MpembaEstimate:
    """The first-order estimates of a Mpemba crossing (module docstring)."""

    #: t₁ = Δu/(u̇_B(0) − u̇_A(0)) [τ_c(0)]: the crossing to first order in t (inf where the
    #: hotter gas does not cool faster at t = 0)
    t_first_order: float
    #: the first zero of [e^{Jt}(x_A − x_B)]_u [τ_c(0)] (nan where none)
    t_linear: float
    #: Δa2* = a2_A − a2_B at which the slowest mode's amplitude vanishes, at the given Δu and
    #: Δa_k (k >= 3) (nan for complex eigenvalues)
    delta_a2_threshold: float
    #: +1: the linear theory crosses (an odd number of times) for Δa2 above the threshold;
    #: −1: below it; 0: undetermined
    threshold_side: int
    #: the state J is taken at: "steady state" (a driven gas) or "cold state" (free cooling)
    reference: str
    #: the real parts of J's eigenvalues [1/τ_c(0)], slowest first
    eigenvalues: tuple

    def to_dict(self) -> dict:
        """The estimate as numbers and strings."""
        return fields_dict(self)


def mpemba_estimate(law, drive, hot, cold, *, order: int = 2,
                    linearisation: Linearisation | None = None) -> MpembaEstimate:  # fmt: skip
    """The estimates of the crossing of ``hot`` = (u, a2[, a3]) and ``cold`` under ``drive``
    (:class:`MpembaEstimate`, module docstring); ``linearisation`` reuses one
    :class:`Linearisation` of the same law, drive and order."""
    law = _law(law)
    d = forcing.as_drive(drive)
    order = checks.integer("order", order, low=2, high=5)
    xa, xb = np.array(_state("hot", hot, order)), np.array(_state("cold", cold, order))
    lin = linearisation or Linearisation(law, d, order, u_max=max(xa[0], xb[0]))
    delta = xa - xb
    slope = lin.rates(xa)[0] - lin.rates(xb)[0]
    t1 = delta[0] / -slope if slope < 0.0 else math.inf
    steady = _steady(law, d, order)
    if steady is None:
        ref, reference = xb, "cold state"
    else:
        ref, reference = np.array([steady.u, *steady.a]), "steady state"
    jac = lin.jacobian(ref)

    def gap(s):
        return float(linear_response(jac, delta, s)[0, 0])

    grid = _linear_grid(jac)
    t_lin = _first_root(gap, grid, linear_response(jac, delta, grid)[:, 0])
    lam, vec = np.linalg.eig(jac)
    order_ = np.argsort(np.abs(lam.real))
    threshold, side = math.nan, 0
    if np.all(np.abs(lam.imag) <= 1e-12 * np.abs(lam.real).max()):
        s = order_[0]
        p = (vec[0, s] * np.linalg.inv(vec)[s, :]).real
        if p[1] != 0.0:
            rest = p[0] * delta[0] + float(p[2:] @ delta[2:])
            threshold = -rest / p[1]
            side = int(np.sign(-p[1] * np.sign(delta[0])))
    return MpembaEstimate(
        t_first_order=float(t1),
        t_linear=t_lin,
        delta_a2_threshold=float(threshold),
        threshold_side=side,
        reference=reference,
        eigenvalues=tuple(float(v) for v in lam.real[order_]),
    )


@dataclass(frozen=True, eq=False)
class MpembaResult:
    """Two gases relaxing under one drive, A (``hot``) and B (``cold``), from the theory.

    Arrays are float64 of shape (n,) on the times ``t`` [τ_c(0)]; u = T/T0."""

    #: the restitution law
    law: object
    #: the drive (:class:`granulargas.forcing.Free` for free cooling)
    drive: object
    #: the Sonine order of the equations
    order: int
    #: the initial states (u, a2, …, aK) of A and B
    hot: tuple
    cold: tuple
    #: the times [τ_c(0)] and the curves u_A, u_B, a2_A, a2_B
    t: np.ndarray = field(repr=False)
    u_hot: np.ndarray = field(repr=False)
    u_cold: np.ndarray = field(repr=False)
    a2_hot: np.ndarray = field(repr=False)
    a2_cold: np.ndarray = field(repr=False)
    #: T_st/T0 of the drive (nan for free cooling)
    u_steady: float
    #: every sign change of u_A − u_B on the grid as (t [τ_c(0)], u [T0]), refined
    crossings: tuple
    #: whether the first crossing is a Mpemba crossing (module docstring)
    mpemba: bool
    #: "normal" (the hotter gas started farther from the end state), "inverse" (the colder
    #: did; a driven gas heating) or "" (no crossing)
    kind: str
    #: the first-order estimates
    estimate: MpembaEstimate
    #: the two kinetic solutions (:class:`granulargas.theory.kinetics.KineticSolution`)
    solutions: tuple = field(repr=False, default=())
    #: parameters and provenance
    attrs: dict = field(default_factory=dict, repr=False)

    @property
    def crossing_time(self) -> float:
        """The first crossing's time [τ_c(0)], nan where none."""
        return self.crossings[0][0] if self.crossings else math.nan

    @property
    def crossing_u(self) -> float:
        """u = T/T0 at the first crossing, nan where none."""
        return self.crossings[0][1] if self.crossings else math.nan

    def to_dict(self, curves: bool = False) -> dict:
        """The result as numbers and strings (law and drive as their dicts); the curves as
        lists too with ``curves=True``."""
        leave = ("solutions",) if curves else ("solutions", "t", "u_hot", "u_cold", "a2_hot",
                                               "a2_cold")  # fmt: skip
        out = fields_dict(self, leave_out=leave)
        for name in ("t", "u_hot", "u_cold", "a2_hot", "a2_cold"):
            if name in out:
                out[name] = np.asarray(out[name]).tolist()
        out["crossings"] = [list(c) for c in self.crossings]
        out["attrs"] = {k: v for k, v in self.attrs.items() if not isinstance(v, np.ndarray)}
        return out

    def plot(self, ax=None):
        """u_A(t) and u_B(t) (log time axis), the crossings marked, T_st dotted. Returns the
        Axes."""
        ax = axes(ax)
        t = self.t[1:]
        ax.plot(t, self.u_hot[1:], "-", label=f"A: u0 = {self.hot[0]:g}, a2 = {self.hot[1]:g}")
        ax.plot(t, self.u_cold[1:], "--",
                label=f"B: u0 = {self.cold[0]:g}, a2 = {self.cold[1]:g}")  # fmt: skip
        for tc, uc in self.crossings:
            ax.plot([tc], [uc], "ko", ms=4)
        if not math.isnan(self.u_steady):
            ax.axhline(self.u_steady, ls=":", color="0.4", label="T_st/T0")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("u = T/T0")
        ax.set_title(f"Mpemba: {self.law!r}, {self.drive.label()}", fontsize=8)
        ax.legend(fontsize=7)
        return ax


def _refine(law, drive, order, xa, xb, lo, hi) -> tuple[float, float]:
    """(t, u) of the crossing of the two solutions in [lo, hi], by Brent's method."""

    def gap(s):
        return _u_at(law, s, xa, drive, order) - _u_at(law, s, xb, drive, order)

    tc = float(optimize.brentq(gap, lo, hi, xtol=1e-12 * hi, rtol=1e-10))
    return tc, 0.5 * (_u_at(law, tc, xa, drive, order) + _u_at(law, tc, xb, drive, order))


def _decide(u_a, u_b, u_st, brackets) -> tuple[bool, str]:
    """(mpemba, kind) at the first grid time after the first crossing (module docstring)."""
    if not brackets:
        return False, ""
    j = brackets[0][1]
    if math.isnan(u_st):
        return bool(u_a[j] < u_b[j]), "normal"
    far_hot = abs(u_a[0] - u_st) >= abs(u_b[0] - u_st)
    closer_hot = abs(u_a[j] - u_st) < abs(u_b[j] - u_st)
    return (closer_hot if far_hot else not closer_hot), ("normal" if far_hot else "inverse")


def mpemba(law, drive, hot, cold, t=None, *, order: int = 2,
           linearisation: Linearisation | None = None) -> MpembaResult:  # fmt: skip
    """The Mpemba crossings of two gases from the kinetic theory (module docstring).

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw, or a number ε in (0, 1]
    drive : granulargas.forcing.Drive or None
        The drive both gases relax under (None: free cooling).
    hot, cold : tuple
        (u, a2) or (u, a2, a3) at t = 0 of A and B, u = T/T0 > 0, u_A > u_B.
    t : array_like, optional
        The time grid [τ_c(0)] on which crossings are looked for (:data:`DEFAULT_TIMES`);
        two crossings between neighbouring times are not seen.
    order : int
        The Sonine order of the equations (2 … 5).
    linearisation : Linearisation, optional
        One of the same law, drive and order, to reuse (:func:`mpemba_region`)."""
    law = _law(law)
    d = forcing.as_drive(drive)
    order = checks.integer("order", order, low=2, high=5)
    xa, xb = _state("hot", hot, order), _state("cold", cold, order)
    if not xa[0] > xb[0]:
        raise ValueError(f"hot must be the hotter gas: hot u = {xa[0]:g} <= cold u = {xb[0]:g}")
    times = _times(t)
    sa, sb = _solve(law, times, xa, d, order), _solve(law, times, xb, d, order)
    brackets = sign_changes(sa.u - sb.u, np.maximum(sa.u, sb.u))
    found = tuple(_refine(law, d, order, xa, xb, times[i], times[j]) for i, j in brackets)
    steady = _steady(law, d, order)
    u_st = math.nan if steady is None else steady.u
    is_mpemba, kind = _decide(sa.u, sb.u, u_st, brackets)
    return MpembaResult(
        law=law, drive=d, order=order, hot=xa, cold=xb, t=times, u_hot=sa.u, u_cold=sb.u,
        a2_hot=sa.a2, a2_cold=sb.a2, u_steady=u_st, crossings=found, mpemba=is_mpemba,
        kind=kind,
        estimate=mpemba_estimate(law, d, xa, xb, order=order, linearisation=linearisation),
        solutions=(sa, sb),
        attrs={"order": order, **kinetics.law_attributes(law), **driven.drive_attributes(d),
               **io.provenance()},
    )  # fmt: skip


def mpemba_region(law, drive, u_cold, delta_u, delta_a2, *, a2_cold: float = 0.0, t=None,
                  order: int = 2):  # fmt: skip
    """The region of (Δu, Δa2) where the Mpemba crossing happens: A = (u_cold + Δu,
    a2_cold + Δa2) against B = (u_cold, a2_cold) for every pair of ``delta_u`` (> 0, T0) and
    ``delta_a2`` (1-D arrays), by :func:`mpemba`.

    Returns an ``xarray.Dataset`` on (delta_u, delta_a2): ``crossing_time`` [τ_c(0)] (the first
    crossing, NaN where none), ``crossing_u`` [T0], ``crossings`` (how many), ``mpemba`` (1
    where the first crossing is a Mpemba crossing), ``t_first_order`` and ``t_linear``
    [τ_c(0)] (:class:`MpembaEstimate`); on delta_u, ``delta_a2_threshold`` (the linear
    theory's threshold) and ``threshold_side``. The attributes hold the law, the drive,
    u_cold, a2_cold, the order and provenance."""
    import xarray as xr

    law = _law(law)
    d = forcing.as_drive(drive)
    order = checks.integer("order", order, low=2, high=5)
    u_b = checks.scalar("u_cold", u_cold, low=0.0, low_open=True)
    a2_b = checks.scalar("a2_cold", a2_cold, low=-1.0, high=1.0)
    du = checks.array("delta_u", delta_u, ndim=1, min_value=0.0)
    da = checks.array("delta_a2", delta_a2, ndim=1, min_value=None)
    if np.any(du <= 0.0):
        raise ValueError("delta_u must be > 0 (A is the hotter gas)")
    if np.any(np.abs(a2_b + da) > 1.0):
        raise ValueError("delta_a2: a2_cold + delta_a2 must lie in [-1, 1]")
    lin = Linearisation(law, d, order, u_max=u_b + float(du.max()))
    shape = (du.size, da.size)
    out = {k: np.full(shape, np.nan) for k in ("crossing_time", "crossing_u", "t_first_order",
                                               "t_linear")}  # fmt: skip
    count, flag = np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=np.int8)
    threshold, side = np.full(du.size, np.nan), np.zeros(du.size, dtype=np.int64)
    for i, dui in enumerate(du):
        for j, daj in enumerate(da):
            r = mpemba(law, d, (u_b + dui, a2_b + daj), (u_b, a2_b), t, order=order,
                       linearisation=lin)  # fmt: skip
            out["crossing_time"][i, j], out["crossing_u"][i, j] = r.crossing_time, r.crossing_u
            out["t_first_order"][i, j] = r.estimate.t_first_order
            out["t_linear"][i, j] = r.estimate.t_linear
            count[i, j], flag[i, j] = len(r.crossings), int(r.mpemba)
            threshold[i], side[i] = r.estimate.delta_a2_threshold, r.estimate.threshold_side
    dims = ("delta_u", "delta_a2")
    tau = {"units": "tau_c(0)"}
    data = {
        "crossing_time": (dims, out["crossing_time"],
                          {**tau, "long_name": "first crossing time of u_A and u_B"}),
        "crossing_u": (dims, out["crossing_u"], {"units": "T0", "long_name": "u at it"}),
        "crossings": (dims, count, {"units": "1", "long_name": "number of crossings"}),
        "mpemba": (dims, flag, {"units": "1", "long_name": "1 where a Mpemba crossing"}),
        "t_first_order": (dims, out["t_first_order"],
                          {**tau, "long_name": "first-order crossing time"}),
        "t_linear": (dims, out["t_linear"],
                     {**tau, "long_name": "crossing time of the linearised equations"}),
        "delta_a2_threshold": ("delta_u", threshold,
                               {"units": "1", "long_name": "linear threshold of delta a2"}),
        "threshold_side": ("delta_u", side, {"units": "1"}),
    }  # fmt: skip
    coords = {
        "delta_u": ("delta_u", du, {"units": "T0", "long_name": "u_A(0) - u_B(0)"}),
        "delta_a2": ("delta_a2", da, {"units": "1", "long_name": "a2_A(0) - a2_B(0)"}),
    }
    attrs = {"title": "granulargas: Mpemba region from the kinetic theory", "u_cold": u_b,
             "a2_cold": a2_b, "order": order, **kinetics.law_attributes(law),
             **driven.drive_attributes(d), **io.provenance()}  # fmt: skip
    return xr.Dataset(data, coords=coords, attrs=attrs)


# ---------------------------------------------------------------------------------------------
# the Kovacs hump
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class KovacsResult:
    """The Kovacs protocol from the theory (module docstring). Arrays are float64 of shape
    (n,) on the times ``t`` after the switch to ``drive_2`` [τ_c(0)]; u = T/T0."""

    #: the restitution law and the three drives (:class:`granulargas.forcing.Drive`)
    law: object
    drive_0: object
    drive_1: object
    drive_2: object
    #: the Sonine order of the equations
    order: int
    #: the steady states of drive_0 and drive_2 (:class:`granulargas.theory.driven.SteadyState`)
    steady_0: object = field(repr=False)
    steady_2: object = field(repr=False)
    #: T_st/T0 of drive_1 (0 where it has no noise)
    u_steady_1: float
    #: t_w [τ_c(0)]: the time spent at drive_1, where u(t_w) = u_st2
    t_wait: float
    #: (a2, …, aK) at t_w, and a2(t_w) − a2_st2
    a_wait: tuple
    a2_mismatch: float
    #: times after the switch [τ_c(0)], u(t), a2(t) at drive_2
    t: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    a2: np.ndarray = field(repr=False)
    #: the hump: u − u_st2 [T0] where |u − u_st2| is largest (signed: > 0 normal), and its
    #: time after the switch [τ_c(0)]
    height: float
    time: float
    #: "normal" (u rises above u_st2), "anomalous" (falls below) or "none" (within rounding)
    kind: str
    #: the linear-response estimate of the height [T0] and of its time [τ_c(0)]
    linear_height: float
    linear_time: float
    #: stage 1: times [τ_c(0)] up to t_w and u there (for the figure)
    t_stage1: np.ndarray = field(repr=False)
    u_stage1: np.ndarray = field(repr=False)
    #: parameters and provenance
    attrs: dict = field(default_factory=dict, repr=False)

    @property
    def relative_height(self) -> float:
        """The hump's height over u_st2."""
        return self.height / self.steady_2.u

    def to_dict(self, curves: bool = False) -> dict:
        """The result as numbers and strings (law, drives and steady states as their
        dicts); the curves as lists too with ``curves=True``."""
        arrays = ("t", "u", "a2", "t_stage1", "u_stage1")
        out = fields_dict(self, leave_out=() if curves else arrays)
        for name in arrays:
            if name in out:
                out[name] = np.asarray(out[name]).tolist()
        out["attrs"] = {k: v for k, v in self.attrs.items() if not isinstance(v, np.ndarray)}
        return out

    def plot(self, ax=None):
        """(u − u_st2)/u_st2 against the time after the switch (log axis), with the
        linear-response estimate dashed. Returns the Axes."""
        ax = axes(ax)
        u2 = self.steady_2.u
        t = self.t[1:]
        ax.plot(t, (self.u[1:] - u2) / u2, "-", label="kinetic theory")
        jac = Linearisation(self.law, self.drive_2, self.order, u2).jacobian(
            np.array([u2, *self.steady_2.a])
        )
        x0 = np.array([0.0, *(np.array(self.a_wait) - np.array(self.steady_2.a))])
        ax.plot(t, linear_response(jac, x0, t)[:, 0] / u2, "--", label="linear response")
        ax.plot([self.time], [self.relative_height], "ko", ms=4)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel("t − t_w / τ_c(0)")
        ax.set_ylabel("(T − T_st2)/T_st2")
        ax.set_title(f"Kovacs: {self.law!r}", fontsize=8)
        ax.legend(fontsize=7)
        return ax


def _stage1(law, drive, x0, u2, order):
    """(t_w, the grid up to t_w, u on it): the first time u of the solution from ``x0`` under
    ``drive`` equals ``u2``, on grids to ever later times, refined by Brent's method."""
    for top in range(2, 32, 2):
        times = np.concatenate([[0.0], np.logspace(-4.0, float(top), 20 * (top + 4) + 1)])
        times = times[times <= kinetics.T_MAX]
        sol = _solve(law, times, x0, drive, order)
        after = np.flatnonzero((sol.u - u2) * (x0[0] - u2) <= 0.0)
        if after.size:
            j = int(after[0])
            tw = float(optimize.brentq(lambda s: _u_at(law, s, x0, drive, order) - u2,
                                       times[j - 1], times[j], xtol=1e-14 * times[j],
                                       rtol=1e-15))  # fmt: skip
            return tw, times[:j], sol.u[:j]
    raise ValueError(f"drive_1: {drive.label()} does not bring u from {x0[0]:g} to {u2:g} by "
                     f"t = {kinetics.T_MAX:g}")  # fmt: skip


def kovacs(law, drive_0, drive_1, drive_2, t=None, *, order: int = 2) -> KovacsResult:
    """The Kovacs hump from the kinetic theory (Prados & Trizac's protocol, module docstring).

    Parameters
    ----------
    law : granulargas.models.RestitutionLaw, or a number ε in (0, 1]
    drive_0 : granulargas.forcing.Drive
        The drive whose steady state the gas starts in (noise ξ0² > 0).
    drive_1 : granulargas.forcing.Drive or None
        The drive from t = 0 to t_w (None: free cooling, a quench to T = 0).
    drive_2 : granulargas.forcing.Drive
        The drive from t_w on; its T_st must lie between those of drive_0 and drive_1.
    t : array_like, optional
        Times after the switch [τ_c(0)] (:data:`DEFAULT_TIMES`).
    order : int
        The Sonine order (2 … 5)."""
    law = _law(law)
    d0, d1, d2 = (forcing.as_drive(d) for d in (drive_0, drive_1, drive_2))
    order = checks.integer("order", order, low=2, high=5)
    for name, d in (("drive_0", d0), ("drive_2", d2)):
        if not d.noise > 0.0:
            raise ValueError(f"{name}: {d.label()} has no steady state (no noise)")
    s0, s2 = _steady(law, d0, order), _steady(law, d2, order)
    s1 = _steady(law, d1, order)
    u1 = 0.0 if s1 is None else s1.u
    if not (min(s0.u, u1) < s2.u < max(s0.u, u1)):
        raise ValueError(
            f"drive_2: its T_st/T0 = {s2.u:.6g} must lie between those of drive_0 "
            f"({s0.u:.6g}) and drive_1 ({u1:.6g})"
        )
    x0 = (s0.u, *s0.a)
    tw, t1, u_1 = _stage1(law, d1, x0, s2.u, order)
    at_w = _solve(law, np.array([0.0, tw]), x0, d1, order)
    a_w = tuple(float(at_w.coefficient(k)[-1]) for k in range(2, order + 1))
    times = _times(t)
    xw = (s2.u, *a_w)
    sol = _solve(law, times, xw, d2, order)
    tol = EQUAL_RTOL * s2.u
    t_h, h = _extremum(lambda s: _u_at(law, s, xw, d2, order) - s2.u, times, sol.u - s2.u)
    kind = "none" if abs(h) <= tol else ("normal" if h > 0.0 else "anomalous")
    lin = Linearisation(law, d2, order, u_max=s2.u)
    jac = lin.jacobian(np.array([s2.u, *s2.a]))
    x_lin = np.array([0.0, *(np.array(a_w) - np.array(s2.a))])
    grid = _linear_grid(jac)
    t_l, h_l = _extremum(lambda s: float(linear_response(jac, x_lin, s)[0, 0]), grid,
                         linear_response(jac, x_lin, grid)[:, 0])  # fmt: skip
    return KovacsResult(
        law=law, drive_0=d0, drive_1=d1, drive_2=d2, order=order, steady_0=s0, steady_2=s2,
        u_steady_1=u1, t_wait=tw, a_wait=a_w, a2_mismatch=a_w[0] - s2.a2, t=times, u=sol.u,
        a2=sol.a2, height=h, time=t_h, kind=kind,
        linear_height=h_l, linear_time=t_l, t_stage1=np.append(t1, tw),
        u_stage1=np.append(u_1, s2.u),
        attrs={"order": order, **kinetics.law_attributes(law),
               **{f"{k}_0": v for k, v in driven.drive_attributes(d0).items()},
               **{f"{k}_1": v for k, v in driven.drive_attributes(d1).items()},
               **{f"{k}_2": v for k, v in driven.drive_attributes(d2).items()},
               **io.provenance()},
    )  # fmt: skip


__all__ = [
    "DEFAULT_TIMES",
    "EQUAL_RTOL",
    "KovacsResult",
    "Linearisation",
    "MpembaEstimate",
    "MpembaResult",
    "kovacs",
    "linear_response",
    "mpemba",
    "mpemba_estimate",
    "mpemba_region",
    "sign_changes",
]
