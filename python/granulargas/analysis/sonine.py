"""Simulation against the Sonine expansion beyond a2: the tables and measurements
behind the report's section on it and ``docs/validation.md``.

* :func:`measure_scaling_state` — a2, a3, a4 of a constant-ε run in its scaling state
  (:class:`ScalingMeasurement`), and :func:`scaling_table` — those of each ε
  (:class:`ScalingMeasurement` or the runs of :func:`granulargas.analysis.dsmc.haff`) beside
  every Sonine approximation, with the verdict of
  :func:`granulargas.analysis.dsmc.sonine_check` for order 3 (:class:`ScalingComparison`).
* :func:`delta_prime`, :func:`late_minimum` and :func:`measured_minimum`
  (:class:`MeasuredMinimum`) — the δ′ scaling: the full equations depend on
  time only through δ′(t) = δ(2u)^{1/10} (dδ′/dt = −(1/15) B δ′ μ2 and ȧ = B N^{-1} F(a; δ′),
  so da/dδ′ does not contain δ), and runs of different δ, started at δ′_0 = 2^{1/10} δ with
  a = 0, fall onto one curve a_k(δ′) once the start is forgotten.
* :func:`distribution_ratio` — f̃(c)/φ(c) from the speed histograms, bin by bin against the
  Sonine series 1 + a2 S2 + a3 S3 + … averaged over the same bins
  (:class:`DistributionRatio`, which draws its panel).
* :func:`msd_asymptotics` — ⟨Δr²⟩ in the window τ0 ≪ t of eq. ``dRasym``: a per-member fit of
  the increase of ⟨Δr²⟩ to A Δ[(1 + x)^{1/6}] + B Δ[ln(1 + x)], x = t/τ0, against the
  amplitudes of the asymptotic form (36 τ0 and 6 τ0 δ K_D) (:class:`MsdAsymptotics`).

Layer 4 (analysis): imports the foundation, the theory and the engines' results (datasets).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy import integrate

from granulargas import checks
from granulargas.analysis.common import Measured, Runs, across_members, axes
from granulargas.theory import diffusion, kinetics, sonine

# ---------------------------------------------------------------------------------------------
# the scaling state
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScalingMeasurement:
    """a2, a3, a4 of a constant-ε run in its scaling state (:func:`measure_scaling_state`),
    each per member the mean over the snapshots with 𝒩 >= min_collisions, then the mean and
    standard error over the members."""

    key: ClassVar[str] = "epsilon"

    #: the constant restitution coefficient
    epsilon: float
    #: the DSMC result
    dataset: object = field(repr=False)
    #: the times (on ``t``) at which every member has 𝒩 >= min_collisions, boolean array
    keep: np.ndarray = field(repr=False)
    a2: Measured
    a3: Measured
    a4: Measured
    #: the theory's scaling states, keyed "2 linear" … "4 quadratic"
    #: (:class:`granulargas.theory.hierarchy.ScalingState`)
    sonine: dict


def measure_scaling_state(ds, epsilon, min_collisions, theories) -> ScalingMeasurement:
    """The scaling state of a constant-ε DSMC result ``ds`` (with members): a2, a3, a4 over
    𝒩 >= ``min_collisions``, beside ``kinetics.scaling_state(ε, order, linear)`` for each
    (order, linear) of ``theories``."""
    keep = ds["collisions_per_particle_member"].values >= min_collisions
    per = {
        name: across_members(
            [ds[f"{name}_member"].values[m][keep[m]].mean() for m in range(keep.shape[0])]
        )
        for name in ("a2", "a3", "a4")
    }
    return ScalingMeasurement(
        epsilon=epsilon,
        dataset=ds,
        keep=keep.all(axis=0),
        **per,
        sonine={
            f"{o} {'linear' if lin else 'quadratic'}": kinetics.scaling_state(epsilon, o, lin)
            for o, lin in theories
        },
    )


@dataclass(frozen=True)
class ScalingComparison:
    """One ε of :func:`scaling_table`: the measured coefficients beside the theory's."""

    key: ClassVar[str] = "epsilon"

    epsilon: float
    #: the measured a2, a3, a4 (mean and standard error over the members)
    a2: Measured
    a3: Measured
    a4: Measured
    #: the theory's (a2, a3, …) for each approximation, keyed "2 linear" … "4 quadratic"
    theory: dict
    #: :func:`granulargas.analysis.dsmc.sonine_check` of a2 and a3 against order 3
    #: (quadratic), keyed "a2", "a3"
    order3: dict

    @property
    def within(self) -> bool:
        """Both a2 and a3 within the order-3 allowance."""
        return all(c["within"] for c in self.order3.values())

    @property
    def truncation_bound(self) -> float:
        """The larger truncation part of the two order-3 allowances."""
        return max(c["truncation_bound"] for c in self.order3.values())


def scaling_table(runs, z: float) -> Runs[ScalingComparison]:
    """One :class:`ScalingComparison` per ε of ``runs`` (each with ``epsilon``, ``a2``,
    ``a3``, ``a4`` and the scaling states ``sonine``: a :class:`ScalingMeasurement` or a
    :class:`granulargas.analysis.dsmc.HaffRun`), keyed by ε; the order-3 checks at ``z``."""
    from granulargas.analysis import dsmc as dsmc_analysis

    out = []
    for r in runs:
        third = r.sonine["3 quadratic"]
        checks_ = {
            name: dsmc_analysis.sonine_check(
                getattr(r, name), third.a[k], third.sensitivity[k], r.a4, z
            )
            for k, name in enumerate(("a2", "a3"))
        }
        out.append(
            ScalingComparison(
                epsilon=r.epsilon,
                a2=r.a2,
                a3=r.a3,
                a4=r.a4,
                theory={key: s.a for key, s in r.sonine.items()},
                order3=checks_,
            )
        )
    return Runs("epsilon", out)


# ---------------------------------------------------------------------------------------------
# the δ′ scaling
# ---------------------------------------------------------------------------------------------


def delta_prime(u, delta) -> np.ndarray:
    """δ′ = δ (2u)^{1/10} (the project's definition: δ′ of the thermal velocity
    (2T/m)^{1/2}), float64 of the shape of ``u``."""
    u = checks.array("u", u, min_value=0.0)
    return checks.scalar("delta", delta, low=0.0) * (2.0 * u) ** 0.1


def late_minimum(t, a2, delta, u) -> dict | None:
    """The last minimum of a2(t) (:func:`granulargas.theory.kinetics.a2_features`) with the
    δ′ where it lies: {t, a2, delta_prime}; None without a minimum."""
    feats = kinetics.a2_features(t, a2)
    mins = [e for e in feats.extrema if e[2] == "min"]
    if not mins:
        return None
    t_min, a_min, _ = mins[-1]
    dp = delta_prime(np.interp(np.log(t_min), np.log(t), u), delta)
    return {"t": float(t_min), "a2": float(a_min), "delta_prime": float(dp)}


@dataclass(frozen=True)
class MeasuredMinimum:
    """The minimum of a DSMC a2(t) (:func:`measured_minimum`), with jackknife errors."""

    #: the lowest value of the smoothed ensemble mean
    a2: Measured
    #: δ′ = δ(2u)^{1/10} there
    delta_prime: Measured


def measured_minimum(ds, delta, width: int = 1) -> MeasuredMinimum:
    """The minimum of a DSMC a2(t): the lowest value of the ensemble mean, smoothed by a
    running mean over 2 ``width`` + 1 times, and the δ′ there (from the mean u), with
    jackknife standard errors over the members (the minimum of a noisy curve is biased low;
    of the mean curve much less than of each member's); the error of δ′ is at least half a
    step of the time grid."""
    a2 = ds["a2_member"].values[:, 1:]
    u = ds["u_member"].values[:, 1:]
    k = 2 * width + 1
    kernel = np.ones(k) / k

    def estimate(rows):
        smooth = np.convolve(a2[rows].mean(axis=0), kernel, mode="valid")
        i = int(np.argmin(smooth))
        return smooth[i], float(delta_prime(u[rows, i + width].mean(), delta))

    m = a2.shape[0]
    full = estimate(np.arange(m))
    jack = np.array([estimate(np.delete(np.arange(m), j)) for j in range(m)])
    err = np.sqrt((m - 1) / m * np.sum((jack - jack.mean(axis=0)) ** 2, axis=0))
    # the minimum lies on the time grid: δ′ is known to half a grid step at best
    dp = delta_prime(u.mean(axis=0), delta)
    i = int(np.argmin(np.abs(dp - full[1])))
    half_step = 0.5 * np.abs(dp[min(i + 1, dp.size - 1)] - dp[max(i - 1, 0)]) / 2.0
    err[1] = max(err[1], half_step)
    return MeasuredMinimum(
        a2=Measured(float(full[0]), float(err[0]), m),
        delta_prime=Measured(float(full[1]), float(err[1]), m),
    )


def at_delta_prime(ds, delta, value) -> Measured | None:
    """a2 of a DSMC result where δ′ = ``value``: per member by linear interpolation in ln δ′
    between the two snapshots around it (δ′ decreases with time), then mean and standard
    error over the members; None where the run does not reach it."""
    a2 = ds["a2_member"].values[:, 1:]
    dp = delta_prime(ds["u_member"].values[:, 1:], delta)
    per = []
    for m in range(a2.shape[0]):
        x = np.log(dp[m][::-1])
        if not x[0] <= math.log(value) <= x[-1]:
            return None
        per.append(float(np.interp(math.log(value), x, a2[m][::-1])))
    return across_members(per)


# ---------------------------------------------------------------------------------------------
# the velocity distribution
# ---------------------------------------------------------------------------------------------


def _shell_integral(edges, a) -> np.ndarray:
    """∫ over each bin of 4π c² φ(c) (1 + Σ_k a_k S_k(c²)) dc (``a`` = (a2, a3, …))."""
    out = np.empty(edges.size - 1)
    for i in range(out.size):

        def f(c):
            x = c * c
            series = 1.0 + sum(ak * sonine.sonine(k, x) for k, ak in enumerate(a, start=2))
            return 4.0 * math.pi * x * math.pi**-1.5 * math.exp(-x) * series

        out[i] = integrate.quad(f, edges[i], edges[i + 1], epsabs=0.0, epsrel=1e-12)[0]
    return out


@dataclass(frozen=True)
class DistributionRatio:
    """f̃(c)/φ(c) in merged speed bins (:func:`distribution_ratio`); c = v/v0, v0 the thermal
    velocity (2T/m)^{1/2}. Arrays of the bins: shape (bins,), ``edges`` (bins + 1,)."""

    #: bin centres and edges
    c: np.ndarray
    edges: np.ndarray
    #: the simulated ratio and its Poisson error, and the counts behind it
    ratio: np.ndarray
    error: np.ndarray
    counts: np.ndarray
    #: the measured (a2, a3, a4) and the Sonine series with them, averaged over each bin
    a_measured: tuple
    measured: np.ndarray
    #: the theory's (a2, a3, …) and its series (None when no theory was given)
    a_theory: tuple | None = None
    theory: np.ndarray | None = None

    def plot(self, ax=None, title=None):
        """The ratio with Poisson errors (horizontal bars: the bin widths), the series with the
        measured coefficients and, if there, with the theory's; log y. Returns the Axes."""
        ax = axes(ax)
        ax.errorbar(
            self.c, self.ratio, yerr=self.error, xerr=0.5 * np.diff(self.edges),
            fmt="ko", ms=3, label="DSMC ± Poisson error (bar: width of the bin)",
        )  # fmt: skip
        ax.plot(self.c, self.measured, "C0-", label="Sonine series, measured a2, a3, a4")
        if self.theory is not None:
            ax.plot(self.c, self.theory, "C1--", label="Sonine series, theory")
        ax.axhline(1.0, color="0.7", lw=0.5)
        ax.set_yscale("log")
        ax.set_xlabel("c = v/v0")
        ax.set_ylabel("f̃(c)/φ(c)")
        if title is not None:
            ax.set_title(title)
        ax.legend(fontsize=9)
        return ax


def distribution_ratio(ds, keep, min_counts: int = 25, theory=None) -> DistributionRatio:
    """f̃(c)/φ(c) over the times ``keep`` (a boolean mask or indices on ``t``) of a result
    with a speed histogram: the counts of all members and of those times, in bins merged from
    large c down until each holds ``min_counts``, divided by the counts a Maxwellian would
    give in the same bins; against the Sonine series with the coefficients measured over the
    same times (a2, a3, a4) and, if given, ``theory`` (a2, a3, …).

    The error of a ratio is Poisson's on the counts: particles in the tail renew within a
    collision time, so snapshots a collision time apart count as independent (the grids used
    are logarithmic, at least one collision per particle apart in the scaling state). Returns
    c (bin centres), edges, ratio, error, counts, and the series ``measured`` and ``theory``."""
    min_counts = checks.integer("min_counts", min_counts, low=1, high=10**9)
    hist = ds["histogram"].values[keep].sum(axis=0).astype(float)
    if hist.sum() < min_counts:
        raise ValueError(
            f"the histograms of the times kept hold {int(hist.sum())} particles, fewer than "
            f"min_counts = {min_counts}"
        )
    over = int(ds["histogram_overflow"].values[keep].sum())
    n_total = hist.sum() + over
    edges = np.asarray(ds["c_bounds"].values) if "c_bounds" in ds else None
    if edges is None or edges.ndim != 2:
        c_max = float(ds.attrs.get("c_max", 10.0))
        edges = np.linspace(0.0, c_max, hist.size + 1)
    else:
        edges = np.append(edges[:, 0], edges[-1, 1])
    # merge from the top: a bin closes once it holds min_counts
    merged_edges, merged_counts = [edges[-1]], []
    acc = 0.0
    for i in range(hist.size - 1, -1, -1):
        acc += hist[i]
        if acc >= min_counts:
            merged_counts.append(acc)
            merged_edges.append(edges[i])
            acc = 0.0
    if acc > 0 and merged_counts:
        merged_counts[-1] += acc
        merged_edges[-1] = edges[0]
    e = np.array(merged_edges[::-1])
    counts = np.array(merged_counts[::-1])
    maxwell = n_total * _shell_integral(e, ())
    ratio = counts / maxwell
    err = np.sqrt(counts) / maxwell
    measured = tuple(float(ds[name].values[keep].mean()) for name in ("a2", "a3", "a4"))
    extra = {}
    if theory is not None:
        extra = {
            "a_theory": tuple(float(x) for x in theory),
            "theory": _shell_integral(e, theory) * n_total / maxwell,
        }
    return DistributionRatio(
        c=0.5 * (e[1:] + e[:-1]),
        edges=e,
        ratio=ratio,
        error=err,
        counts=counts,
        a_measured=measured,
        measured=_shell_integral(e, measured) * n_total / maxwell,
        **extra,
    )


# ---------------------------------------------------------------------------------------------
# ⟨Δr²⟩ in the window of eq. dRasym
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MsdAsymptotics:
    """The amplitudes of ⟨Δr²⟩ in the window of eq. ``dRasym`` (:func:`msd_asymptotics`)."""

    #: the fitted A/(36 τ0) and B/(6 τ0 δ) (the asymptotic form: 1 and K_D), per member
    A_over_36tau0: Measured
    B_over_6tau0_delta: Measured
    #: K_D: ours, the paper's printed one, and ours with the cooling term of errata N4
    K_D: float
    K_D_paper: float
    K_D_cooling: float
    #: the fitted times (first, last), τ_c(0)
    window: tuple
    #: τ0 of eq. ``dRasym``, τ_c(0)
    tau0: float
    #: the same fit of a theory's ⟨Δr²⟩ on the same times (None: no theory given)
    theory_A: float | None = None
    theory_B: float | None = None


def msd_asymptotics(ds, delta, t_from=None, theory_msd=None) -> MsdAsymptotics:
    """The increase of ⟨Δr²⟩ (units D0 τ_c(0)) from the first time >= ``t_from`` (default
    5 τ0) to every later time, fitted per member by least squares to
    A Δ[(1 + x)^{1/6}] + B Δ[ln(1 + x)], x = t/τ0 (eq. ``dRasym``: the t^{1/6} term and the
    logarithmic correction; differences remove the ballistic offset). Returns the fitted
    A/(36 τ0) and B/(6 τ0 δ) (:class:`~granulargas.analysis.common.Measured`; the asymptotic form
    predicts 1 and K_D), the
    predictions for K_D (ours, the paper's printed one, and ours with the cooling term of
    errata N4), and the window used. With ``theory_msd`` (a theory's ⟨Δr²⟩ on ``ds.t``, e.g.
    :func:`granulargas.theory.chapman_enskog.msd_along`) the same fit of it on the same times
    (``theory_A``, ``theory_B``): the amplitudes a theory predicts for this finite window."""
    d = checks.scalar("delta", delta, low=0.0, low_open=True)
    tau = kinetics.tau0(d)
    t = ds.t.values
    t_from = 5.0 * tau if t_from is None else checks.scalar("t_from", t_from, low=0.0)
    idx = np.flatnonzero(t >= t_from)
    if idx.size < 4:
        raise ValueError(f"t_from = {t_from} leaves fewer than 4 times to fit")
    x = t[idx] / tau
    basis = np.column_stack(
        [(1.0 + x) ** (1.0 / 6.0) - (1.0 + x[0]) ** (1.0 / 6.0), np.log1p(x) - np.log1p(x[0])]
    )[1:]
    msd = ds["msd_member"].values[:, idx]
    y = (msd - msd[:, :1])[:, 1:]
    coef = np.linalg.lstsq(basis, y.T, rcond=None)[0]
    from granulargas.theory import constants

    extra = {}
    if theory_msd is not None:
        th = np.asarray(theory_msd, dtype=float)[idx]
        tc = np.linalg.lstsq(basis, th[1:] - th[0], rcond=None)[0]
        extra = {
            "theory_A": float(tc[0] / (36.0 * tau)),
            "theory_B": float(tc[1] / (6.0 * tau * d)),
        }
    return MsdAsymptotics(
        A_over_36tau0=across_members(coef[0] / (36.0 * tau)),
        B_over_6tau0_delta=across_members(coef[1] / (6.0 * tau * d)),
        K_D=diffusion.K_D,
        K_D_paper=constants.D_PREFACTOR_PAPER,
        K_D_cooling=diffusion.K_D + 4.0 * constants.Q0,
        window=(float(t[idx[0]]), float(t[idx[-1]])),
        tau0=tau,
        **extra,
    )


__all__ = [
    "DistributionRatio",
    "MeasuredMinimum",
    "MsdAsymptotics",
    "ScalingComparison",
    "ScalingMeasurement",
    "at_delta_prime",
    "delta_prime",
    "distribution_ratio",
    "late_minimum",
    "measure_scaling_state",
    "measured_minimum",
    "msd_asymptotics",
    "scaling_table",
]
