"""The report's part on restitution laws beyond the paper's two: ice in a planetary ring
(Bridges, Hatzes & Lin's power law, in physical units) and a measured-style table, each from
a Maxwellian, DSMC against the kinetic theory at equal numbers of collisions per particle
(:mod:`granulargas.analysis.laws`).

Layer 5 (report).
"""

from __future__ import annotations

import math

from granulargas import models
from granulargas.analysis import laws as law_analysis
from granulargas.analysis.common import pyplot
from granulargas.analysis.scales import LAWS_REPORT
from granulargas.engines import driver, dsmc
from granulargas.report.tables import markdown

#: The ring: ice grains of radius 1 cm and density 900 kg/m³ with a velocity dispersion of
#: 1 mm/s per component; Bridges, Hatzes & Lin's v_c = 0.0077 cm/s, exponent 0.234.
RING = {"radius": 0.01, "density": 900.0, "dispersion": 1e-3, "v_c": 7.7e-5, "exponent": 0.234}
#: The orders of the Sonine expansion shown.
ORDERS = (2, 3)


def ring_law() -> models.PowerLaw:
    """The ice law of :data:`RING` in reduced units: v_c / (T0/m)^{1/2} with T0 = m σ_v²."""
    mass = 4.0 / 3.0 * math.pi * RING["radius"] ** 3 * RING["density"]
    T0 = mass * RING["dispersion"] ** 2
    return models.PowerLaw.from_physical(RING["v_c"], RING["exponent"], T0=T0, mass=mass)


def _run(ctx, name: str, law, seed: int):
    n, ensemble, collisions = LAWS_REPORT[ctx.scale]["dsmc"]
    t_max = law_analysis.time_for_collisions(law, collisions)
    times = driver.log_times(t_max, LAWS_REPORT[ctx.scale]["points"], t_min=min(0.05, t_max / 20))
    params = {"engine": "dsmc", **law.to_dict(), "n": n, "ensemble": ensemble,
              "times": times.tolist(), "seed": seed}  # fmt: skip

    def compute():
        return dsmc.simulate(n, law, times, seed=seed, ensemble=ensemble, progress=ctx.bar)

    ds = ctx.dataset(name, params, compute)
    return law_analysis.against_theory(law, ds, orders=ORDERS)


def _figure(ctx, cmp, stem: str, title: str) -> str:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    cmp.plot(axes[0], "u")
    cmp.plot(axes[1], "a2")
    fig.suptitle(title)
    return ctx.figure(fig, stem)


def _time_figure(ctx, cmp, stem: str, title: str) -> str:
    """u(t) and a2(t): DSMC at its output times with its standard errors, and the theory of
    each order on its dense grid (t in τ_c(0))."""
    plt = pyplot()
    ds = cmp.dataset
    t = ds.t.values[1:]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, name in zip(axes, ("u", "a2"), strict=True):
        ax.errorbar(t, ds[name].values[1:], yerr=ds[f"{name}_stderr"].values[1:], fmt="o",
                    ms=3, color="k", label="DSMC")  # fmt: skip
        for k, (order, sol) in enumerate(sorted(cmp.solutions.items())):
            keep = (sol.t > 0) & (sol.t <= t[-1])
            ax.plot(sol.t[keep], getattr(sol, name)[keep], ("-", "--", ":")[k % 3],
                    label=f"theory, order {order}")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("u = T/T0" if name == "u" else "a2")
        if name == "u":
            ax.set_yscale("log")
        ax.legend(frameon=False)
    fig.suptitle(title)
    return ctx.figure(fig, stem)


def _rows(cmp, picks) -> list[str]:
    bound = cmp.z_limit
    header = [
        "𝒩",
        "u (DSMC)",
        "u, order 2",
        "u, order 3",
        "a2 (DSMC)",
        "a2, order 2",
        "a2, order 3",
        "z of a2 (order 2 / 3)",
    ]
    rows = []
    for target in picks:
        i = min(range(cmp.collisions.size), key=lambda k: abs(cmp.collisions[k] - target))
        rows.append(
            [
                f"{cmp.collisions[i]:.1f}",
                f"{cmp.u[i]:.5g} ± {cmp.u_stderr[i]:.2g}",
                f"{cmp.u_theory[2][i]:.5g}",
                f"{cmp.u_theory[3][i]:.5g}",
                f"{cmp.a2[i]:+.5f} ± {cmp.a2_stderr[i]:.5f}",
                f"{cmp.a2_theory[2][i]:+.5f}",
                f"{cmp.a2_theory[3][i]:+.5f}",
                f"{cmp.z_a2[2][i]:+.1f} / {cmp.z_a2[3][i]:+.1f}",
            ]
        )
    lines = markdown(header, rows)
    lines += [
        "",
        f"Tolerance for all {2 * cmp.collisions.size} points at once: |z| <= {bound:.1f} "
        f"(Student's t of {cmp.runs} runs, Bonferroni). "
        + " ".join(
            f"Order {k} "
            + ("**agrees** at every point; " if cmp.agrees(k) else "**differs**: ")
            + _worst(cmp, k)
            for k in ORDERS
        ),
    ]
    return lines


def _worst(cmp, order) -> str:
    w = cmp.worst(order)
    return (
        f"its largest |z| of u {w['u']['z']:+.1f} at 𝒩 = {w['u']['collisions']:.1f}, of a2 "
        f"{w['a2']['z']:+.1f} at 𝒩 = {w['a2']['collisions']:.1f}."
    )


def section(ctx) -> list[str]:
    """The section's Markdown lines (its runs through the report's cache)."""
    ctx.say("laws: ice in a ring")
    ice = ring_law()
    ice_cmp = _run(ctx, "laws_ice", ice, seed=71)
    ctx.say("laws: a tabulated law")
    table = law_analysis.MEASURED_STYLE
    table_cmp = _run(ctx, "laws_table", table, seed=72)
    top = LAWS_REPORT[ctx.scale]["dsmc"][2]
    picks = [top / 8, top / 2, top]
    n, ens, _ = LAWS_REPORT[ctx.scale]["dsmc"]
    lines = [
        "## Beyond the paper: other restitution laws",
        "",
        "Every part of the package takes any restitution law through one protocol "
        "(`granulargas.models.RestitutionLaw`, `docs/restitution-laws.md`). Two laws beyond the "
        f"paper's, each from a Maxwellian, DSMC ({n} particles, {ens} runs) against the kinetic "
        "theory of Sonine order 2 and 3 at equal numbers of collisions per particle 𝒩.",
        "",
        *markdown(
            ["law", "ε(v)", "engine table's measured error"],
            [
                [ice.label(), "min(1, (v/v_c)^−0.234)", f"{ice.core().max_error:.1e}"],
                [
                    table.label(),
                    "monotone cubic through the points",
                    f"{table.core().max_error:.1e}",
                ],
            ],
            blank=True,
        ),
        "### Ice in a planetary ring",
        "",
        f"Grains of radius {RING['radius'] * 100:g} cm and density {RING['density']:g} kg/m³ "
        f"with a velocity dispersion of {RING['dispersion'] * 1e3:g} mm/s per component, and the "
        f"power law of frost-covered ice (Bridges, Hatzes & Lin 1984: v_c = "
        f"{RING['v_c'] * 100:g} cm/s, exponent {RING['exponent']}): v_c = {ice.v_c:.4g} in units "
        "of (T0/m)^{1/2}. The first impacts (mean speed (π T0/m)^{1/2}) have ε ≈ "
        f"{float(ice(math.sqrt(math.pi))):.2f}; as the gas cools, fewer impacts exceed v_c and "
        "the cooling slows down.",
        "",
        _time_figure(ctx, ice_cmp, "laws_ice_t", f"ice, v_c = {ice.v_c:.3g}: u(t), a2(t)"),
        "",
        "The same against the collisions per particle:",
        "",
        _figure(ctx, ice_cmp, "laws_ice", f"ice, v_c = {ice.v_c:.3g}"),
        "",
        *_rows(ice_cmp, picks),
        "",
        "### A tabulated law",
        "",
        "An illustrative table of the kind drop tests give (v: "
        + ", ".join(f"{v:g}" for v in table.v)
        + "; ε: "
        + ", ".join(f"{e:g}" for e in table.epsilon)
        + "), held constant beyond its last point.",
        "",
        _figure(ctx, table_cmp, "laws_table", "tabulated ε(v)"),
        "",
        *_rows(table_cmp, picks),
    ]
    return lines
