"""DSMC against the kinetic theory: the validation runs behind ``docs/validation.md``.

Every measured number comes with its standard error, estimated from independent ensemble
members (never from correlated snapshots of one run; :mod:`granulargas.analysis.common`).
``granulargas validate dsmc`` runs it all and writes figures, ``dsmc.json`` and ``dsmc.md``
(the tables of ``docs/validation.md``; :mod:`granulargas.report.validation_doc`).

* :func:`haff` — constant ε: u(t) against the kinetic theory's constant-ε solution
  (Haff's law with the a2 correction), and a2 of the scaling state against the first-Sonine
  value of van Noije & Ernst (:func:`granulargas.theory.moments.haff_a2`).
* :func:`viscoelastic` — u(t), a2(t), a3(t) against ``kinetics.solve(model="paper")`` and
  ``model="full"`` (orders 2 and 3); the first extremum of a2 and its sign.
* :func:`sonine_check` — a measured Sonine coefficient against the prediction of an order,
  within the statistical error plus the bound of what the order neglects, from the next
  coefficient as the simulation measures it.
"""

from __future__ import annotations

import math

import numpy as np

from granulargas import checks, models
from granulargas.analysis.common import Measured, across_members, finish_figure, haff_time, pyplot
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


def _msd_against_chapman_enskog(ds, solution, late, n_grid: int = 1001) -> dict:
    """The increase of the simulated ⟨Δr²⟩ over the times ``late`` (first to last) against
    that of 6∫D dt with the Chapman–Enskog D of 4 Sonine terms and the cooling term along
    ``solution`` (an order-3 kinetic solution): per member, then mean and standard error
    (``msd_ratio_ce4``); and ``msd_ce_truncation``, the relative change of that theory's
    increase from 3 to 4 terms (a bound for the terms left out)."""
    if late.size < 2:
        return {}
    a, b = late[0], late[-1]
    th = {k: chapman_enskog.msd_along(solution, k, n_grid=n_grid) for k in (3, 4)}
    inc = {k: v[b] - v[a] for k, v in th.items()}
    m = ds["msd_member"].values
    return {
        "msd_ratio_ce4": across_members((m[:, b] - m[:, a]) / inc[4]),
        "msd_ce_truncation": float(abs(inc[4] / inc[3] - 1.0)),
    }


def haff(epsilons=(0.95, 0.9, 0.8, 0.7, 0.6, 0.5), n=500_000, ensemble=8, collisions=80.0, seed=1):
    """Constant-ε runs to ``collisions`` per particle. Returns a list of dicts: epsilon, the
    dataset, the theory (kinetics constant model), a2, a3 and a4 measured in the scaling
    state (𝒩 >= collisions/4), the first-Sonine a2, the scaling states of
    :data:`SCALING_THEORIES` (``"sonine"``, keyed "3 quadratic" etc.), and the largest
    |u/u_theory − 1| in units of its standard error."""
    out = []
    for k, eps in enumerate(epsilons):
        t_max = haff_time(eps, collisions)
        times = dsmc.log_times(t_max, 40, t_min=min(0.05, t_max / 10))
        ds = dsmc.simulate(n, models.Constant(eps), times, seed=seed + k, ensemble=ensemble)
        th = kinetics.solve(t=times, model="constant", epsilon=eps)
        ratio = ds.u.values[1:] / th.u[1:]
        rel_err = ds.u_stderr.values[1:] / th.u[1:]
        z_u = (ratio - 1.0) / rel_err
        out.append(
            {
                "epsilon": eps,
                "dataset": ds,
                "theory": th,
                "a2": scaling_a2(ds, collisions / 4),
                "a3": _scaling(ds, "a3", collisions / 4),
                "a4": _scaling(ds, "a4", collisions / 4),
                "sonine": {
                    f"{o} {'linear' if lin else 'quadratic'}": kinetics.scaling_state(eps, o, lin)
                    for o, lin in SCALING_THEORIES
                },
                "a2_first_sonine": float(moments.haff_a2(eps)),
                **_msd_against_chapman_enskog(
                    ds,
                    kinetics.solve(t=times, model="constant", epsilon=eps, order=3),
                    np.flatnonzero(ds.collisions_per_particle.values >= collisions / 4),
                ),
                "a2_theory_late": float(th.a2[-1]),
                "u_ratio_max_dev": float(np.max(np.abs(ratio - 1.0))),
                "u_z_max": float(np.max(np.abs(z_u))),
                "collisions_per_particle": float(ds.collisions_per_particle.values[-1]),
            }
        )
    return out


def self_diffusion_elastic(n=100_000, ensemble=8, t_max=60.0, seed=41):
    """Elastic gas (T = T0): D from the slope of ⟨Δr²⟩ between t_max/3 and t_max, in units
    of the theory's D0 (first Chapman–Enskog/Sonine approximation), and the intercept, which
    for an exponential velocity autocorrelation is −τ_v = −τ_E(0) = −1.5 τ_c(0); plus the
    ballistic start ⟨Δr²⟩ = 3 t² T0/m (= 2 t² in units of D0 τ_c(0)) at t = 0.01."""
    t = np.array([0.0, 0.01, t_max / 3, t_max])
    ds = dsmc.simulate(n, models.Constant(1.0), t, seed=seed, ensemble=ensemble)
    m = ds["msd_member"].values
    slope = (m[:, 3] - m[:, 2]) / (t[3] - t[2]) / 6.0
    intercept = t[3] - m[:, 3] / (6.0 * slope)
    return {
        "D_over_D0": across_members(slope),
        "tau_v": across_members(intercept),
        "ballistic": across_members(m[:, 1] / (2.0 * t[1] ** 2)),
    }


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


def viscoelastic(deltas=(0.01, 0.05, 0.1, 0.16), n=200_000, ensemble=8, t_max=1e6, seed=11):
    """Viscoelastic runs (exact ε) with both theories on the same grid. Returns a list of dicts:
    delta, the dataset, the two kinetic solutions, and per model the largest deviation of u
    (relative and in standard errors) and of a2 (absolute and in standard errors), and the
    DSMC a2 at the paper model's positive maximum where it has one."""
    out = []
    for k, d in enumerate(deltas):
        times = dsmc.log_times(t_max, 60, t_min=0.05)
        ds = dsmc.simulate(n, models.Viscoelastic(d), times, seed=seed + k, ensemble=ensemble)
        row = {"delta": d, "dataset": ds}
        third = kinetics.solve(d, times, "full", order=3)
        row["full3"] = third
        row["full3_sensitivity"] = kinetics.truncation_sensitivity(third)
        row.update(_msd_against_chapman_enskog(ds, third, np.flatnonzero(times >= 100.0)))
        for model in ("paper", "full"):
            th = kinetics.solve(d, times, model)
            row[model] = th
            ru = ds.u.values[1:] / th.u[1:] - 1.0
            zu = ru / (ds.u_stderr.values[1:] / th.u[1:])
            da = ds.a2.values[1:] - th.a2[1:]
            za = da / ds.a2_stderr.values[1:]
            row[f"{model}_u_rel_max"] = float(np.max(np.abs(ru)))
            row[f"{model}_u_z_max"] = float(np.max(np.abs(zu)))
            row[f"{model}_a2_abs_max"] = float(np.max(np.abs(da)))
            row[f"{model}_a2_z_max"] = float(np.max(np.abs(za)))
            feats = kinetics.a2_features(th.t, th.a2)
            row[f"{model}_first_extremum"] = feats.extrema[0] if feats.extrema else None
            # D: the increase of ⟨Δr²⟩ from t = 100 τ_c(0) to the end against that of
            # 6∫D dt (differences, so the ballistic offset −6Dτ_v of the simulation cancels)
            late = np.flatnonzero(times >= 100.0)
            if late.size >= 2:
                a, b = late[0], late[-1]
                th_msd = diffusion.msd(th, n_grid=4001)
                per = (ds["msd_member"].values[:, b] - ds["msd_member"].values[:, a]) / (
                    th_msd[b] - th_msd[a]
                )
                row[f"{model}_msd_ratio_late"] = across_members(per)
        ext = row["paper_first_extremum"]
        if ext is not None and ext[2] == "max":
            i = int(np.argmin(np.abs(np.log(times[1:] / ext[0])))) + 1
            row["a2_at_paper_max"] = {
                "t": float(times[i]),
                "dsmc": Measured(float(ds.a2.values[i]), float(ds.a2_stderr.values[i])),
                "paper": float(row["paper"].a2[i]),
                "full": float(row["full"].a2[i]),
            }
        row["dsmc_first_extremum"] = first_extremum(times[1:], ds.a2.values[1:])
        row["a3_abs_max"] = float(np.max(np.abs(ds.a3.values[1:])))
        row["a4_abs_max"] = float(np.max(np.abs(ds.a4.values[1:])))
        for k, name in ((0, "a2"), (1, "a3")):
            dev = ds[name].values[1:] - third.coefficient(k + 2)[1:]
            row[f"full3_{name}_abs_max"] = float(np.max(np.abs(dev)))
            row[f"full3_{name}_z_max"] = float(
                np.max(np.abs(dev / ds[f"{name}_stderr"].values[1:]))
            )
        out.append(row)
    return out


def plot_haff(rows, path=None):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for r in rows:
        ds, th = r["dataset"], r["theory"]
        t = ds.t.values[1:]
        (line,) = axes[0].plot(t, th.u[1:] * (1 + t / (6 / (1 - r["epsilon"] ** 2))) ** 2, "-")
        hu = (1 + t / (6 / (1 - r["epsilon"] ** 2))) ** 2
        axes[0].errorbar(
            t, ds.u.values[1:] * hu, yerr=ds.u_stderr.values[1:] * hu, fmt="o", ms=3,
            color=line.get_color(), label=f"ε = {r['epsilon']}",
        )  # fmt: skip
        axes[1].errorbar(
            ds.collisions_per_particle.values[1:], ds.a2.values[1:],
            yerr=ds.a2_stderr.values[1:], fmt="o", ms=3, color=line.get_color(),
        )  # fmt: skip
        axes[1].plot(th.collisions_per_particle[1:], th.a2[1:], "-", color=line.get_color())
        axes[1].axhline(r["a2_first_sonine"], ls=":", color=line.get_color())
        if "sonine" in r:
            axes[1].axhline(r["sonine"]["3 quadratic"].a2, ls="-.", color=line.get_color())
    axes[0].set_xscale("log")
    axes[0].set_xlabel("t / τ_c(0)")
    axes[0].set_ylabel("u(t) (1 + t/τ_H)²  (Haff's law: 1)")
    axes[0].legend()
    axes[1].set_xlabel("collisions per particle N(t)")
    axes[1].set_ylabel("a2")
    axes[1].set_xscale("log")
    axes[0].set_title("DSMC (points) and kinetic theory (lines)")
    axes[1].set_title("a2: theory (line), first Sonine (dotted), second Sonine (dash-dot)")
    return finish_figure(fig, path)


def plot_viscoelastic(row, path=None):
    plt = pyplot()
    ds = row["dataset"]
    t = ds.t.values[1:]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    u0 = row["full"].u[1:]
    axes[0].errorbar(
        t, ds.u.values[1:] / u0, yerr=ds.u_stderr.values[1:] / u0, fmt="ko", ms=3, label="DSMC"
    )
    axes[0].plot(t, row["paper"].u[1:] / u0, "C0-", label='theory, model="paper"')
    axes[0].axhline(1.0, color="C1", label='theory, model="full"')
    axes[0].set_ylabel("u / u_full")
    axes[1].errorbar(t, ds.a2.values[1:], yerr=ds.a2_stderr.values[1:], fmt="ko", ms=3)
    axes[1].plot(t, row["paper"].a2[1:], "C0-")
    axes[1].plot(t, row["full"].a2[1:], "C1-")
    if "full3" in row:
        axes[1].plot(t, row["full3"].a2[1:], "C2-.", label='theory, model="full", order=3')
        axes[1].legend(fontsize=8)
    axes[1].axhline(0, color="0.7", lw=0.5)
    axes[1].set_ylabel("a2")
    axes[2].errorbar(t, ds.a3.values[1:], yerr=ds.a3_stderr.values[1:], fmt="ko", ms=3)
    axes[2].axhline(0, color="C1", label="theory of order 2 (a3 = 0)")
    if "full3" in row:
        axes[2].plot(t, row["full3"].a3[1:], "C2-.", label='theory, model="full", order=3')
    axes[2].set_ylabel("a3")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
    axes[0].legend(fontsize=8)
    axes[2].legend(fontsize=8)
    fig.suptitle(
        f"δ = {row['delta']}: DSMC, N = {ds.attrs['n_particles']}, "
        f"{ds.attrs['ensemble']} runs (error bars: standard errors)"
    )
    return finish_figure(fig, path)
