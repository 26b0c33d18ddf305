"""DSMC against the kinetic theory: the validation runs behind ``docs/validation.md``.

Every measured number comes with its standard error, estimated from independent ensemble
members (never from correlated snapshots of one run; :mod:`granulargas.analysis.common`).
``granulargas validate dsmc`` runs it all and writes figures, ``dsmc.json`` and ``dsmc.md``
(the tables of ``docs/validation.md``; :mod:`granulargas.report.validation_doc`).

* :func:`haff` — constant ε: u(t) against the kinetic theory's constant-ε solution
  (Haff's law with the a2 correction), and a2 of the scaling state against the first-Sonine
  value of van Noije & Ernst (:func:`granulargas.theory.moments.haff_a2`); one
  :class:`HaffRun` per ε.
* :func:`viscoelastic` — u(t), a2(t), a3(t) against ``kinetics.solve(model="paper")`` and
  ``model="full"`` (orders 2 and 3); the first extremum of a2 and its sign; one
  :class:`ViscoelasticRun` per δ.
* :func:`self_diffusion_elastic` — D, τ_v and the ballistic start of the elastic gas
  (:class:`ElasticDiffusion`).
* :func:`sonine_check` — a measured Sonine coefficient against the prediction of an order,
  within the statistical error plus the bound of what the order neglects, from the next
  coefficient as the simulation measures it.

A set of runs is a :class:`~granulargas.analysis.common.Runs`, looked up by the parameter it
was made with (``runs.at(delta=0.1)``). Each run draws its panels (``plot_u``, ``plot_a2``, …:
one Axes each, returned); the report composes them into figures
(:mod:`granulargas.report.dsmc`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from granulargas import checks, models
from granulargas.analysis.common import (
    Measured,
    Runs,
    across_members,
    axes,
    fields_dict,
    haff_time,
    jsonable,
)
from granulargas.engines import dsmc
from granulargas.theory import chapman_enskog, diffusion, kinetics, moments


def _scaling(ds, name: str, min_collisions: float) -> Measured:
    n = ds["collisions_per_particle_member"].values
    x = ds[f"{name}_member"].values
    per = [x[m][n[m] >= min_collisions].mean() for m in range(x.shape[0])]
    return across_members(per)


def scaling_a2(ds, min_collisions: float) -> Measured:
    """a2 in the scaling state: per member the mean over snapshots with 𝒩 >= ``min_collisions``,
    then mean and standard error over the members."""
    return _scaling(ds, "a2", min_collisions)


#: The Sonine approximations the constant-ε runs are compared with: (order, linear).
SCALING_THEORIES = ((2, True), (2, False), (3, True), (3, False), (4, True), (4, False))


def sonine_check(measured: Measured, predicted: float, sensitivity: float, a_next: Measured, z):
    """A measured coefficient against a prediction of order K: the allowance is
    z σ + |S| (|a_{K+1}| + z σ_{K+1}), the statistical error plus the first-order shift
    S a_{K+1} of what the order neglects
    (:attr:`~granulargas.theory.hierarchy.ScalingState.sensitivity`), with the next coefficient
    as measured, its error included. Returns a dict: difference, allowance, its
    truncation part, the difference in standard errors, and ``within``."""
    bound = abs(sensitivity) * (abs(a_next.value) + z * a_next.stderr)
    diff = measured.value - predicted
    allowance = z * measured.stderr + bound
    return {
        "difference": float(diff),
        "allowance": float(allowance),
        "truncation_bound": float(bound),
        "z": float(diff / measured.stderr) if measured.stderr > 0 else math.inf,
        "within": bool(abs(diff) <= allowance),
    }


def series_check(ds, solution, sensitivity, z, name: str, first: int = 1) -> dict:
    """:func:`sonine_check` at every time from index ``first`` on: a coefficient ``name``
    ("a2" or "a3") of a DSMC result ``ds`` against an order-3 ``solution`` with its
    ``sensitivity`` (:func:`granulargas.theory.kinetics.truncation_sensitivity`) and the
    measured a4. Returns arrays (difference, allowance, truncation_bound) and ``within``
    (all times)."""
    checks.choice("name", name, ("a2", "a3"))
    k = {"a2": 0, "a3": 1}[name]
    sl = slice(first, None)
    diff = ds[name].values[sl] - solution.coefficient(k + 2)[sl]
    bound = np.abs(sensitivity[sl, k]) * (np.abs(ds.a4.values[sl]) + z * ds.a4_stderr.values[sl])
    allowance = z * ds[f"{name}_stderr"].values[sl] + bound
    return {
        "difference": diff,
        "allowance": allowance,
        "truncation_bound": bound,
        "within": bool(np.all(np.abs(diff) <= allowance)),
    }


def _msd_against_chapman_enskog(ds, solution, late, n_grid: int = 1001):
    """The increase of the simulated ⟨Δr²⟩ over the times ``late`` (first to last) against
    that of 6∫D dt with the Chapman–Enskog D of 4 Sonine terms and the cooling term along
    ``solution`` (an order-3 kinetic solution): per member, then mean and standard error
    (``msd_ratio_ce4``); and ``msd_ce_truncation``, the relative change of that theory's
    increase from 3 to 4 terms (a bound for the terms left out). (None, None) with fewer than
    two times."""
    if late.size < 2:
        return None, None
    a, b = late[0], late[-1]
    th = {k: chapman_enskog.msd_along(solution, k, n_grid=n_grid) for k in (3, 4)}
    inc = {k: v[b] - v[a] for k, v in th.items()}
    m = ds["msd_member"].values
    return (
        across_members((m[:, b] - m[:, a]) / inc[4]),
        float(abs(inc[4] / inc[3] - 1.0)),
    )


def _without_missing_msd(d: dict) -> dict:
    """A run's JSON without the ⟨Δr²⟩ entries it could not measure (as it had none)."""
    if d.get("msd_ratio_ce4") is None:
        d.pop("msd_ratio_ce4", None)
        d.pop("msd_ce_truncation", None)
    return d


@dataclass(frozen=True)
class HaffRun:
    """A constant-ε DSMC ensemble against the kinetic theory (one run of :func:`haff`).

    Times in τ_c(0), the mean free time at T0; u = T/T0; a_k the Sonine coefficients; 𝒩 the
    collisions per particle. Every :class:`~granulargas.analysis.common.Measured` is a mean
    over the ensemble members with its standard error."""

    #: the parameter a set of these runs is keyed by (:class:`~granulargas.analysis.common.Runs`)
    key: ClassVar[str] = "epsilon"

    #: the constant restitution coefficient
    epsilon: float
    #: the DSMC result (:func:`granulargas.engines.dsmc.simulate`; variables on ``t``, members)
    dataset: object = field(repr=False)
    #: the kinetic theory on the same times (``model="constant"``, order 2)
    theory: object = field(repr=False)
    #: a2, a3, a4 of the scaling state: per member the mean over 𝒩 >= collisions/4
    a2: Measured
    a3: Measured
    a4: Measured
    #: the scaling states of :data:`SCALING_THEORIES`, keyed "2 linear" … "4 quadratic"
    #: (:class:`granulargas.theory.hierarchy.ScalingState`)
    sonine: dict
    #: a2 of the first Sonine approximation (van Noije & Ernst)
    a2_first_sonine: float
    #: the increase of ⟨Δr²⟩ over the scaling state over that of the Chapman–Enskog D of 4
    #: Sonine terms with the cooling term (None: fewer than two times there)
    msd_ratio_ce4: Measured | None
    #: the relative change of that theory's increase from 3 to 4 terms
    msd_ce_truncation: float | None
    #: the theory's a2 at the last time
    a2_theory_late: float
    #: the largest |u/u_theory − 1| (t > 0), and the largest |u/u_theory − 1| in standard errors
    u_ratio_max_dev: float
    u_z_max: float
    #: 𝒩 at the last time
    collisions_per_particle: float

    def to_dict(self) -> dict:
        """The run's numbers for ``dsmc.json`` (no dataset, no theory)."""
        return _without_missing_msd(fields_dict(self, leave_out=("dataset", "theory")))

    def plot_u(self, ax=None, color=None):
        """u(t)(1 + t/τ_H)² (Haff's law: 1) against t (log axis): DSMC points with standard
        errors, labelled by ε, and the kinetic theory's line, in ``color``. Returns the Axes."""
        ax = axes(ax)
        ds, th = self.dataset, self.theory
        t = ds.t.values[1:]
        hu = (1 + t / (6 / (1 - self.epsilon**2))) ** 2
        (line,) = ax.plot(t, th.u[1:] * hu, "-", color=color)
        ax.errorbar(
            t, ds.u.values[1:] * hu, yerr=ds.u_stderr.values[1:] * hu, fmt="o", ms=3,
            color=line.get_color(), label=f"ε = {self.epsilon}",
        )  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("u(t) (1 + t/τ_H)²  (Haff's law: 1)")
        return ax

    def plot_a2(self, ax=None, color=None):
        """a2 against 𝒩 (log axis): DSMC points with standard errors, the theory (line), the
        first Sonine a2 (dotted) and the second Sonine approximation, quadratic (dash-dot), in
        ``color``. Returns the Axes."""
        ax = axes(ax)
        ds, th = self.dataset, self.theory
        (line,) = ax.plot(th.collisions_per_particle[1:], th.a2[1:], "-", color=color)
        c = line.get_color()
        ax.errorbar(
            ds.collisions_per_particle.values[1:], ds.a2.values[1:],
            yerr=ds.a2_stderr.values[1:], fmt="o", ms=3, color=c,
        )  # fmt: skip
        ax.axhline(self.a2_first_sonine, ls=":", color=c)
        ax.axhline(self.sonine["3 quadratic"].a2, ls="-.", color=c)
        ax.set_xlabel("collisions per particle N(t)")
        ax.set_ylabel("a2")
        ax.set_xscale("log")
        return ax


def haff(
    epsilons=(0.95, 0.9, 0.8, 0.7, 0.6, 0.5), n=500_000, ensemble=8, collisions=80.0, seed=1
) -> Runs[HaffRun]:
    """Constant-ε runs to ``collisions`` per particle, one :class:`HaffRun` per ε (a2, a3, a4
    measured in the scaling state 𝒩 >= collisions/4), keyed by ε."""
    out = []
    for k, eps in enumerate(epsilons):
        t_max = haff_time(eps, collisions)
        times = dsmc.log_times(t_max, 40, t_min=min(0.05, t_max / 10))
        ds = dsmc.simulate(n, models.Constant(eps), times, seed=seed + k, ensemble=ensemble)
        th = kinetics.solve(t=times, model="constant", epsilon=eps)
        ratio = ds.u.values[1:] / th.u[1:]
        rel_err = ds.u_stderr.values[1:] / th.u[1:]
        z_u = (ratio - 1.0) / rel_err
        msd_ratio, msd_truncation = _msd_against_chapman_enskog(
            ds,
            kinetics.solve(t=times, model="constant", epsilon=eps, order=3),
            np.flatnonzero(ds.collisions_per_particle.values >= collisions / 4),
        )
        out.append(
            HaffRun(
                epsilon=eps,
                dataset=ds,
                theory=th,
                a2=scaling_a2(ds, collisions / 4),
                a3=_scaling(ds, "a3", collisions / 4),
                a4=_scaling(ds, "a4", collisions / 4),
                sonine={
                    f"{o} {'linear' if lin else 'quadratic'}": kinetics.scaling_state(eps, o, lin)
                    for o, lin in SCALING_THEORIES
                },
                a2_first_sonine=float(moments.haff_a2(eps)),
                msd_ratio_ce4=msd_ratio,
                msd_ce_truncation=msd_truncation,
                a2_theory_late=float(th.a2[-1]),
                u_ratio_max_dev=float(np.max(np.abs(ratio - 1.0))),
                u_z_max=float(np.max(np.abs(z_u))),
                collisions_per_particle=float(ds.collisions_per_particle.values[-1]),
            )
        )
    return Runs("epsilon", out)


@dataclass(frozen=True)
class ElasticDiffusion:
    """Self-diffusion of the elastic gas (:func:`self_diffusion_elastic`), each a mean over the
    members with its standard error."""

    #: D in units of D0 (the first Chapman–Enskog/Sonine approximation)
    D_over_D0: Measured
    #: the velocity relaxation time from the intercept of ⟨Δr²⟩, in τ_c(0) (exponential
    #: autocorrelation: 1.5)
    tau_v: Measured
    #: ⟨Δr²⟩/(2t²) at t = 0.01 τ_c(0) (ballistic: 1)
    ballistic: Measured

    def to_dict(self) -> dict:
        """{D_over_D0, tau_v, ballistic}, each {value, stderr}."""
        return fields_dict(self)


def self_diffusion_elastic(n=100_000, ensemble=8, t_max=60.0, seed=41) -> ElasticDiffusion:
    """Elastic gas (T = T0): D from the slope of ⟨Δr²⟩ between t_max/3 and t_max, in units
    of the theory's D0 (first Chapman–Enskog/Sonine approximation), and the intercept, which
    for an exponential velocity autocorrelation is −τ_v = −τ_E(0) = −1.5 τ_c(0); plus the
    ballistic start ⟨Δr²⟩ = 3 t² T0/m (= 2 t² in units of D0 τ_c(0)) at t = 0.01."""
    t = np.array([0.0, 0.01, t_max / 3, t_max])
    ds = dsmc.simulate(n, models.Constant(1.0), t, seed=seed, ensemble=ensemble)
    m = ds["msd_member"].values
    slope = (m[:, 3] - m[:, 2]) / (t[3] - t[2]) / 6.0
    intercept = t[3] - m[:, 3] / (6.0 * slope)
    return ElasticDiffusion(
        D_over_D0=across_members(slope),
        tau_v=across_members(intercept),
        ballistic=across_members(m[:, 1] / (2.0 * t[1] ** 2)),
    )


def first_extremum(t, a2, a2_err=None, t_max=None):
    """The first local extremum of a smoothed a2(t) after t = 0: (t, a2, kind); on the DSMC's
    noisy curve the extremum of a three-point running mean. ``t_max`` limits the search."""
    t = np.asarray(t)
    y = np.asarray(a2, dtype=float)
    if t_max is not None:
        keep = t <= t_max
        t, y = t[keep], y[keep]
    ys = np.convolve(y, np.ones(3) / 3, mode="same")
    ys[0], ys[-1] = y[0], y[-1]
    for i in range(2, len(ys) - 1):
        if (ys[i] - ys[i - 1]) * (ys[i + 1] - ys[i]) < 0:
            return float(t[i]), float(ys[i]), "max" if ys[i] > ys[i - 1] else "min"
    return None


@dataclass(frozen=True)
class ModelDeviation:
    """DSMC against one kinetic model over the times t > 0 (``ViscoelasticRun.deviations``)."""

    #: the largest |u/u_model − 1|, and in standard errors
    u_rel_max: float
    u_z_max: float
    #: the largest |a2 − a2_model|, and in standard errors
    a2_abs_max: float
    a2_z_max: float
    #: the model's first extremum of a2: (t, a2, "min" or "max"), or None
    first_extremum: tuple | None
    #: the increase of ⟨Δr²⟩ from t = 100 τ_c(0) to the end over the model's 6∫D dt (None:
    #: fewer than two such times)
    msd_ratio_late: Measured | None = None


@dataclass(frozen=True)
class PaperMaximum:
    """a2 at the time of the paper model's positive a2 maximum
    (``ViscoelasticRun.a2_at_paper_max``)."""

    #: the time of the grid nearest the maximum, τ_c(0)
    t: float
    #: DSMC's a2 there (mean and standard error)
    dsmc: Measured
    #: the paper model's and the full model's a2 there
    paper: float
    full: float


@dataclass(frozen=True)
class ViscoelasticRun:
    """A viscoelastic DSMC ensemble (exact ε(v_imp)) against the kinetic theory (one run of
    :func:`viscoelastic`). Times in τ_c(0); the solutions are on the run's times."""

    key: ClassVar[str] = "delta"

    #: the dissipation parameter δ
    delta: float
    #: the DSMC result (variables on ``t``, members)
    dataset: object = field(repr=False)
    #: ``kinetics.solve(δ, t, "paper")``, ``"full"`` (order 2) and ``"full"`` of order 3
    paper: object = field(repr=False)
    full: object = field(repr=False)
    full3: object = field(repr=False)
    #: ∂(a2, a3)/∂a4 along ``full3`` (:func:`granulargas.theory.kinetics.truncation_sensitivity`),
    #: array (times, 2)
    full3_sensitivity: np.ndarray = field(repr=False)
    #: the increase of ⟨Δr²⟩ from t = 100 on over the Chapman–Enskog D of 4 Sonine terms along
    #: ``full3``, and that theory's change from 3 to 4 terms (None: fewer than two times)
    msd_ratio_ce4: Measured | None
    msd_ce_truncation: float | None
    #: DSMC against each order-2 model, keyed "paper" and "full"
    deviations: dict
    #: a2 at the paper model's first extremum where that is a maximum (else None)
    a2_at_paper_max: PaperMaximum | None
    #: the first extremum of DSMC's smoothed a2 (:func:`first_extremum`), or None
    dsmc_first_extremum: tuple | None
    #: the largest |a3| and |a4| of DSMC (t > 0)
    a3_abs_max: float
    a4_abs_max: float
    #: the largest |a_k − a_k(full3)| (k = 2, 3), absolute and in standard errors
    full3_a2_abs_max: float
    full3_a2_z_max: float
    full3_a3_abs_max: float
    full3_a3_z_max: float

    def to_dict(self) -> dict:
        """The run's numbers for ``dsmc.json``: the deviations from each model flattened as
        ``paper_u_rel_max`` … ``full_msd_ratio_late``; no datasets, solutions or arrays."""
        out = {"delta": self.delta, "msd_ratio_ce4": self.msd_ratio_ce4,
               "msd_ce_truncation": self.msd_ce_truncation}  # fmt: skip
        for model, dev in self.deviations.items():
            for name, value in jsonable(dev).items():
                if name != "msd_ratio_late" or value is not None:
                    out[f"{model}_{name}"] = value
        if self.a2_at_paper_max is not None:
            out["a2_at_paper_max"] = self.a2_at_paper_max
        for name in ("dsmc_first_extremum", "a3_abs_max", "a4_abs_max", "full3_a2_abs_max",
                     "full3_a2_z_max", "full3_a3_abs_max", "full3_a3_z_max"):  # fmt: skip
            out[name] = getattr(self, name)
        return _without_missing_msd(jsonable(out))

    def plot_u(self, ax=None):
        """u/u_full against t (log axis): DSMC with standard errors, the paper model, and the
        full model (1). Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values[1:]
        u0 = self.full.u[1:]
        ax.errorbar(
            t, ds.u.values[1:] / u0, yerr=ds.u_stderr.values[1:] / u0, fmt="ko", ms=3,
            label="DSMC",
        )  # fmt: skip
        ax.plot(t, self.paper.u[1:] / u0, "C0-", label='theory, model="paper"')
        ax.axhline(1.0, color="C1", label='theory, model="full"')
        ax.set_ylabel("u / u_full")
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        return ax

    def plot_a2(self, ax=None):
        """a2 against t (log axis): DSMC, the paper and full models of order 2, and the full
        model of order 3. Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values[1:]
        ax.errorbar(t, ds.a2.values[1:], yerr=ds.a2_stderr.values[1:], fmt="ko", ms=3)
        ax.plot(t, self.paper.a2[1:], "C0-")
        ax.plot(t, self.full.a2[1:], "C1-")
        ax.plot(t, self.full3.a2[1:], "C2-.", label='theory, model="full", order=3')
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_ylabel("a2")
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        return ax

    def plot_a3(self, ax=None):
        """a3 against t (log axis): DSMC, the theory of order 2 (a3 = 0) and the full model of
        order 3. Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values[1:]
        ax.errorbar(t, ds.a3.values[1:], yerr=ds.a3_stderr.values[1:], fmt="ko", ms=3)
        ax.axhline(0, color="C1", label="theory of order 2 (a3 = 0)")
        ax.plot(t, self.full3.a3[1:], "C2-.", label='theory, model="full", order=3')
        ax.set_ylabel("a3")
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        return ax


def viscoelastic(
    deltas=(0.01, 0.05, 0.1, 0.16), n=200_000, ensemble=8, t_max=1e6, seed=11
) -> Runs[ViscoelasticRun]:
    """Viscoelastic runs (exact ε) with both theories on the same grid, one
    :class:`ViscoelasticRun` per δ, keyed by δ: per model the largest deviation of u
    (relative and in standard errors) and of a2 (absolute and in standard errors), and the
    DSMC a2 at the paper model's positive maximum where it has one."""
    out = []
    for k, d in enumerate(deltas):
        times = dsmc.log_times(t_max, 60, t_min=0.05)
        ds = dsmc.simulate(n, models.Viscoelastic(d), times, seed=seed + k, ensemble=ensemble)
        third = kinetics.solve(d, times, "full", order=3)
        msd_ratio, msd_truncation = _msd_against_chapman_enskog(
            ds, third, np.flatnonzero(times >= 100.0)
        )
        solutions, deviations = {}, {}
        for model in ("paper", "full"):
            th = kinetics.solve(d, times, model)
            solutions[model] = th
            ru = ds.u.values[1:] / th.u[1:] - 1.0
            zu = ru / (ds.u_stderr.values[1:] / th.u[1:])
            da = ds.a2.values[1:] - th.a2[1:]
            za = da / ds.a2_stderr.values[1:]
            feats = kinetics.a2_features(th.t, th.a2)
            # D: the increase of ⟨Δr²⟩ from t = 100 τ_c(0) to the end against that of
            # 6∫D dt (differences, so the ballistic offset −6Dτ_v of the simulation cancels)
            late = np.flatnonzero(times >= 100.0)
            msd_late = None
            if late.size >= 2:
                a, b = late[0], late[-1]
                th_msd = diffusion.msd(th, n_grid=4001)
                per = (ds["msd_member"].values[:, b] - ds["msd_member"].values[:, a]) / (
                    th_msd[b] - th_msd[a]
                )
                msd_late = across_members(per)
            deviations[model] = ModelDeviation(
                u_rel_max=float(np.max(np.abs(ru))),
                u_z_max=float(np.max(np.abs(zu))),
                a2_abs_max=float(np.max(np.abs(da))),
                a2_z_max=float(np.max(np.abs(za))),
                first_extremum=feats.extrema[0] if feats.extrema else None,
                msd_ratio_late=msd_late,
            )
        ext = deviations["paper"].first_extremum
        at_max = None
        if ext is not None and ext[2] == "max":
            i = int(np.argmin(np.abs(np.log(times[1:] / ext[0])))) + 1
            at_max = PaperMaximum(
                t=float(times[i]),
                dsmc=Measured(float(ds.a2.values[i]), float(ds.a2_stderr.values[i])),
                paper=float(solutions["paper"].a2[i]),
                full=float(solutions["full"].a2[i]),
            )
        dev3 = {}
        for j, name in ((0, "a2"), (1, "a3")):
            dev = ds[name].values[1:] - third.coefficient(j + 2)[1:]
            dev3[f"full3_{name}_abs_max"] = float(np.max(np.abs(dev)))
            dev3[f"full3_{name}_z_max"] = float(
                np.max(np.abs(dev / ds[f"{name}_stderr"].values[1:]))
            )
        out.append(
            ViscoelasticRun(
                delta=d,
                dataset=ds,
                paper=solutions["paper"],
                full=solutions["full"],
                full3=third,
                full3_sensitivity=kinetics.truncation_sensitivity(third),
                msd_ratio_ce4=msd_ratio,
                msd_ce_truncation=msd_truncation,
                deviations=deviations,
                a2_at_paper_max=at_max,
                dsmc_first_extremum=first_extremum(times[1:], ds.a2.values[1:]),
                a3_abs_max=float(np.max(np.abs(ds.a3.values[1:]))),
                a4_abs_max=float(np.max(np.abs(ds.a4.values[1:]))),
                **dev3,
            )
        )
    return Runs("delta", out)
