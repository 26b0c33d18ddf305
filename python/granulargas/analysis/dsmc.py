"""Simulation against theory: the DSMC validation runs behind ``docs/validation.md``.

Every measured number comes with its standard error, estimated from independent ensemble
members (never from correlated snapshots of one run). ``granulargas validate dsmc`` runs it
all and writes figures, ``dsmc.json`` and ``dsmc.md`` (the tables of ``docs/validation.md``).

* :func:`haff` — constant ε: u(t) against the kinetic theory's constant-ε solution
  (Haff's law with the a2 correction), and a2 of the scaling state against the first-Sonine
  value of van Noije & Ernst (:func:`granulargas.moments.haff_a2`).
* :func:`viscoelastic` — u(t), a2(t), a3(t) against ``kinetics.solve(model="paper")`` and
  ``model="full"``; the first extremum of a2 and its sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _checks, diffusion, dsmc, kinetics, moments, plotting
from . import restitution as _restitution

#: Sizes: (particles, ensemble members). ``small`` runs in CI, ``full`` for the docs.
SCALES = {
    "small": {"haff": (5_000, 16), "visco": (5_000, 16), "t_max": 1e4},
    "full": {"haff": (500_000, 8), "visco": (200_000, 8), "t_max": 1e6},
}


@dataclass
class Measured:
    """A measured value with its standard error."""

    value: float
    stderr: float
    #: independent runs behind the standard error (None: not known)
    runs: int | None = None

    def z(self, predicted: float) -> float:
        """(measured − predicted)/stderr."""
        return (self.value - predicted) / self.stderr if self.stderr > 0 else math.inf

    def __format__(self, spec):
        return f"{format(self.value, spec)} ± {format(self.stderr, spec)}"


def _across_members(per_member) -> Measured:
    x = np.asarray(per_member, dtype=float)
    return Measured(float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size)), int(x.size))


def haff_time(epsilon: float, collisions: float) -> float:
    """The time (τ_c(0)) at which Haff's law (a2 = 0) has ``collisions`` per particle:
    u = (1 + t/τ_H)^{-2}, 𝒩 = τ_H ln(1 + t/τ_H), τ_H^{-1} = (1 − ε²)/6 (eq. ``Haff``;
    constant-ε limit of γ0)."""
    eps = _checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    tau = 6.0 / (1.0 - eps * eps)
    return tau * math.expm1(collisions / tau)


def _scaling(ds, name: str, min_collisions: float) -> Measured:
    n = ds["collisions_per_particle_member"].values
    x = ds[f"{name}_member"].values
    per = [x[m][n[m] >= min_collisions].mean() for m in range(x.shape[0])]
    return _across_members(per)


def scaling_a2(ds, min_collisions: float) -> Measured:
    """a2 in the scaling state: per member the mean over snapshots with 𝒩 >= ``min_collisions``,
    then mean and standard error over the members."""
    return _scaling(ds, "a2", min_collisions)


def haff(epsilons=(0.9, 0.8, 0.7, 0.5), n=500_000, ensemble=8, collisions=80.0, seed=1):
    """Constant-ε runs to ``collisions`` per particle. Returns a list of dicts: epsilon, the
    dataset, the theory (kinetics constant model), a2 measured in the scaling state
    (𝒩 >= collisions/4), the first-Sonine a2, and the largest |u/u_theory − 1| in units of
    its standard error."""
    out = []
    for k, eps in enumerate(epsilons):
        t_max = haff_time(eps, collisions)
        times = dsmc.log_times(t_max, 40, t_min=min(0.05, t_max / 10))
        ds = dsmc.simulate(n, _restitution.Constant(eps), times, seed=seed + k, ensemble=ensemble)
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
                "a2_first_sonine": float(moments.haff_a2(eps)),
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
    ds = dsmc.simulate(n, _restitution.Constant(1.0), t, seed=seed, ensemble=ensemble)
    m = ds["msd_member"].values
    slope = (m[:, 3] - m[:, 2]) / (t[3] - t[2]) / 6.0
    intercept = t[3] - m[:, 3] / (6.0 * slope)
    return {
        "D_over_D0": _across_members(slope),
        "tau_v": _across_members(intercept),
        "ballistic": _across_members(m[:, 1] / (2.0 * t[1] ** 2)),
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
        ds = dsmc.simulate(n, _restitution.Viscoelastic(d), times, seed=seed + k, ensemble=ensemble)
        row = {"delta": d, "dataset": ds}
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
                th_msd = diffusion.msd(th)
                per = (ds["msd_member"].values[:, b] - ds["msd_member"].values[:, a]) / (
                    th_msd[b] - th_msd[a]
                )
                row[f"{model}_msd_ratio_late"] = _across_members(per)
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
        out.append(row)
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path):
    """Lay out ``fig``; save it to ``path`` and close it, or return it when ``path`` is None
    (the report saves it in its own formats)."""
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=130)
    _plt().close(fig)
    return None


def plot_haff(rows, path=None):
    plt = _plt()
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
    axes[0].set_xscale("log")
    axes[0].set_xlabel("t / τ_c(0)")
    axes[0].set_ylabel("u(t) (1 + t/τ_H)²  (Haff's law: 1)")
    axes[0].legend()
    axes[1].set_xlabel("collisions per particle N(t)")
    axes[1].set_ylabel("a2")
    axes[1].set_xscale("log")
    axes[0].set_title("DSMC (points) and kinetic theory (lines)")
    axes[1].set_title("a2: theory (line), first Sonine (dotted)")
    return _finish(fig, path)


def plot_viscoelastic(row, path=None):
    plt = _plt()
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
    axes[1].axhline(0, color="0.7", lw=0.5)
    axes[1].set_ylabel("a2")
    axes[2].errorbar(t, ds.a3.values[1:], yerr=ds.a3_stderr.values[1:], fmt="ko", ms=3)
    axes[2].axhline(0, color="C1", label="theory (a3 = 0)")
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
    return _finish(fig, path)


def report_dsmc(out_dir, scale="small"):
    """Run :func:`haff` and :func:`viscoelastic` at ``scale`` and write figures, ``dsmc.json``
    and ``dsmc.md`` into ``out_dir``. Returns the path of ``dsmc.md``."""
    import json
    from pathlib import Path

    _checks.choice("scale", scale, tuple(SCALES))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = SCALES[scale]
    h = haff(n=sc["haff"][0], ensemble=sc["haff"][1])
    plot_haff(h, out / "dsmc_haff.png")
    sd = self_diffusion_elastic(**({} if scale == "full" else {"n": 5_000, "ensemble": 16}))
    extra = (0.2, 0.3)
    v = viscoelastic(n=sc["visco"][0], ensemble=sc["visco"][1], t_max=sc["t_max"])
    v += viscoelastic(deltas=extra, n=sc["visco"][0], ensemble=sc["visco"][1], t_max=1e4, seed=31)
    for r in v:
        plot_viscoelastic(r, out / f"dsmc_delta_{r['delta']}.png")

    def clean(x):
        if isinstance(x, Measured):
            return {"value": x.value, "stderr": x.stderr}
        if isinstance(x, dict):
            return {k: clean(y) for k, y in x.items() if k not in ("dataset", "theory")}
        if isinstance(x, (list, tuple)):
            return [clean(y) for y in x]
        if isinstance(x, kinetics.KineticSolution):
            return None
        return x

    data = {
        "scale": scale,
        "haff": [clean(r) for r in h],
        "self_diffusion_elastic": clean(sd),
        "viscoelastic": [
            {k: clean(y) for k, y in r.items() if k not in ("dataset", "paper", "full")} for r in v
        ],
        "attrs": {k: str(x) for k, x in h[0]["dataset"].attrs.items()},
    }
    (out / "dsmc.json").write_text(json.dumps(data, indent=1, default=str))
    lines = [
        f"Scale `{scale}`: constant ε N = {sc['haff'][0]} × {sc['haff'][1]} runs; viscoelastic "
        f"N = {sc['visco'][0]} × {sc['visco'][1]} runs.",
        "",
        "| ε | a2 DSMC (scaling state) | first Sonine | z | theory (2nd-order eqs) "
        "| a3 DSMC | max dev. u/u_th |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in h:
        lines.append(
            f"| {r['epsilon']} | {r['a2']:.5f} | {r['a2_first_sonine']:.5f} | "
            f"{r['a2'].z(r['a2_first_sonine']):+.1f} | {r['a2_theory_late']:.5f} | "
            f"{r['a3']:.5f} | "
            f"{r['u_ratio_max_dev']:.2e} ({r['u_z_max']:.1f} σ) |"
        )
    lines += [
        "",
        "| δ | model | max dev. u (rel.) | in σ | max dev. a2 (abs.) | in σ "
        "| first a2 extremum (theory) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in v:
        for m in ("paper", "full"):
            e = r[f"{m}_first_extremum"]
            es = f"{e[2]} {e[1]:+.4f} at t = {e[0]:.3g}" if e else "none"
            lines.append(
                f"| {r['delta']} | {m} | {r[f'{m}_u_rel_max']:.2e} | {r[f'{m}_u_z_max']:.1f} | "
                f"{r[f'{m}_a2_abs_max']:.4f} | {r[f'{m}_a2_z_max']:.1f} | {es} |"
            )
    lines += [
        "",
        "| δ | t | a2 DSMC | a2 paper | a2 full | DSMC first extremum |",
        "|---|---|---|---|---|---|",
    ]
    for r in v:
        e = r["dsmc_first_extremum"]
        es = f"{e[2]} {e[1]:+.4f} at t = {e[0]:.3g}" if e else "none"
        p = r.get("a2_at_paper_max")
        if p:
            lines.append(
                f"| {r['delta']} | {p['t']:.3g} | {p['dsmc']:.4f} | {p['paper']:+.4f} | "
                f"{p['full']:+.4f} | {es} |"
            )
        else:
            lines.append(f"| {r['delta']} | – | – | – | – | {es} |")
    lines += [
        "",
        f"Elastic gas: D/D0 = {sd['D_over_D0']:.4f}, τ_v = {sd['tau_v']:.3f} τ_c(0) "
        f"(exponential VACF: 1.5), ballistic ⟨Δr²⟩/(2t²) = {sd['ballistic']:.4f} at t = 0.01.",
        "",
        "| δ | D DSMC / D paper theory (t ≥ 100, from increments of ⟨Δr²⟩) | / full theory |",
        "|---|---|---|",
    ]
    for r in v:
        if "full_msd_ratio_late" in r:
            lines.append(
                f"| {r['delta']} | {r['paper_msd_ratio_late']:.4f} | "
                f"{r['full_msd_ratio_late']:.4f} |"
            )
    path = out / "dsmc.md"
    path.write_text("\n".join(lines) + "\n")
    return path


# =============================================================================================
# EDMD: the actual dynamics against the equation of state, DSMC and the kinetic theory
# =============================================================================================

#: EDMD sizes. ``elastic``: (particles, members, collisions per particle measured);
#: ``haff``: runs of (particles, members, collisions per particle) at ε = 0.9, a box below and
#: (full) one above the shear instability's L_c ≈ 57 σ (:func:`shear_mode`); ``visco``:
#: (particles, members, t_max) for each δ of ``visco_deltas``; ``dsmc``: the DSMC references
#: (particles, members). ``small`` runs in CI (about two minutes on one core).
EDMD_SCALES = {
    "small": {
        "elastic": (2_000, 16, 200.0),
        "haff": ((10_000, 16, 200.0),),
        "visco": (5_000, 16, 1e4),
        "visco_deltas": (0.1,),
        "dsmc": (50_000, 8),
    },
    "full": {
        "elastic": (10_000, 16, 200.0),
        "haff": ((10_000, 64, 200.0), (50_000, 8, 150.0)),
        "visco": (20_000, 16, 1e5),
        "visco_deltas": (0.1, 0.05),
        "dsmc": (200_000, 8),
    },
}

#: The homogeneous regime (:func:`homogeneous_regime`) ends at the first time where an
#: ensemble-mean indicator passes its limit: the transverse momentum at k = 2π/L (the shear
#: mode, the first to become unstable) at FLOW_MAX times equipartition; S(2π/L) at S_K_MAX times
#: the fluid's S(0); the count variance on the 4 σ grid at DENSITY_VARIANCE_MAX times its
#: initial value.
FLOW_MAX = 10.0
S_K_MAX = 3.0
DENSITY_VARIANCE_MAX = 1.1


def s0_carnahan_starling(packing_fraction) -> float:
    """S(k → 0) of the hard-sphere fluid from the Carnahan–Starling equation of state:
    1/∂(φZ)/∂φ = (1 − φ)⁴/(1 + 4φ + 4φ² − 4φ³ + φ⁴)."""
    phi = _checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    return (1.0 - phi) ** 4 / (1.0 + 4.0 * phi + 4.0 * phi**2 - 4.0 * phi**3 + phi**4)


#: B4/b³ of hard spheres from its closed form (Boltzmann; van Laar):
#: (2707π + 438√2 − 4131 arccos(1/3)) / (4480π) = 0.2869495…
B4_REDUCED = (2707.0 * math.pi + 438.0 * math.sqrt(2.0) - 4131.0 * math.acos(1.0 / 3.0)) / (
    4480.0 * math.pi
)

#: Reduced virial coefficients B_n/b^{n−1} of hard spheres, b = B2 = 2πσ³/3, for n = 2 … 10:
#: 1 and 5/8 (exact), B4 (exact, :data:`B4_REDUCED`), B5 … B10 (Monte Carlo, Clisby &
#: McCoy, J. Stat. Phys. 122, 15 (2006): no closed form exists beyond B4, so these are the
#: published values, with errors of one to a few units in their last digit).
VIRIAL_REDUCED = (1.0, 5.0 / 8.0, B4_REDUCED, 0.1102520, 0.03888198, 0.01302354, 0.0041832,
                  0.0013094, 0.0004035)  # fmt: skip


def virial_series_z(packing_fraction) -> tuple[float, float]:
    """Z of hard spheres from the virial series through B10: 1 + Σ (B_n/b^{n−1}) (4φ)^{n−1}
    (b n = 4φ), and a bound on the terms left out: the tail of Carnahan–Starling's series,
    Σ_{n>=11} (n² + n − 2) φ^{n−1}, whose coefficients exceed the known ones from B6 to B10
    (assumed beyond)."""
    from . import edmd

    phi = _checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    z = 1.0 + sum(b * (4.0 * phi) ** (k + 1) for k, b in enumerate(VIRIAL_REDUCED))
    cs_head = 1.0 + sum((n * n + n - 2) * phi ** (n - 1) for n in range(2, 11))
    return z, edmd.carnahan_starling_z(phi) - cs_head


def transverse_momentum(positions, velocities, box_length) -> float:
    """Shear-mode indicator: |Σ_j v_{j,b} exp(i k x_{j,a})|² / (N ⟨v_b²⟩) at k = 2π/L, averaged
    over the six pairs a ≠ b; 1 for velocities uncorrelated with positions, ∝ the kinetic
    energy of the longest transverse flow (vortices) once the shear mode grows."""
    x = np.asarray(positions, dtype=float)
    v = np.asarray(velocities, dtype=float)
    k = 2.0 * math.pi / float(box_length)
    t_b = np.mean(v * v, axis=0)
    vals = []
    for a in range(3):
        phase = np.exp(1j * k * x[:, a])
        for b in range(3):
            if b != a:
                vals.append(abs(np.dot(v[:, b], phase)) ** 2 / (x.shape[0] * t_b[b]))
    return float(np.mean(vals))


def enskog_viscosity(packing_fraction) -> float:
    """Enskog's shear viscosity of elastic hard spheres in units of the dilute (first Sonine)
    η0 = (5/16) σ^{-2} (m T/π)^{1/2}: (1/χ)[(1 + (2/5) y χ)² + (48/(25π)) (y χ)²] with
    y = (2π/3) n σ³ = 4φ and χ = g2(σ) (Carnahan–Starling); Chapman & Cowling, ch. 16."""
    phi = _checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    chi = dsmc.g2_carnahan_starling(phi)
    yc = 4.0 * phi * chi
    return ((1.0 + 0.4 * yc) ** 2 + 48.0 / (25.0 * math.pi) * yc**2) / chi


def shear_mode(cooling_per_collision, packing_fraction, box_length) -> dict:
    """Linear hydrodynamics of the transverse flow at k = 2π/L in the homogeneous cooling state.

    The flow scaled by the thermal velocity, w = u_⊥/√T, obeys ẇ = (ζ/2 − ν k²) w, with the
    cooling rate ζ = c ω (c = −d ln T/d𝒩, ω = 4√π g2 n σ² √(T/m) the collision frequency) and
    ν = η/(m n) (Enskog's η, :func:`enskog_viscosity`; its inelastic corrections are neglected).
    Per collision both rates are independent of T. Returns k_c = (ζ/2ν)^{1/2} and L_c = 2π/k_c
    (σ), the growth rate of ``transverse_momentum`` (∝ |w|²) per collision, 2(ζ/2 − νk²)/ω
    (negative: decay), and, for a stable box (L < L_c), the stationary enhancement of
    ``transverse_momentum`` over equipartition, νk²/(νk² − ζ/2) = 1/(1 − k_c²/k²), which
    assumes the equilibrium noise strength (fluctuation–dissipation)."""
    c = _checks.scalar("cooling_per_collision", cooling_per_collision, low=0.0)
    phi = _checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True,
                         high_open=True)  # fmt: skip
    box = _checks.scalar("box_length", box_length, low=0.0, low_open=True)
    n = 6.0 * phi / math.pi
    # natural units σ = m = T = 1 (the ratios below do not depend on T)
    omega = 4.0 * math.sqrt(math.pi) * dsmc.g2_carnahan_starling(phi) * n
    nu = enskog_viscosity(phi) * 5.0 / (16.0 * math.sqrt(math.pi)) / n
    zeta = c * omega
    k = 2.0 * math.pi / box
    k_c = math.sqrt(zeta / (2.0 * nu))
    rate = 2.0 * (zeta / 2.0 - nu * k * k) / omega
    return {
        "k": k,
        "k_c": k_c,
        "L_c": 2.0 * math.pi / k_c if k_c > 0 else math.inf,
        "box_length": box,
        "stable": bool(k > k_c),
        "growth_per_collision": rate,
        "enhancement": 1.0 / (1.0 - (k_c / k) ** 2) if k > k_c else math.inf,
    }


class ShearModeRecorder:
    """An observer for :func:`granulargas.edmd.simulate`: :func:`transverse_momentum` at every
    recorded time, one row per ensemble member (``values()``: array (members, times))."""

    def __init__(self):
        self.members: list[list[float]] = []

    def __call__(self, sim, _observation):
        if len(sim.records) == 1:
            self.members.append([])
        self.members[-1].append(
            transverse_momentum(sim.positions(), sim.velocities(), sim.box_length)
        )

    def values(self) -> np.ndarray:
        return np.array(self.members, dtype=float)


def homogeneous_regime(ds, flow) -> np.ndarray:
    """Mask of the times before clustering sets in: True up to (excluding) the first time where
    the ensemble mean of ``flow`` (:class:`ShearModeRecorder` values, array (members, times))
    exceeds FLOW_MAX, that of ``s_k_min`` exceeds S_K_MAX · S_CS(0), or that of
    ``density_variance`` exceeds DENSITY_VARIANCE_MAX times its value at t = 0. For an
    equilibrium fluid the three are 1,
    S(0) and constant; the limits lie far beyond the scatter of the ensemble means (s_k_min of
    one run is a mean of three exponential variables)."""
    s0 = s0_carnahan_starling(ds.attrs["packing_fraction"])
    dv = ds.density_variance.values
    bad = (
        (np.asarray(flow).mean(axis=0) > FLOW_MAX)
        | (ds.s_k_min.values > S_K_MAX * s0)
        | (dv > DENSITY_VARIANCE_MAX * dv[0])
    )
    end = int(np.argmax(bad)) if bad.any() else bad.size
    return np.arange(bad.size) < end


def _members(ds, name) -> np.ndarray:
    key = f"{name}_member"
    return ds[key].values if key in ds else ds[name].values[None, :]


def _window(ds, name, keep) -> Measured:
    """Per member the mean of ``name`` over the times ``keep``, then the mean and standard
    error over the members."""
    return _across_members(_members(ds, name)[:, keep].mean(axis=1))


def _ratio_series(num, num_err, den, den_err=None):
    """num/den − 1 and its standard error (errors of independent estimates in quadrature)."""
    r = num / den
    rel = (num_err / num) ** 2 + (0.0 if den_err is None else (den_err / den) ** 2)
    return r - 1.0, np.abs(r) * np.sqrt(rel)


def _ratio_of_means(x, y) -> Measured:
    """mean(x)/mean(y) of two independent sets of members, with the standard error from the
    two relative errors in quadrature."""
    a, b = _across_members(x), _across_members(y)
    r = a.value / b.value
    return Measured(r, abs(r) * math.hypot(a.stderr / a.value, b.stderr / b.value))


def _fit_slopes(x, y) -> np.ndarray:
    """Least-squares slope of each row of y against x."""
    x = np.asarray(x, dtype=float)
    y = np.atleast_2d(np.asarray(y, dtype=float))
    xc = x - x.mean()
    return (y - y.mean(axis=1, keepdims=True)) @ xc / (xc @ xc)


def edmd_elastic(
    packing_fractions=(0.05, 0.1, 0.2, 0.3), n=2_000, ensemble=8, collisions=100.0, skip=5.0,
    seed=51,
):  # fmt: skip
    """Elastic gas at each φ: ``ensemble`` runs observed at t = 0, ``skip``, ``skip`` +
    collisions/3 and ``skip`` + collisions (τ_c(0); elastic: 𝒩 = t); analysed by
    :func:`analyse_elastic`."""
    from . import edmd

    out = []
    for k, phi in enumerate(packing_fractions):
        times = np.array([0.0, skip, skip + collisions / 3.0, skip + collisions])
        ds = edmd.simulate(
            n, phi, _restitution.Constant(1.0), times, seed=seed + k, ensemble=ensemble,
            progress=False,
        )  # fmt: skip
        out.append(analyse_elastic(ds))
    return out


def analyse_elastic(ds):
    """An elastic run of :func:`edmd_elastic`: the collision frequency over the window from
    its second time to its last, in units of Enskog's with the Carnahan–Starling g2 (1 if CS's
    g2 is the fluid's), Z over the same window against CS's Z, the exact equilibrium identity
    Z − 1 = 4φ g2(σ) ν/ν_E between them, and D/D0 from the slope of ⟨Δr²⟩ between the last
    two times. u = 1, so interval averages combine with weights Δt (exact)."""
    from . import edmd

    phi = float(ds.attrs["packing_fraction"])
    times = ds.t.values
    keep = np.arange(times.size) >= 2
    dt = np.diff(times, prepend=0.0)[keep]
    g2 = dsmc.g2_carnahan_starling(phi)
    z_cs = edmd.carnahan_starling_z(phi)
    z_vir, tail = virial_series_z(phi)
    freq = _members(ds, "collision_frequency")[:, keep] @ dt / dt.sum()
    z = _members(ds, "compressibility")[:, keep] @ dt / dt.sum()
    msd = _members(ds, "msd")
    return {
        "packing_fraction": phi,
        "dataset": ds,
        "g2_carnahan_starling": g2,
        "z_carnahan_starling": z_cs,
        "frequency_ratio": _across_members(freq),
        "z": _across_members(z),
        "z_ratio": _across_members(z / z_cs),
        # (Z − 1)/(4 φ g2 ν/ν_E): 1 in equilibrium whatever g(σ) is
        "virial_identity": _across_members((z - 1.0) / (4.0 * phi * g2 * freq)),
        # the exact equation of state (virial series through B10) and what it implies for ν
        "z_virial": z_vir,
        "z_virial_tail": tail,
        "z_minus_virial": _across_members(z - z_vir),
        "frequency_ratio_virial": (z_vir - 1.0) / (z_cs - 1.0),
        "D_over_D0": _across_members((msd[:, -1] - msd[:, -2]) / (6.0 * (times[-1] - times[-2]))),
        "collisions_per_particle": float(ds.collisions_per_particle.values[-1]),
    }


def haff_grid(epsilon, collisions, n_early=12, n_late=50) -> np.ndarray:
    """Times for a constant-ε run: ``n_early`` log-spaced to 𝒩 = 8 (the relaxation of a2),
    then ``n_late`` at equal steps of 𝒩 to ``collisions`` (Haff's 𝒩(t), :func:`haff_time`),
    so that the scaling state is sampled about evenly per collision."""
    early = np.geomspace(0.05, 8.0, n_early)
    late = np.linspace(8.0, collisions, n_late + 1)[1:]
    return np.concatenate([[0.0], [haff_time(epsilon, c) for c in np.concatenate([early, late])]])


def _msd_fits(ds_like_members, times, keep, theory_msd, log_slope: bool):
    """Per member the least-squares slope of ln MSD (``log_slope``) or of MSD against ln t over
    the times ``keep``; and the same fit of the theory's MSD on the same times."""
    lt = np.log(times[keep])
    m = ds_like_members[:, keep]
    y = np.log(m) if log_slope else m
    th = np.log(theory_msd[keep]) if log_slope else theory_msd[keep]
    return _across_members(_fit_slopes(lt, y)), float(_fit_slopes(lt, th)[0])


def initial_cooling(ds, theory_u, collisions=1.0) -> Measured:
    """(1 − u)/(1 − u_theory) per member at the time where 𝒩 is closest to ``collisions``: the
    energy lost in the first collisions of the equilibrium initial state, where molecular
    chaos holds, relative to the kinetic theory's."""
    i = int(np.argmin(np.abs(ds.collisions_per_particle.values - collisions)))
    return _across_members((1.0 - _members(ds, "u")[:, i]) / (1.0 - theory_u[i]))


def _shear_mode_measured(ds, pred, homog) -> dict:
    """The shear-mode indicator against :func:`shear_mode`: in a stable box its mean per
    member after three relaxation times (𝒩 >= 3/|rate|), in an unstable one the growth rate per
    collision fitted to ln(indicator) per member where the ensemble mean lies in [5, 200]
    (past the initial transient, before the flow saturates)."""
    nc = ds.collisions_per_particle.values
    fl = _members(ds, "transverse_momentum")
    out = dict(pred)
    if pred["stable"]:
        keep = homog & (nc >= 3.0 / abs(pred["growth_per_collision"]))
        out["window_collisions"] = (float(nc[keep][0]), float(nc[keep][-1])) if keep.any() else None
        out["measured_enhancement"] = (
            _across_members(fl[:, keep].mean(axis=1)) if keep.sum() else None
        )
    else:
        mean = fl.mean(axis=0)
        keep = (mean >= 5.0) & (mean <= 200.0) & (np.arange(nc.size) > 0)
        if keep.sum() >= 3:
            nm = _members(ds, "collisions_per_particle")
            out["window_collisions"] = (float(nc[keep][0]), float(nc[keep][-1]))
            out["measured_growth_per_collision"] = _across_members(
                [_fit_slopes(nm[m, keep], np.log(fl[m, keep]))[0] for m in range(fl.shape[0])]
            )
    return out


def run_edmd(n, packing_fraction, restitution, times, seed, ensemble, progress=False, **options):
    """:func:`granulargas.edmd.simulate` with the shear-mode indicator
    (:func:`transverse_momentum`, recorded by a :class:`ShearModeRecorder`) added to the
    dataset as ``transverse_momentum`` (ensemble mean) and ``transverse_momentum_member``, so
    that the dataset alone can be analysed (and stored)."""
    from . import edmd

    flow = ShearModeRecorder()
    ds = edmd.simulate(
        n, packing_fraction, restitution, times, seed=seed, ensemble=ensemble, observers=[flow],
        progress=progress, **options,
    )  # fmt: skip
    fl = flow.values()
    ds["transverse_momentum"] = ("t", fl.mean(axis=0), {"units": "1 (equipartition)"})
    ds["transverse_momentum_member"] = (("member", "t"), fl)
    return ds


def _regime_info(ds):
    homog = homogeneous_regime(ds, _members(ds, "transverse_momentum"))
    h = homog & (np.arange(ds.sizes["t"]) > 0)
    last = int(np.flatnonzero(h)[-1])
    until = {
        "t": float(ds.t.values[last]),
        "collisions_per_particle": float(ds.collisions_per_particle.values[last]),
    }
    return homog, h, last, until


def edmd_haff(
    epsilon=0.9, packing_fraction=0.05, n=5_000, ensemble=8, collisions=100.0, tc=1e-5,
    dsmc_n=50_000, dsmc_ensemble=8, seed=61, scaling_from=20.0,
):  # fmt: skip
    """Constant ε with EDMD to ``collisions`` per particle (:func:`haff_grid`), and DSMC at the
    same ε and times as the reference for a2; analysed by :func:`analyse_haff`."""
    eps = _checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    model = _restitution.Constant(eps)
    times = haff_grid(eps, collisions)
    ds = run_edmd(n, packing_fraction, model, times, seed, ensemble, tc=tc)
    ref = dsmc.simulate(
        dsmc_n, model, times, seed=seed, ensemble=dsmc_ensemble, packing_fraction=packing_fraction,
        progress=False,
    )  # fmt: skip
    return analyse_haff(ds, ref, scaling_from)


def analyse_haff(ds, ref, scaling_from=20.0):
    """Constant ε: EDMD ``ds`` (from :func:`run_edmd`) against DSMC ``ref`` (same times) and the
    kinetic theory (constant model). Every comparison uses only the homogeneous regime
    (:func:`homogeneous_regime`); the scaling state is its part with 𝒩 >= ``scaling_from``.
    Returns a dict: the datasets, the theory and its MSD, the end of the regime, u/u_theory − 1
    (largest deviation, relative and in standard errors, and at the last homogeneous time), a2
    and a3 of the scaling state from EDMD and DSMC, the collision frequency (units of Enskog's
    for a Maxwellian) against the theory's R(a2) = 1 − a2/16 + …, the cooling per collision
    −d ln u/d𝒩 (per member, the slope of ln u against 𝒩) against the theory's
    (2/3)(8π)^{-1/2} μ2/R, the largest fraction of collisions the TC model made elastic, and
    the MSD growth dMSD/d ln t over the last half (in 𝒩) of the scaling state against DSMC's
    and the theory's (the same fit on the same times)."""
    eps = float(ds.attrs["epsilon"])
    times = ds.t.values
    th = kinetics.solve(t=times, model="constant", epsilon=eps)
    homog, h, last, until = _regime_info(ds)
    nc = ds.collisions_per_particle.values
    scaling = h & (nc >= scaling_from)
    if scaling.sum() < 3:
        raise ValueError(
            f"the homogeneous regime ends at 𝒩 = {until['collisions_per_particle']:.1f}, before "
            f"a scaling state from 𝒩 = {scaling_from} could be sampled"
        )
    ru, eu = _ratio_series(ds.u.values, ds.u_stderr.values, th.u)
    nm = _members(ds, "collisions_per_particle")[:, scaling]
    lu = np.log(_members(ds, "u")[:, scaling])
    per = [-_fit_slopes(nm[m], lu[m])[0] for m in range(nm.shape[0])]
    a2_th = float(th.a2[-1])
    rate_th = 2.0 / 3.0 * th.mu2[-1] / math.sqrt(8.0 * math.pi) / moments.frequency_ratio(a2_th)
    late = scaling & (nc >= 0.5 * (scaling_from + nc[last]))
    th_msd = diffusion.msd(th)
    msd = _members(ds, "msd")
    slope, slope_th = _msd_fits(msd, times, late, th_msd, log_slope=False)
    _, slope_paper = _msd_fits(msd, times, late, diffusion.msd_constant(times, eps), False)
    slope_dsmc, _ = _msd_fits(_members(ref, "msd"), times, late, th_msd, log_slope=False)
    gamma0 = (1.0 - eps * eps) / 6.0
    phi = float(ds.attrs["packing_fraction"])
    box = (ds.attrs["n_particles"] * math.pi / (6.0 * phi)) ** (1.0 / 3.0)
    return {
        "epsilon": eps,
        "packing_fraction": phi,
        "n_particles": int(ds.attrs["n_particles"]),
        "ensemble": int(ds.attrs["ensemble"]),
        "dataset": ds,
        "dsmc": ref,
        "theory": th,
        "theory_msd": th_msd,
        "homogeneous": homog,
        "homogeneous_until": until,
        "clustering_seen": bool(not homog.all()),
        "scaling_from": scaling_from,
        "u_rel_max": float(np.max(np.abs(ru[h]))),
        "u_z_max": float(np.max(np.abs(ru[h] / eu[h]))),
        "u_ratio_last": Measured(float(ru[last] + 1.0), float(eu[last])),
        "u_last": float(ds.u.values[last]),
        "a2": _window(ds, "a2", scaling),
        "a3": _window(ds, "a3", scaling),
        "a2_dsmc": _window(ref, "a2", scaling),
        "a3_dsmc": _window(ref, "a3", scaling),
        "a2_first_sonine": float(moments.haff_a2(eps)),
        "a2_theory": a2_th,
        "collision_frequency": _window(ds, "collision_frequency", scaling),
        "collision_frequency_theory": float(moments.frequency_ratio(a2_th)),
        "cooling_per_collision": _across_members(per),
        "cooling_per_collision_theory": float(rate_th),
        "tc_elastic_fraction": float(np.nanmax(ds.tc_elastic_fraction.values)),
        "initial_cooling": initial_cooling(ds, th.u),
        "shear_mode": _shear_mode_measured(ds, shear_mode(rate_th, phi, box), homog),
        "msd_window": (float(times[late][0]), float(times[late][-1])),
        "msd_log_slope": slope,
        "msd_log_slope_dsmc": slope_dsmc,
        "msd_log_slope_theory": slope_th,
        "msd_log_slope_paper": slope_paper,
        # t → ∞: dMSD/d ln t → 6 t D = 12/((1 + ε) γ0) for a Maxwellian (msd_constant)
        "msd_log_slope_asymptotic_paper": 12.0 / ((1.0 + eps) * gamma0),
    }


def edmd_viscoelastic(
    delta=0.1, packing_fraction=0.05, n=5_000, ensemble=8, t_max=1e4, dsmc_n=50_000,
    dsmc_ensemble=8, seed=71,
):  # fmt: skip
    """Viscoelastic spheres (exact ε) with EDMD and DSMC on one log grid to ``t_max``; analysed
    by :func:`analyse_viscoelastic`."""
    model = _restitution.Viscoelastic(delta)
    times = dsmc.log_times(t_max, 48, t_min=0.05)
    ds = run_edmd(n, packing_fraction, model, times, seed, ensemble)
    ref = dsmc.simulate(
        dsmc_n, model, times, seed=seed, ensemble=dsmc_ensemble, packing_fraction=packing_fraction,
        progress=False,
    )  # fmt: skip
    return analyse_viscoelastic(ds, ref)


def analyse_viscoelastic(ds, ref):
    """Viscoelastic: EDMD ``ds`` against DSMC ``ref`` (same times) and
    ``kinetics.solve(model="full")``, in the homogeneous regime (:func:`homogeneous_regime`).
    Returns a dict: the datasets, the theory and its MSD, the end of the regime; u and a2
    against DSMC and the theory (largest deviation, relative or absolute and in standard
    errors; u at the end of the regime); the collision frequency (units of Enskog's) over the
    last decade of the regime; ⟨Δr²⟩ against the theory's and DSMC's (increments from
    t = 100 τ_c(0) to the end of the regime, so that the ballistic offset cancels); and the
    local exponent d ln MSD/d ln t fitted over the last decade of the regime, per member,
    against the same fit of the theory's and of DSMC's MSD (t → ∞: 1/6)."""
    delta = float(ds.attrs["delta"])
    times = ds.t.values
    th = kinetics.solve(delta, times, "full")
    th_msd = diffusion.msd(th)
    homog, h, last, until = _regime_info(ds)
    t_last = times[last]
    row = {
        "delta": delta,
        "packing_fraction": float(ds.attrs["packing_fraction"]),
        "n_particles": int(ds.attrs["n_particles"]),
        "ensemble": int(ds.attrs["ensemble"]),
        "dataset": ds,
        "dsmc": ref,
        "theory": th,
        "theory_msd": th_msd,
        "homogeneous": homog,
        "homogeneous_until": until,
        "clustering_seen": bool(not homog.all()),
        "u_last": float(ds.u.values[last]),
        "initial_cooling": initial_cooling(ds, th.u),
    }
    u, ue = ds.u.values, ds.u_stderr.values
    for name, other, other_err in (
        ("dsmc", ref.u.values, ref.u_stderr.values),
        ("full", th.u, None),
    ):
        r, e = _ratio_series(u, ue, other, other_err)
        row[f"u_vs_{name}_rel_max"] = float(np.max(np.abs(r[h])))
        row[f"u_vs_{name}_z_max"] = float(np.max(np.abs(r[h] / e[h])))
        row[f"u_vs_{name}_last"] = Measured(float(r[last] + 1.0), float(e[last]))
    a2, a2e = ds.a2.values, ds.a2_stderr.values
    for name, other, other_err in (
        ("dsmc", ref.a2.values, ref.a2_stderr.values),
        ("full", th.a2, np.zeros_like(th.a2)),
    ):
        d = a2 - other
        e = np.hypot(a2e, other_err)
        row[f"a2_vs_{name}_abs_max"] = float(np.max(np.abs(d[h])))
        row[f"a2_vs_{name}_z_max"] = float(np.max(np.abs(d[h] / e[h])))
    row["a3_abs_max"] = float(np.max(np.abs(ds.a3.values[h])))
    late = h & (times >= t_last / 10.0)
    row["collision_frequency_late"] = _window(ds, "collision_frequency", late)
    a = int(np.argmin(np.abs(times - 100.0)))
    if times[a] < t_last:
        inc = _members(ds, "msd")[:, last] - _members(ds, "msd")[:, a]
        inc_dsmc = _members(ref, "msd")[:, last] - _members(ref, "msd")[:, a]
        row["msd_increment_window"] = (float(times[a]), float(t_last))
        row["msd_ratio_full"] = _across_members(inc / (th_msd[last] - th_msd[a]))
        row["msd_ratio_dsmc"] = _ratio_of_means(inc, inc_dsmc)
        row["msd_ratio_dsmc_full"] = _across_members(inc_dsmc / (th_msd[last] - th_msd[a]))
    slope, slope_th = _msd_fits(_members(ds, "msd"), times, late, th_msd, log_slope=True)
    slope_dsmc, _ = _msd_fits(_members(ref, "msd"), times, late, th_msd, log_slope=True)
    row["msd_window"] = (float(times[late][0]), float(times[late][-1]))
    row["msd_exponent"] = slope
    row["msd_exponent_full"] = slope_th
    row["msd_exponent_dsmc"] = slope_dsmc
    return row


def local_msd_slopes(times, msd_members, log_msd: bool, step: int = 3):
    """Slopes between the times i and i + ``step`` (i > 0), per member: d ln MSD/d ln t
    (``log_msd``) or dMSD/d ln t; returns the geometric-mean times, the member means and their
    standard errors (NaN with one member)."""
    t = np.asarray(times, dtype=float)
    m = np.atleast_2d(np.asarray(msd_members, dtype=float))
    i = np.arange(1, t.size - step)
    j = i + step
    if log_msd:
        s = np.log(m[:, j] / m[:, i]) / np.log(t[j] / t[i])
    else:
        s = (m[:, j] - m[:, i]) / np.log(t[j] / t[i])
    err = s.std(axis=0, ddof=1) / math.sqrt(s.shape[0]) if s.shape[0] > 1 else np.nan * s[0]
    return np.sqrt(t[i] * t[j]), s.mean(axis=0), err


def plot_edmd_elastic(rows, path=None):
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    phi = [r["packing_fraction"] for r in rows]
    for ax, key, label in (
        (axes[0], "frequency_ratio", "collision frequency / Enskog (CS g2)"),
        (axes[1], "z_ratio", "Z / Z_CS"),
        (axes[2], "D_over_D0", "D / D0 (Enskog, first Sonine)"),
    ):
        ax.errorbar(
            phi, [r[key].value for r in rows], yerr=[r[key].stderr for r in rows], fmt="ko",
            capsize=3,
        )  # fmt: skip
        ax.axhline(1.0, color="C1")
        if key != "D_over_D0":
            ax.axhspan(0.99, 1.01, color="C1", alpha=0.15, label="±1 %")
            vir = [
                r["frequency_ratio_virial"] if key == "frequency_ratio"
                else r["z_virial"] / r["z_carnahan_starling"]
                for r in rows
            ]  # fmt: skip
            ax.plot(phi, vir, "C2x-", label="virial series through B10")
            ax.legend()
        ax.set_xlabel("packing fraction φ")
        ax.set_ylabel(label)
    ds = rows[0]["dataset"]
    fig.suptitle(
        f"Elastic EDMD, N = {ds.attrs['n_particles']}, {ds.attrs['ensemble']} runs per φ "
        "(error bars: standard errors)"
    )
    return _finish(fig, path)


def _mark_regime(ax, row, x):
    h = row["homogeneous"]
    if not h.all():
        ax.axvspan(x[np.argmin(h)], x[-1], color="0.85", zorder=0, label="clustering")


def plot_edmd_haff(row, path=None):
    plt = _plt()
    ds, ref, th = row["dataset"], row["dsmc"], row["theory"]
    t = ds.t.values
    nc = ds.collisions_per_particle.values
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.4))
    ax = axes[0, 0]
    ax.errorbar(t[1:], ds.u.values[1:] / th.u[1:], yerr=ds.u_stderr.values[1:] / th.u[1:],
                fmt="ko", ms=3, label="EDMD")  # fmt: skip
    ax.errorbar(t[1:], ref.u.values[1:] / th.u[1:], yerr=ref.u_stderr.values[1:] / th.u[1:],
                fmt="s", color="C0", ms=3, label="DSMC")  # fmt: skip
    ax.axhline(1.0, color="C1", label="kinetic theory (constant ε)")
    _mark_regime(ax, row, t)
    ax.set_xscale("log")
    ax.set_xlabel("t / τ_c(0)")
    ax.set_ylabel(r"$u\ /\ u_{\rm theory}$")
    plotting.legend(ax, frameon=True)
    ax = axes[0, 1]
    ax.errorbar(nc[1:], ds.a2.values[1:], yerr=ds.a2_stderr.values[1:], fmt="ko", ms=3,
                label="EDMD")  # fmt: skip
    ax.errorbar(ref.collisions_per_particle.values[1:], ref.a2.values[1:],
                yerr=ref.a2_stderr.values[1:], fmt="s", color="C0", ms=3, label="DSMC")  # fmt: skip
    ax.plot(th.collisions_per_particle, th.a2, "C1-", label="kinetic theory")
    ax.axhline(row["a2_first_sonine"], color="C1", ls=":", label="first Sonine")
    _mark_regime(ax, row, nc)
    ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
    ax.set_ylabel(r"$a_2$")
    plotting.legend(ax, frameon=True)
    ax = axes[1, 0]
    s0 = s0_carnahan_starling(row["packing_fraction"])
    ax.plot(nc, ds.transverse_momentum.values, "C3-", label="transverse momentum at 2π/L")
    ax.plot(nc, ds.s_k_min.values / s0, "C2-", label="S(2π/L) / S_CS(0)")
    ax.plot(nc, ds.density_variance.values / ds.density_variance.values[0], "C4-",
            label="count variance (4σ grid) / initial")  # fmt: skip
    sm = row["shear_mode"]
    if sm["stable"]:
        ax.axhline(sm["enhancement"], color="C3", ls="--", lw=0.8,
                   label="linear hydrodynamics (stable box)")  # fmt: skip
    elif sm.get("window_collisions"):
        n0 = sm["window_collisions"][0]
        i0 = int(np.argmin(np.abs(nc - n0)))
        f0 = ds.transverse_momentum.values[i0]
        ax.plot(nc[i0:], f0 * np.exp(sm["growth_per_collision"] * (nc[i0:] - n0)), "C3--",
                lw=0.8, label="linear hydrodynamics: growth rate")  # fmt: skip
    ax.axhline(FLOW_MAX, color="C3", ls=":", label="limit of the homogeneous regime: momentum")
    ax.axhline(S_K_MAX, color="C2", ls=":", label="limit of the homogeneous regime: S(k)")
    ax.set_yscale("log")
    _mark_regime(ax, row, nc)
    ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
    ax.set_ylabel("clustering indicators (ensemble means)")
    plotting.legend(ax, frameon=True)
    ax = axes[1, 1]
    for members, fmt, label in ((_members(ds, "msd"), "ko", "EDMD"),
                                (_members(ref, "msd"), "s", "DSMC")):  # fmt: skip
        tm, s, e = local_msd_slopes(t, members, log_msd=False)
        ax.errorbar(tm, s, yerr=e, fmt=fmt, ms=3, label=label)
    tm, s, _ = local_msd_slopes(t, row["theory_msd"], log_msd=False)
    ax.plot(tm, s, "C1-", label="kinetic theory (diffusion.msd)")
    tm, s, _ = local_msd_slopes(t, diffusion.msd_constant(t, row["epsilon"]), log_msd=False)
    ax.plot(tm, s, "C1--", label="Maxwellian (msd_constant)")
    ax.axhline(row["msd_log_slope_asymptotic_paper"], color="C1", ls=":",
               label="t → ∞: 12/((1+ε)γ0)")  # fmt: skip
    _mark_regime(ax, row, t)
    ax.set_xscale("log")
    ax.set_xlabel("t / τ_c(0)")
    ax.set_ylabel(r"d⟨Δr²⟩/d ln t  (units $D_0\,\tau_c(0)$)")
    plotting.legend(ax, frameon=True)
    fig.suptitle(
        f"Constant ε = {row['epsilon']}, φ = {row['packing_fraction']}: EDMD N = "
        f"{ds.attrs['n_particles']} × {ds.attrs['ensemble']}, DSMC N = "
        f"{ref.attrs['n_particles']} × {ref.attrs['ensemble']} (error bars: standard errors)"
    )
    return _finish(fig, path)


def plot_edmd_viscoelastic(row, path=None):
    plt = _plt()
    ds, ref, th = row["dataset"], row["dsmc"], row["theory"]
    t = ds.t.values
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6))
    ax = axes[0]
    for d, fmt, label in ((ds, "ko", "EDMD"), (ref, "s", "DSMC")):
        ax.errorbar(t[1:], d.u.values[1:] / th.u[1:], yerr=d.u_stderr.values[1:] / th.u[1:],
                    fmt=fmt, ms=3, label=label)  # fmt: skip
    ax.axhline(1.0, color="C1", label='theory, model="full"')
    ax.set_ylabel(r"$u\ /\ u_{\rm full}$")
    ax = axes[1]
    for d, fmt, label in ((ds, "ko", "EDMD"), (ref, "s", "DSMC")):
        ax.errorbar(t[1:], d.a2.values[1:], yerr=d.a2_stderr.values[1:], fmt=fmt, ms=3,
                    label=label)  # fmt: skip
    ax.plot(t[1:], th.a2[1:], "C1-", label='theory, model="full"')
    ax.axhline(0, color="0.7", lw=0.5)
    ax.set_ylabel(r"$a_2$")
    ax = axes[2]
    for members, fmt, label in ((_members(ds, "msd"), "ko", "EDMD"),
                                (_members(ref, "msd"), "s", "DSMC")):  # fmt: skip
        tm, s, e = local_msd_slopes(t, members, log_msd=True)
        ax.errorbar(tm, s, yerr=e, fmt=fmt, ms=3, label=label)
    tm, s, _ = local_msd_slopes(t, row["theory_msd"], log_msd=True)
    ax.plot(tm, s, "C1-", label="theory (diffusion.msd, full)")
    ax.axhline(1.0 / 6.0, color="C1", ls=":", label="t → ∞: 1/6")
    ax.set_ylabel("d ln⟨Δr²⟩ / d ln t")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
        _mark_regime(ax, row, t)
        plotting.legend(ax, frameon=True)
    fig.suptitle(
        f"δ = {row['delta']}, φ = {row['packing_fraction']}: EDMD N = "
        f"{ds.attrs['n_particles']} × {ds.attrs['ensemble']}, DSMC N = "
        f"{ref.attrs['n_particles']} × {ref.attrs['ensemble']} (error bars: standard errors)"
    )
    return _finish(fig, path)


def plot_edmd_msd(haff_row, visco_rows, path=None):
    """⟨Δr²⟩: t^{1/6} (viscoelastic, log–log) against log t (constant ε, linear in ln t)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    ax = axes[0]
    for k, r in enumerate(visco_rows):
        t = r["dataset"].t.values[1:]
        m = r["dataset"].msd.values[1:]
        e = r["dataset"].msd_stderr.values[1:]
        c = f"C{k}"
        ax.errorbar(t, m, yerr=e, fmt="o", color=c, ms=3, label=f"EDMD δ = {r['delta']}")
        ax.plot(t, r["theory_msd"][1:], "-", color=c)
        ax.plot(t, r["dsmc"].msd.values[1:], ":", color=c)
        t_ref = t[-1]
        ax.plot(t, r["theory_msd"][-1] * (t / t_ref) ** (1.0 / 6.0), "--", color=c, lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
    ax.set_ylabel(r"⟨Δr²⟩ / ($D_0\,\tau_c(0)$)")
    ax.set_title(r"viscoelastic: ⟨Δr²⟩ → $t^{1/6}$")
    plotting.legend(
        ax,
        plotting.style_handle('theory, model="full"'),
        plotting.style_handle("DSMC", ls=":"),
        plotting.style_handle(r"$\propto t^{1/6}$", ls="--", lw=0.8),
        title="colour: δ", title_fontsize=plotting.LEGEND_FONTSIZE,
    )  # fmt: skip
    ax = axes[1]
    r = haff_row
    t = r["dataset"].t.values[1:]
    ax.errorbar(t, r["dataset"].msd.values[1:], yerr=r["dataset"].msd_stderr.values[1:],
                fmt="ko", ms=3, label=f"EDMD ε = {r['epsilon']}")  # fmt: skip
    ax.plot(t, r["dsmc"].msd.values[1:], "C0:", label="DSMC")
    ax.plot(t, r["theory_msd"][1:], "C1-", label="kinetic theory (diffusion.msd)")
    ax.plot(t, diffusion.msd_constant(t, r["epsilon"]), "C1--", label="Maxwellian ∝ ln(1 + γ0 t)")
    _mark_regime(ax, r, r["dataset"].t.values)
    ax.set_xscale("log")
    ax.set_xlabel(r"$t\ /\ \tau_c(0)$  (log scale: ln t growth is a straight line)")
    ax.set_ylabel(r"⟨Δr²⟩ / ($D_0\,\tau_c(0)$)")
    ax.set_title("constant ε: ⟨Δr²⟩ ∝ ln t")
    plotting.legend(ax)
    return _finish(fig, path)


_BULKY = ("dataset", "dsmc", "theory", "theory_msd", "homogeneous")


def _clean(x):
    """JSON-ready copy: Measured as {value, stderr}, datasets and arrays left out."""
    if isinstance(x, Measured):
        return {"value": x.value, "stderr": x.stderr}
    if isinstance(x, dict):
        return {k: _clean(y) for k, y in x.items() if k not in _BULKY}
    if isinstance(x, (list, tuple)):
        return [_clean(y) for y in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x


def _edmd_runs(scale):
    sc = EDMD_SCALES[scale]
    n_el, ens_el, c_el = sc["elastic"]
    n_d, ens_d = sc["dsmc"]
    elastic = edmd_elastic(n=n_el, ensemble=ens_el, collisions=c_el)
    haff_rows = [
        edmd_haff(n=n, ensemble=ens, collisions=c, dsmc_n=n_d, dsmc_ensemble=ens_d, seed=61 + k)
        for k, (n, ens, c) in enumerate(sc["haff"])
    ]
    n_v, ens_v, t_v = sc["visco"]
    kw = {"n": n_v, "ensemble": ens_v, "t_max": t_v, "dsmc_n": n_d, "dsmc_ensemble": ens_d}
    visco = [
        edmd_viscoelastic(delta=d, seed=71 + k, **kw) for k, d in enumerate(sc["visco_deltas"])
    ]
    return elastic, haff_rows, visco


def _shear_cell(r) -> str:
    m = r["shear_mode"]
    if m["stable"]:
        got = m.get("measured_enhancement")
        return f"stable: {got:.2f} (predicted {m['enhancement']:.2f})" if got else "stable"
    got = m.get("measured_growth_per_collision")
    g = f"{got:.4f}" if got else "–"
    return f"unstable: grows {g} per collision (predicted {m['growth_per_collision']:.4f})"


def _relative(m: Measured, ref: float) -> str:
    return f"{m.value / ref:.4f} ± {m.stderr / ref:.4f}"


def _haff_table(rows) -> list[str]:
    """Constant ε: one column per run (box size)."""
    r0 = rows[0]
    table = [
        ("homogeneous until: t, 𝒩", lambda r: f"{r['homogeneous_until']['t']:.4g}, "
         f"{r['homogeneous_until']['collisions_per_particle']:.1f}"),
        ("clustering (or vortices) after it", lambda r: "yes" if r["clustering_seen"] else "no"),
        ("u at the end of the regime", lambda r: f"{r['u_last']:.2e}"),
        (f"shear mode at k = 2π/L (L_c = {r0['shear_mode']['L_c']:.1f} σ)", _shear_cell),
        ("(1 − u)/(1 − u_theory) at 𝒩 = 1", lambda r: f"{r['initial_cooling']:.4f}"),
        ("u/u_theory at the end of the regime", lambda r: f"{r['u_ratio_last']:.4f}"),
        (r"max \|u/u_theory − 1\| in the regime",
         lambda r: f"{r['u_rel_max']:.2e} ({r['u_z_max']:.0f} σ)"),
        (f"−d ln u/d𝒩: EDMD / theory ({r0['cooling_per_collision_theory']:.5f})",
         lambda r: _relative(r["cooling_per_collision"], r["cooling_per_collision_theory"])),
        ("collision frequency / Enskog's: EDMD / theory "
         f"R(a2) = {r0['collision_frequency_theory']:.4f}",
         lambda r: _relative(r["collision_frequency"], r["collision_frequency_theory"])),
        (f"a2 (scaling state): EDMD (first Sonine {r0['a2_first_sonine']:.5f})",
         lambda r: f"{r['a2']:.5f}"),
        ("a2 (scaling state): DSMC, same 𝒩 window", lambda r: f"{r['a2_dsmc']:.5f}"),
        ("a3 (scaling state): EDMD / DSMC", lambda r: f"{r['a3']:.5f} / {r['a3_dsmc']:.5f}"),
        ("dMSD/d ln t: fit window t",
         lambda r: f"{r['msd_window'][0]:.3g}–{r['msd_window'][1]:.3g}"),
        ("dMSD/d ln t: EDMD", lambda r: f"{r['msd_log_slope']:.1f}"),
        ("dMSD/d ln t: DSMC", lambda r: f"{r['msd_log_slope_dsmc']:.1f}"),
        ("dMSD/d ln t: theory (diffusion.msd)", lambda r: f"{r['msd_log_slope_theory']:.1f}"),
        ("dMSD/d ln t: Maxwellian (msd_constant); t → ∞: "
         f"{r0['msd_log_slope_asymptotic_paper']:.1f}",
         lambda r: f"{r['msd_log_slope_paper']:.1f}"),
        ("TC-model elastic fraction (largest)", lambda r: f"{r['tc_elastic_fraction']:.1e}"),
    ]  # fmt: skip
    head = " | ".join(
        f"N = {r['n_particles']} × {r['ensemble']}, L = {r['shear_mode']['box_length']:.0f} σ"
        for r in rows
    )
    lines = [
        f"| ε = {r0['epsilon']}, φ = {r0['packing_fraction']} | {head} |",
        "|---" * (len(rows) + 1) + "|",
    ]
    lines += [f"| {label} | " + " | ".join(f(r) for r in rows) + " |" for label, f in table]
    return lines


def _edmd_markdown(scale, elastic, haff_rows, visco) -> str:
    sc = EDMD_SCALES[scale]
    e0 = elastic[0]["dataset"].attrs
    vd = visco[0]["dataset"].attrs
    lines = [
        f"Scale `{scale}`: elastic N = {e0['n_particles']} × {e0['ensemble']} runs per φ, "
        f"{sc['elastic'][2]:g} collisions per particle each; viscoelastic N = "
        f"{vd['n_particles']} × {vd['ensemble']}; DSMC references N = {sc['dsmc'][0]} × "
        f"{sc['dsmc'][1]}. Errors: standard errors over the runs.",
        "",
        "| φ | ν / ν_Enskog(CS g2) | same from the virial series | Z | Z_CS | Z / Z_CS "
        "| Z, virial series to B10 (tail bound) | (Z − 1)/(4φ g2 ν/ν_E) | D / D0 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in elastic:
        lines.append(
            f"| {r['packing_fraction']} | {r['frequency_ratio']:.5f} | "
            f"{r['frequency_ratio_virial']:.5f} | {r['z']:.5f} | {r['z_carnahan_starling']:.5f} "
            f"| {r['z_ratio']:.5f} | {r['z_virial']:.5f} ({r['z_virial_tail']:.0e}) | "
            f"{r['virial_identity']:.5f} | {r['D_over_D0']:.4f} |"
        )
    lines += ["", *_haff_table(haff_rows), ""]
    lines += [
        "| δ | homogeneous until (t, 𝒩) | (1 − u)/(1 − u_full) at 𝒩 = 1 | u/u_DSMC (end) "
        r"| max dev. u vs DSMC | u/u_full (end) | max dev. u vs full | max \|Δa2\| vs DSMC "
        "| vs full | ν/ν_E (last decade) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in visco:
        hu = r["homogeneous_until"]
        lines.append(
            f"| {r['delta']} | {hu['t']:.3g}, {hu['collisions_per_particle']:.0f}"
            f"{' (clustering after)' if r['clustering_seen'] else ''} | "
            f"{r['initial_cooling']:.4f} | "
            f"{r['u_vs_dsmc_last']:.4f} | {r['u_vs_dsmc_rel_max']:.2e} "
            f"({r['u_vs_dsmc_z_max']:.1f} σ) | {r['u_vs_full_last']:.4f} | "
            f"{r['u_vs_full_rel_max']:.2e} ({r['u_vs_full_z_max']:.1f} σ) | "
            f"{r['a2_vs_dsmc_abs_max']:.4f} ({r['a2_vs_dsmc_z_max']:.1f} σ) | "
            f"{r['a2_vs_full_abs_max']:.4f} ({r['a2_vs_full_z_max']:.1f} σ) | "
            f"{r['collision_frequency_late']:.4f} |"
        )
    lines += [
        "",
        "| δ | fit window t | d ln MSD/d ln t: EDMD | DSMC | theory (full) | t → ∞ "
        "| ΔMSD (t = 100 to end) EDMD/theory | EDMD/DSMC | DSMC/theory |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in visco:
        w = r["msd_window"]
        ratios = " | ".join(
            f"{r[k]:.4f}" if k in r else "–"
            for k in ("msd_ratio_full", "msd_ratio_dsmc", "msd_ratio_dsmc_full")
        )
        lines.append(
            f"| {r['delta']} | {w[0]:.3g}–{w[1]:.3g} | {r['msd_exponent']:.4f} | "
            f"{r['msd_exponent_dsmc']:.4f} | {r['msd_exponent_full']:.4f} | 1/6 | {ratios} |"
        )
    return "\n".join(lines) + "\n"


def report_edmd(out_dir, scale="small"):
    """Run :func:`edmd_elastic`, :func:`edmd_haff` and :func:`edmd_viscoelastic` at ``scale``
    (:data:`EDMD_SCALES`) and write figures, ``edmd.json`` and ``edmd.md`` into ``out_dir``
    (:func:`write_edmd_report`). Returns the path of ``edmd.md``."""
    _checks.choice("scale", scale, tuple(EDMD_SCALES))
    return write_edmd_report(out_dir, scale, *_edmd_runs(scale))


def write_edmd_report(out_dir, scale, elastic, haff_rows, visco):
    """Figures, ``edmd.json`` and ``edmd.md`` from analysed runs (the rows of
    :func:`analyse_elastic`, :func:`analyse_haff`, :func:`analyse_viscoelastic`)."""
    import json
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plot_edmd_elastic(elastic, out / "edmd_elastic.png")
    for r in haff_rows:
        plot_edmd_haff(r, out / f"edmd_haff_N{r['n_particles']}.png")
    for r in visco:
        plot_edmd_viscoelastic(r, out / f"edmd_delta_{r['delta']}.png")
    plot_edmd_msd(haff_rows[0], visco, out / "edmd_msd.png")
    data = {
        "scale": scale,
        "sizes": EDMD_SCALES.get(scale),
        "elastic": _clean(elastic),
        "haff": _clean(haff_rows),
        "viscoelastic": _clean(visco),
        "thresholds": {
            "flow_max": FLOW_MAX,
            "s_k_max_over_s0": S_K_MAX,
            "density_variance_max_over_initial": DENSITY_VARIANCE_MAX,
        },
        "attrs": {
            "elastic": {k: str(x) for k, x in elastic[0]["dataset"].attrs.items()},
            "haff": [{k: str(x) for k, x in r["dataset"].attrs.items()} for r in haff_rows],
            "viscoelastic": [{k: str(x) for k, x in r["dataset"].attrs.items()} for r in visco],
        },
    }
    (out / "edmd.json").write_text(json.dumps(data, indent=1, default=str))
    path = out / "edmd.md"
    path.write_text(_edmd_markdown(scale, elastic, haff_rows, visco))
    return path
