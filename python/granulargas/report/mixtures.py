"""The report's part on granular mixtures: the species temperatures of binary mixtures in DSMC
against the kinetic theory — the scaling state of constant-α binaries (the Maxwellian
approximation of Garzó & Dufty and its first Sonine correction) and T1/T2(t) of a
viscoelastic binary of two sizes of one material, whose non-equipartition grows and then
fades as the gas cools (:mod:`granulargas.analysis.mixture_validation`).

Layer 5 (report).
"""

from __future__ import annotations

import numpy as np

from granulargas.analysis import mixture_validation as mv
from granulargas.analysis.common import pyplot
from granulargas.analysis.scales import MIXTURES
from granulargas.report.tables import markdown
from granulargas.theory import mixture as mixture_theory
from granulargas.theory import mixture_sonine

#: The mass ratios of the theory's curves in the constant-α figure.
CURVE_MASSES = np.geomspace(1.0, 10.0, 25)


def _constant_runs(ctx) -> list[mv.ConstantCase]:
    n, members = MIXTURES[ctx.scale]["constant"]
    cases = []
    for k, (m, s, a) in enumerate(mv.CASES):
        params = {
            "engine": "dsmc",
            "mixture": mv.binary(m, s, a).to_dict(),
            "n": n,
            "ensemble": members,
            "times": mv.constant_times(a).tolist(),
            "seed": 10 + k,
        }
        ds = ctx.dataset("mixture_constant", params, lambda m=m, s=s, a=a, k=k: mv.constant_run(
            m, s, a, (n, members), seed=10 + k))  # fmt: skip
        cases.append(mv.constant_of(ds))
    return cases


def _visco_run(ctx) -> mv.ViscoBinary:
    n, members = MIXTURES[ctx.scale]["viscoelastic"]
    params = {"engine": "dsmc", "mixture": mv.viscoelastic_mixture().to_dict(), "n": n,
              "ensemble": members, "times": mv.visco_times().tolist(), "seed": 1}  # fmt: skip
    ds = ctx.dataset("mixture_viscoelastic", params,
                     lambda: mv.viscoelastic_run((n, members), seed=1))  # fmt: skip
    return mv.visco_of(ds)


def _edmd_run(ctx, cases) -> mv.EdmdCase:
    n, members = MIXTURES[ctx.scale]["edmd"]
    params = {"engine": "edmd", "mixture": mv.binary(*mv.EDMD_CASE).to_dict(), "n": n,
              "ensemble": members, "packing_fraction": mv.EDMD_PHI,
              "times": mv.constant_times(mv.EDMD_CASE[2]).tolist(), "seed": 30}  # fmt: skip
    ds = ctx.dataset(
        "mixture_edmd", params, lambda: mv.edmd_run((n, members), mv.EDMD_PHI, seed=30)
    )
    return mv.edmd_of(ds, cases[mv.CASES.index(mv.EDMD_CASE)])


def _constant_figure(ctx, cases) -> str:
    plt = pyplot()
    alphas = sorted({c.alpha for c in cases}, reverse=True)
    fig, axes = plt.subplots(1, len(alphas), figsize=(10, 3.8), sharey=True)
    for ax, alpha in zip(np.atleast_1d(axes), alphas, strict=True):
        for s, color in ((1.0, "C0"), (2.0, "C1")):
            maxw, son = [], []
            for m in CURVE_MASSES:
                mix = mv.binary(m, s, alpha)
                r = mixture_theory.temperature_ratios(mix)
                maxw.append(r[0] / r[1])
                st = mixture_sonine.scaling_state(mix)
                son.append(st.ratios[0] / st.ratios[1])
            ax.plot(CURVE_MASSES, maxw, color=color, label=f"Maxwellian, σ1/σ2 = {s:g}")
            ax.plot(CURVE_MASSES, son, color=color, ls="--", label=f"Sonine, σ1/σ2 = {s:g}")
            own = [c for c in cases if c.alpha == alpha and c.diameter_ratio == s]
            ax.errorbar([c.mass_ratio for c in own], [c.ratio.value for c in own],
                        yerr=[c.ratio.stderr for c in own], fmt="o", color=color, ms=4,
                        label=f"DSMC, σ1/σ2 = {s:g}")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("m1/m2")
        ax.set_title(f"α = {alpha:g}, x1 = {mv.X1:g}", fontsize=9)
    first = np.atleast_1d(axes)[0]
    first.set_ylabel("T1/T2 (scaling state)")
    # one legend for both panels (their lines are styled alike)
    fig.legend(*first.get_legend_handles_labels(), loc="upper center", ncol=3, fontsize=8,
               bbox_to_anchor=(0.5, 0.02))  # fmt: skip
    return ctx.figure(fig, "mixtures_constant")


def _visco_figure(ctx, v: mv.ViscoBinary) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    t = v.t[1:]
    ax.errorbar(t, v.ratio[1:], yerr=v.ratio_stderr[1:], fmt="o", ms=3, color="C0",
                label="DSMC")  # fmt: skip
    dense = np.geomspace(t[0], t[-1], 200)
    sol = mixture_theory.solve(v.mixture, np.concatenate([[0.0], dense]))
    ax.plot(dense, sol.u_species[1:, 0] / sol.u_species[1:, 1], color="k",
            label="theory (Maxwellian)")  # fmt: skip
    son = mixture_sonine.solve(v.mixture, np.concatenate([[0.0], dense]))
    ax.plot(dense, son.ratio(0, 1)[1:], color="k", ls="--", label="theory (first Sonine)")
    ax.axhline(1.0, color="0.7", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("t / τ_c(0)")
    ax.set_ylabel("T1/T2 (big/small)")
    ax.set_title("two sizes of one material, σ1/σ2 = 2", fontsize=9)
    ax.legend(fontsize=8)
    return ctx.figure(fig, "mixtures_viscoelastic")


def _z(z: float) -> str:
    return f"{z:+.1f}".replace("-", "−")


def _count(n: int) -> str:
    """``n`` with thin groups of three digits, as the validation documents write it."""
    return f"{n:,}".replace(",", " ")


def _pct(x: float) -> str:
    return f"{100 * x:+.2f} %".replace("-", "−")


def _worst(measured, theory) -> float:
    """The largest |measured/theory − 1| over the times after t = 0."""
    return float(np.max(np.abs(measured[1:] / theory[1:] - 1.0)))


def section(ctx) -> list[str]:
    """The section's Markdown lines (its runs through the report's cache)."""
    ctx.say("mixtures: constant α")
    cases = _constant_runs(ctx)
    ctx.say("mixtures: viscoelastic binary")
    v = _visco_run(ctx)
    ctx.say("mixtures: EDMD")
    e = _edmd_run(ctx, cases)
    n_e, m_e = MIXTURES[ctx.scale]["edmd"]
    ref = cases[mv.CASES.index(mv.EDMD_CASE)]
    n_c, m_c = MIXTURES[ctx.scale]["constant"]
    n_v, m_v = MIXTURES[ctx.scale]["viscoelastic"]
    rows = [[f"{c.mass_ratio:g}", f"{c.diameter_ratio:g}", f"{c.alpha:g}", f"{c.ratio:.4f}",
             f"{c.maxwellian:.4f}", _pct(c.gap("maxwellian")), _z(c.z("maxwellian")),
             f"{c.sonine:.4f}", _pct(c.gap("sonine")), _z(c.z("sonine")),
             f"{c.a2[0]:.4f} / {c.a2[1]:.4f}".replace("-", "−"),
             f"{c.sonine_a2[0]:.4f} / {c.sonine_a2[1]:.4f}".replace("-", "−")]
            for c in cases]  # fmt: skip
    head = ["m1/m2", "σ1/σ2", "α", "DSMC T1/T2", "Maxwellian", "gap", "z", "Sonine", "gap", "z",
            "DSMC a2 (1 / 2)", "Sonine a2 (1 / 2)"]  # fmt: skip
    worst_m = max(cases, key=lambda c: abs(c.gap("maxwellian")))
    worst_s = max(cases, key=lambda c: abs(c.gap("sonine")))
    k, kt = v.peak_index, v.theory_peak_index
    ks = int(np.argmax(np.abs(v.sonine - 1.0)))
    fade = v.fade
    deltas = ", ".join(f"δ_{i + 1}{j + 1} = {law.delta:.4f}"
                       for (i, j), law in v.mixture.laws.items())  # fmt: skip
    mix = v.mixture
    lines = [
        "## Granular mixtures: species temperatures, theory against DSMC",
        "",
        "Binary mixtures in DSMC (`granulargas.engines.dsmc.simulate(..., mixture=...)`), each "
        "species a Maxwellian at T0 at t = 0, against the kinetic theory of the mixture "
        "(`granulargas.theory.mixture`: the Maxwellian approximation of Garzó & Dufty, and "
        "`granulargas.theory.mixture_sonine`: its first Sonine correction per species). "
        "T_i = m_i⟨v_i²⟩/3 and T = Σ x_i T_i; time in the mixture's τ_c(0). Every DSMC number is "
        "a mean over independent members ± its standard error; z = (DSMC − theory)/σ.",
        "",
        f"**Constant α for every pair** (x1 = {mv.X1:g}; {m_c} members × N = {_count(n_c)} "
        "per case, "
        f"for about {mv.COLLISIONS:g} collisions per particle, T1/T2 and a2 averaged per "
        f"member over the times with at least {mv.SETTLED:g} collisions per particle): the "
        "scaling state.",
        "",
        *markdown(head, rows, blank=True),
        _constant_figure(ctx, cases),
        "",
        f"The Maxwellian approximation misses DSMC by up to "
        f"{100 * abs(worst_m.gap('maxwellian')):.1f} % (m1/m2 = {worst_m.mass_ratio:g}, "
        f"σ1/σ2 = {worst_m.diameter_ratio:g}, α = {worst_m.alpha:g}); it neglects each species' "
        "a2, which DSMC measures as above. With the first Sonine correction the largest gap is "
        f"{100 * abs(worst_s.gap('sonine')):.2f} % (z = {_z(worst_s.z('sonine'))}, "
        f"m1/m2 = {worst_s.mass_ratio:g}, σ1/σ2 = {worst_s.diameter_ratio:g}, "
        f"α = {worst_s.alpha:g}).",
        "",
        f"**Viscoelastic binary: two sizes of one material** (σ1/σ2 = 2, so m1/m2 = "
        f"{mix.masses[0] / mix.masses[1]:g}; x1 = {mv.X1:g}; pair laws from the contact of the "
        f"two spheres: {deltas}; {m_v} members × N = {_count(n_v)}, to t = {mv.T_VISCO:g} τ_c(0), "
        f"{v.collisions:.0f} collisions per particle). Both species start at T0: the heavy "
        "spheres, whose own collisions are the least dissipative, grow hotter; as the gas "
        "cools, its collisions become elastic and the exchange of energy between the "
        "species wins over the dissipation, which goes as δ_ij u^{1/10}: the "
        "non-equipartition fades.",
        "",
        _visco_figure(ctx, v),
        "",
        *markdown(
            ["", "DSMC", "theory (Maxwellian)", "theory (first Sonine)"],
            [
                [
                    "largest T1/T2",
                    f"{v.ratio[k]:.4f} ± {v.ratio_stderr[k]:.4f} at t = {v.t[k]:.3g}",
                    f"{v.theory[kt]:.4f} at t = {v.t[kt]:.3g}",
                    f"{v.sonine[ks]:.4f} at t = {v.t[ks]:.3g}",
                ],
                [
                    f"T1/T2 at t = {v.t[-1]:.3g}",
                    f"{v.ratio[-1]:.4f} ± {v.ratio_stderr[-1]:.4f}",
                    f"{v.theory[-1]:.4f}",
                    f"{v.sonine[-1]:.4f}",
                ],
                ["u = T/T0 at the end", f"{v.u[-1]:.3e}", f"{v.u_theory[-1]:.3e}", "—"],
            ],
        ),
        "",
        f"Between its peak and t = {v.t[-1]:.3g} τ_c(0) DSMC's |T1/T2 − 1| falls by "
        f"{fade.value:.4f} ± {fade.stderr:.4f} ({fade.value / fade.stderr:.1f}σ): the "
        "non-equipartition of a viscoelastic mixture fades as it cools, where a constant α "
        "holds it fixed. DSMC's T1/T2 lies within "
        f"{100 * _worst(v.ratio, v.theory):.1f} % of the Maxwellian theory at every time, "
        f"and within {100 * _worst(v.ratio, v.sonine):.1f} % of the first Sonine correction.",
        "",
        f"**EDMD against DSMC** (m1/m2 = {mv.EDMD_CASE[0]}, σ1/σ2 = {mv.EDMD_CASE[1]}, "
        f"α = {mv.EDMD_CASE[2]}, x1 = {mv.X1:g} in EDMD at φ = {mv.EDMD_PHI:g}, {m_e} members × "
        f"N = {_count(n_e)}, the window as above): DSMC is the dilute gas, EDMD the dense one, "
        "whose pairs collide more often by their contact values χ_ij; the Enskog theory says "
        "by how much that moves T1/T2.",
        "",
        *markdown(
            ["", "T1/T2", "a2 (1 / 2)"],
            [
                [
                    "EDMD, φ = " + f"{mv.EDMD_PHI:g}",
                    f"{e.edmd:.4f}",
                    f"{e.a2[0]:.4f} / {e.a2[1]:.4f}".replace("-", "−"),
                ],
                [
                    "DSMC (dilute)",
                    f"{e.dsmc:.4f}",
                    f"{ref.a2[0]:.4f} / {ref.a2[1]:.4f}".replace("-", "−"),
                ],
                ["first Sonine (dilute)", f"{e.sonine:.4f}", "—"],
                ["Enskog shift at φ (Maxwellian)", _pct(e.enskog_shift), "—"],
                ["first Sonine with the Enskog shift", f"{e.expected:.4f}", "—"],
            ],
        ),
        "",
        f"EDMD − DSMC = {e.difference.value:+.4f} ± {e.difference.stderr:.4f}".replace("-", "−")
        + f" against the Enskog shift's {e.dsmc.value * e.enskog_shift:+.4f}".replace("-", "−")
        + ". The validation's density series (`docs/validation.md` section 11) finds EDMD equal "
        "to DSMC in the dilute limit (φ = 0.01) and above the Enskog theory the more the "
        "denser the gas: the theory's T1/T2 falls with φ, EDMD's rises.",
    ]
    return lines
