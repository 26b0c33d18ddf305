"""The report's part on driven gases: a constant ε under white noise in DSMC against the
kinetic theory — the approach to the steady state from a cold and a hot start, the Mpemba
crossing and the Kovacs hump (:mod:`granulargas.analysis.memory_dsmc`,
:mod:`granulargas.analysis.memory`).

Layer 5 (report).
"""

from __future__ import annotations

import numpy as np

from granulargas import forcing, models
from granulargas.analysis import memory_dsmc, plotting
from granulargas.analysis.common import pyplot
from granulargas.analysis.scales import DRIVEN
from granulargas.engines import driver, dsmc, initial
from granulargas.report.tables import markdown
from granulargas.theory import kinetics

#: The steady u = T_st/T0 (of a Maxwellian) of the approach and Mpemba drive, and the Kovacs
#: drives' (drive_0 holds u = 1, drive_2 has half its ξ0², drive_1 is free cooling).
U_STEADY = 0.5
#: The approach runs' starts (u, a2) and last time [τ_c(0)].
STARTS = {"cold": (0.25, 0.0), "hot": (1.0, 0.5)}
T_APPROACH = 20.0
#: The Mpemba gases (u, a2): A hotter by 2 % with a2 = 0.5, B a Maxwellian; observed to
#: T_MPEMBA [τ_c(0)] at 48 intervals.
HOT, COLD = (1.02, 0.5), (1.0, 0.0)
T_MPEMBA = 2.4
#: The Kovacs observation times after the switch [τ_c(0)].
KOVACS_TIMES = np.geomspace(10**-1.5, 10.0, 20)


def drives(epsilon: float) -> dict:
    """The drives of the part at a constant ``epsilon``: "steady" (the approach and Mpemba
    runs) and the Kovacs protocol's "0", "1" (None: free) and "2"
    (:class:`granulargas.forcing.WhiteNoise`, ξ0² in (T0/m)/τ_c(0))."""
    xi0 = (1.0 - epsilon**2) / 3.0
    return {"steady": forcing.WhiteNoise(xi0 * U_STEADY**1.5), "0": forcing.WhiteNoise(xi0),
            "1": None, "2": forcing.WhiteNoise(xi0 / 2.0)}  # fmt: skip


def _approach(ctx, law, drive, name, start, seed):
    n, ens = DRIVEN[ctx.scale]["approach"]
    times = driver.log_times(T_APPROACH, 24, t_min=0.05)
    params = {
        "engine": "dsmc",
        **law.to_dict(),
        **drive.to_dict(),
        "u0": start[0],
        "a2_0": start[1],
        "n": n,
        "ensemble": ens,
        "times": times.tolist(),
        "seed": seed,
    }

    def compute():
        return dsmc.simulate(n, law, times, seed=seed, ensemble=ens, drive=drive,
                             initial=initial.Sonine(start[1], 0.0, u=start[0]),
                             progress=ctx.bar)  # fmt: skip

    return ctx.dataset(f"driven_{name}", params, compute)


def _theory(law, drive, start, t_max):
    t = np.concatenate([[0.0], np.geomspace(1e-3, t_max, 300)])
    return {k: kinetics.solve(law, t, order=k, drive=drive, u0=start[0], a2_0=start[1])
            for k in memory_dsmc.ORDERS}  # fmt: skip


def _approach_figure(ctx, runs, theories, st) -> str:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for c, (name, ds) in enumerate(runs.items()):
        t = ds.t.values[1:]
        for ax, var in zip(axes, ("u", "a2"), strict=True):
            ax.errorbar(t, ds[var].values[1:], yerr=ds[f"{var}_stderr"].values[1:], fmt="o",
                        ms=3, color=f"C{c}", label=f"DSMC, {name} start")  # fmt: skip
            for k, (order, sol) in enumerate(sorted(theories[name].items())):
                keep = sol.t > 0
                ax.plot(sol.t[keep], getattr(sol, var)[keep], ("-", "--")[k], color=f"C{c}",
                        lw=1, label=f"theory, order {order}" if c == 0 else None)  # fmt: skip
    steady = "steady state, order 3"
    axes[0].axhline(st.u, color="0.5", ls=":", lw=0.8, label=steady)
    axes[1].axhline(st.a2, color="0.5", ls=":", lw=0.8)
    for ax, lab in zip(axes, ("u = T/T0", "a2"), strict=True):
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel(lab)
    fig.suptitle("Approach to the steady state under white noise")
    # one legend for both panels (the same runs and theories in each), the theories' line
    # styles shown in black: the colour is the start's
    handles, labels = axes[0].get_legend_handles_labels()
    order = [labels.index(x) for x in labels if x.startswith("DSMC")]
    styles = [
        plotting.style_handle(f"theory, order {o}", color="k", ls=("-", "--")[k], lw=1)
        for k, o in enumerate(sorted(memory_dsmc.ORDERS))
    ]
    steady_handle = plotting.style_handle(steady, color="0.5", ls=":", lw=0.8)
    fig.tight_layout(rect=(0, 0, 1, 0.86))
    fig.legend(
        handles=[*(handles[i] for i in order), *styles, steady_handle],
        loc="upper center", bbox_to_anchor=(0.5, 0.93), ncol=5, frameon=False, fontsize=9,
    )  # fmt: skip
    return ctx.figure(fig, "driven_approach")


def _single(ctx, stem: str, result, title: str) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    result.plot(ax)
    ax.set_title(title, fontsize=9)
    return ctx.figure(fig, stem)


def _z(diff: float, err: float) -> str:
    return f"{diff / err:+.1f}" if err > 0 else "—"


def section(ctx) -> list[str]:
    """The section's Markdown lines (its runs through the report's cache)."""
    size = DRIVEN[ctx.scale]
    eps = size["epsilon"]
    law = models.Constant(eps)
    d = drives(eps)
    st = kinetics.steady_state(law, d["steady"], order=3, linear=False)
    ctx.say("driven: approach to the steady state")
    runs = {name: _approach(ctx, law, d["steady"], name, start, seed=81 + k)
            for k, (name, start) in enumerate(STARTS.items())}  # fmt: skip
    theories = {name: _theory(law, d["steady"], start, T_APPROACH)
                for name, start in STARTS.items()}  # fmt: skip
    rows = []
    for name, ds in runs.items():
        sol = theories[name]
        for var in ("u", "a2"):
            v, e = float(ds[var].values[-1]), float(ds[f"{var}_stderr"].values[-1])
            th = {k: float(np.interp(T_APPROACH, s.t, getattr(s, var))) for k, s in sol.items()}
            rows.append([name, var, f"{v:.5g} ± {e:.2g}", f"{th[2]:.5g}", f"{th[3]:.5g}",
                         f"{_z(v - th[2], e)} / {_z(v - th[3], e)}"])  # fmt: skip
    ctx.say("driven: Mpemba")
    n_m, ens_m = size["mpemba"]
    t_m = np.linspace(0.0, T_MPEMBA, 49)
    pm = {
        "engine": "dsmc",
        **law.to_dict(),
        **d["steady"].to_dict(),
        "hot": list(HOT),
        "cold": list(COLD),
        "n": n_m,
        "ensemble": ens_m,
        "times": t_m.tolist(),
        "seed": 91,
    }
    ds_m = ctx.dataset("driven_mpemba", pm, lambda: memory_dsmc.mpemba_run(
        law, d["steady"], HOT, COLD, t_m, n_m, ens_m, seed=91))  # fmt: skip
    mp = memory_dsmc.mpemba_crossing(ds_m, law, d["steady"])
    ctx.say("driven: Kovacs")
    n_k, ens_k = size["kovacs"]
    pk = {"engine": "dsmc", **law.to_dict(), "xi0": d["0"].noise, "xi2": d["2"].noise,
          "n": n_k, "ensemble": ens_k, "times": KOVACS_TIMES.tolist(), "seed": 95}  # fmt: skip
    ds_k = ctx.dataset("driven_kovacs", pk, lambda: memory_dsmc.kovacs_run(
        law, d["0"], d["1"], d["2"], KOVACS_TIMES, n_k, ens_k, seed=95))  # fmt: skip
    kv = memory_dsmc.kovacs_hump(ds_k, law, d["0"], d["1"], d["2"])
    th_k = kv.theory
    mp_rows = [["DSMC", f"{mp.t_dsmc:.3f} ± {mp.t_dsmc_stderr:.3f}", "—",
                f"{mp.crossed_fraction:.2f}"]]  # fmt: skip
    mp_rows += [[f"theory, order {k}", f"{mp.t_theory(k):.3f}",
                 _z(mp.t_dsmc - mp.t_theory(k), mp.t_dsmc_stderr), "—"]
                for k in memory_dsmc.ORDERS]  # fmt: skip
    kv_rows = [
        ["t_w / τ_c(0)", f"{ds_k.attrs['t_wait']:.4f}", f"{th_k.t_wait:.4f}", "—"],
        [f"hump mean over [{kv.window[0]:.2f}, {kv.window[1]:.2f}] τ_c(0)",
         f"{kv.window_dsmc:+.2e} ± {kv.window_stderr:.1e}", f"{kv.window_theory:+.2e}",
         f"{kv.z:+.1f}"],
        ["hump extremum", f"{kv.peak_dsmc:+.2e} ± {kv.peak_stderr:.1e} at {kv.peak_time:.2f}",
         f"{th_k.relative_height:+.2e} at {th_k.time:.2f}", "—"],
    ]  # fmt: skip
    n_a, ens_a = size["approach"]
    resolved = abs(kv.resolved) >= 3.0
    return [
        "## Driven gases: steady state and memory effects",
        "",
        f"A gas of constant ε = {eps:g} kept hot by white noise (every particle receives "
        "independent Gaussian kicks; `granulargas.forcing.WhiteNoise`), DSMC against the kinetic "
        "theory with the forcing term (`kinetics.solve(drive=…)`, Sonine orders 2 and 3). "
        "Verdicts are in standard errors z of the DSMC ensembles.",
        "",
        "### Approach to the steady state",
        "",
        f"From a cold Maxwellian (u = {STARTS['cold'][0]:g}) and a hot Sonine state (u = "
        f"{STARTS['hot'][0]:g}, a2 = {STARTS['hot'][1]:g}) under ξ0² = {d['steady'].noise:.5g} "
        f"(steady u = {st.u:.5f}, a2 = {st.a2:+.5f} at order 3); DSMC {n_a} particles, {ens_a} "
        f"runs. At t = {T_APPROACH:g} τ_c(0):",
        "",
        *markdown(["start", "", "DSMC", "order 2", "order 3", "z (order 2 / 3)"], rows),
        "",
        _approach_figure(ctx, runs, theories, st),
        "",
        "### The Mpemba crossing",
        "",
        f"Gas A starts {100 * (HOT[0] / COLD[0] - 1):.0f} % hotter than gas B (u = {HOT[0]:g} "
        f"against {COLD[0]:g}) but with a2 = {HOT[1]:g} against {COLD[1]:g}: its larger fourth "
        "moment cools it faster, and it overtakes B on the way to the common steady state "
        f"(DSMC {n_m} particles, {ens_m} runs per gas; the crossing of the ensemble means, its "
        "error by bootstrap over the runs).",
        "",
        *markdown(["", "crossing time / τ_c(0)", "z", "bootstrap crossing fraction"], mp_rows),
        "",
        _single(ctx, "driven_mpemba", mp, f"Mpemba crossing, ε = {eps:g}"),
        "",
        "### The Kovacs hump",
        "",
        f"The gas is steady at ξ0² = {d['0'].noise:.5g} (u ≈ 1), cools freely until u equals "
        f"the steady u of ξ0² = {d['2'].noise:.5g}, and is then driven by that: its "
        "temperature is the new steady one but its shape is not, and u leaves T_st2 before it "
        f"returns (DSMC {n_k} particles, {ens_k} runs; T_st2 the DSMC's own, from its first "
        "steady state and the exact scaling T_st ∝ (ξ0²)^{2/3} of a constant ε).",
        "",
        *markdown(["", "DSMC", "theory (order 2)", "z"], kv_rows),
        "",
        f"The DSMC hump's window mean is {abs(kv.resolved):.1f} standard errors from zero: "
        + (
            "the DSMC **resolves** the hump."
            if resolved
            else "the DSMC does **not resolve** the hump at this scale (it is consistent with the "
            "theory within its errors); a larger ensemble is needed (its standard error falls "
            "as the inverse square root of the runs and particles)."
        ),
        "",
        _single(ctx, "driven_kovacs", kv, f"Kovacs hump, ε = {eps:g}"),
    ]


__all__ = ["COLD", "HOT", "KOVACS_TIMES", "STARTS", "T_APPROACH", "T_MPEMBA", "U_STEADY",
           "drives", "section"]  # fmt: skip
