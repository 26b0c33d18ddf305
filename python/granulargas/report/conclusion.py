"""The report's conclusion table: every entry of the paper's conclusion table (and of its two
tables in the inherent times 𝒩 and 𝒯) that a simulation can measure, measured on the runs of
:mod:`granulargas.report.dsmc` and :mod:`granulargas.report.edmd`, beside the kinetic theory's
value of the same fit on the same times and the paper's asymptotic value
(:func:`conclusion_measurements`, :func:`section_conclusion`); verdicts by
:func:`granulargas.report.sim.verdict`.

Layer 5 (report): imports the analysis and the layers below it.
"""

from __future__ import annotations

import math

import numpy as np

from granulargas import restitution
from granulargas.analysis.common import Measured, across_members, fit_slopes, member_values
from granulargas.report import paper
from granulargas.report.sim import verdict
from granulargas.report.tables import markdown
from granulargas.theory import diffusion, kinetics


def member_slopes(x, y, keep) -> Measured:
    """Per member the least-squares slope of y against x over ``keep``; x is shared (1-D) or
    per member (2-D)."""
    y = np.atleast_2d(y)[:, keep]
    x = np.asarray(x)
    if x.ndim == 1:
        return across_members(fit_slopes(x[keep], y))
    x = x[:, keep]
    return across_members([fit_slopes(x[m], y[m])[0] for m in range(y.shape[0])])


def _halves(keep):
    idx = np.flatnonzero(keep)
    mid = idx.size // 2
    first, second = np.zeros_like(keep), np.zeros_like(keep)
    first[idx[: mid + 1]] = True
    second[idx[mid:]] = True
    return first, second


def _linearity(x, y, keep) -> Measured:
    """Per member the slope of y against x over the second half of ``keep`` divided by that
    over the first half (1 for a straight line, whatever its offset)."""
    a, b = _halves(keep)
    y = np.atleast_2d(y)
    x = np.asarray(x)
    xs = x if x.ndim == 2 else np.broadcast_to(x, y.shape)
    per = [
        fit_slopes(xs[m][b], y[m][b])[0] / fit_slopes(xs[m][a], y[m][a])[0]
        for m in range(y.shape[0])
    ]
    return across_members(per)


def _theory_linearity(x, y, keep) -> float:
    a, b = _halves(keep)
    return _theory_slope(x, y, b) / _theory_slope(x, y, a)


def _theory_slope(x, y, keep) -> float:
    return float(fit_slopes(np.asarray(x)[keep], np.asarray(y)[keep])[0])


def conclusion_measurements(dsmc_res, edmd_res) -> dict:
    """Every measured entry of the conclusion table from the results of
    :func:`granulargas.report.dsmc.section_dsmc` (``dsmc_res``: its runs keyed by δ and times)
    and :func:`granulargas.report.edmd.section_edmd` (``edmd_res``: the viscoelastic runs and
    the constant-ε run); see ``_conclusion_measurements``. Logs of the t = 0 entries
    (outside every fit window) are silenced."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _conclusion_measurements(dsmc_res, edmd_res)


def _conclusion_measurements(dsmc_res, edmd_res) -> dict:
    """Every entry of the paper's conclusion table (and of its two tables in 𝒩 and 𝒯) that a
    simulation can measure, with the theory's value of the same fit. Returns name →
    (measured, theory, paper's asymptotic value or None)."""
    out = {}
    # restitution law: C1 and C2 from the exact collision (fit of the exact ε at small β)
    g = restitution.series_coefficients("force", 4)
    out["C1"] = (float(-g[2]), restitution.c1(), None)
    out["C2"] = (float(g[4]), 0.6 * restitution.c1() ** 2, None)

    # viscoelastic DSMC at δ = 0.1 over the last decade of its run
    row = dsmc_res.runs.at(delta=0.1)
    ds, th = row.dataset, row.full
    t = ds.t.values
    late = (t >= t[-1] / 10) & (t > 0)
    lt = np.log(t)
    u_m = member_values(ds, "u")
    nc_m = member_values(ds, "collisions_per_particle")
    msd_m = member_values(ds, "msd")
    th_msd = diffusion.msd(th)
    out["visco_T_t"] = (
        member_slopes(lt, np.log(u_m), late), _theory_slope(lt, np.log(th.u), late), -5 / 3,
    )  # fmt: skip
    # the functional forms: u^{-3/5} = 1 + t/τ0 at zero order (straight in t)
    out["visco_T_form"] = (
        _linearity(t, u_m ** (-0.6), late), _theory_linearity(t, th.u ** (-0.6), late), 1.0,
    )  # fmt: skip
    out["visco_T_N"] = (
        member_slopes(np.log(nc_m), np.log(u_m), late),
        _theory_slope(np.log(th.collisions_per_particle), np.log(th.u), late),
        -10.0,
    )
    out["visco_msd_N"] = (
        _linearity(nc_m, msd_m, late),
        _theory_linearity(th.collisions_per_particle, th_msd, late),
        1.0,
    )
    out["visco_msd_TT"] = (
        member_slopes(-np.log(u_m), np.log(msd_m), late),
        _theory_slope(-np.log(th.u), np.log(th_msd), late),
        0.1,
    )
    out["visco_msd_t_dsmc"] = (
        member_slopes(lt, np.log(msd_m), late), _theory_slope(lt, np.log(th_msd), late), 1 / 6,
    )  # fmt: skip
    # a2(t): the first extremum (DSMC) against the theory's, and a2 there
    feats = kinetics.a2_features(t, th.a2)
    ext = feats.extrema[0] if feats.extrema else None
    if ext is not None:
        i = int(np.argmin(np.abs(np.log(t[1:] / ext[0])))) + 1
        out["visco_a2_extremum"] = (
            Measured(float(ds.a2.values[i]), float(ds.a2_stderr.values[i]),
                     int(ds.attrs["ensemble"])),
            float(th.a2[i]), None,
        )  # fmt: skip
        out["visco_a2_extremum_where"] = (float(t[i]), ext[2])
    # small parameter: 1 − u at t ≈ 1 τ_c(0) scales as δ (first order), δ = 0.01 → 0.05
    r1, r5 = (dsmc_res.runs.at(delta=d) for d in (0.01, 0.05))
    i = int(np.argmin(np.abs(t - 1.0)))
    loss1 = 1 - member_values(r1.dataset, "u")[:, i]
    loss5 = 1 - member_values(r5.dataset, "u")[:, i]
    k = min(loss1.size, loss5.size)
    out["delta_scaling"] = (
        across_members(np.log(loss5[:k] / loss1[:k]) / math.log(5.0)),
        math.log((1 - r5.full.u[i]) / (1 - r1.full.u[i])) / math.log(5.0),
        1.0,
    )
    # EDMD viscoelastic: the MSD exponent (the real dynamics)
    v = edmd_res.visco.first
    out["visco_msd_t_edmd"] = (v.msd_exponent, v.msd_exponent_full, 1 / 6)
    out["visco_msd_t_edmd_dsmc"] = (v.msd_exponent_dsmc, v.msd_exponent_full, 1 / 6)

    # constant ε (ε = 0.9, φ = 0.05): DSMC and EDMD in the scaling state
    h = edmd_res.haff
    eps = h.epsilon
    for eng, d in (("dsmc", h.dsmc), ("edmd", h.dataset)):
        tt = d.t.values
        nc = d.collisions_per_particle.values
        scal = (nc >= h.scaling_from) & h.homogeneous & (tt > 0)
        lt = np.log(tt)
        u_m = member_values(d, "u")
        nc_m = member_values(d, "collisions_per_particle")
        msd_m = member_values(d, "msd")
        th = h.theory
        out[f"const_T_t_{eng}"] = (
            member_slopes(lt, np.log(u_m), scal), _theory_slope(lt, np.log(th.u), scal), -2.0,
        )  # fmt: skip
        # Haff's law: u^{-1/2} = 1 + t/τ0' (straight in t); ⟨Δr²⟩ straight in ln t
        out[f"const_T_form_{eng}"] = (
            _linearity(tt, u_m ** (-0.5), scal), _theory_linearity(tt, th.u ** (-0.5), scal), 1.0,
        )  # fmt: skip
        out[f"const_msd_form_{eng}"] = (
            _linearity(lt, msd_m, scal), _theory_linearity(lt, h.theory_msd, scal), 1.0,
        )  # fmt: skip
        out[f"const_T_N_{eng}"] = (
            member_slopes(nc_m, np.log(u_m), scal),
            _theory_slope(th.collisions_per_particle, np.log(th.u), scal),
            -2.0 * (1 - eps**2),
        )
        out[f"const_a2_{eng}"] = (
            h.a2_dsmc if eng == "dsmc" else h.a2, h.a2_theory, "constant",
        )  # fmt: skip
        out[f"const_a2_drift_{eng}"] = (
            member_slopes(nc_m, member_values(d, "a2"), scal),
            _theory_slope(th.collisions_per_particle, th.a2, scal),
            0.0,
        )
        out[f"const_msd_lnt_{eng}"] = (
            member_slopes(lt, msd_m, scal), _theory_slope(lt, h.theory_msd, scal),
            12.0 / ((1.0 + eps) * (1.0 - eps**2) / 6.0),
        )  # fmt: skip
        out[f"const_msd_N_{eng}"] = (
            _linearity(nc_m, msd_m, scal),
            _theory_linearity(th.collisions_per_particle, h.theory_msd, scal),
            1.0,
        )
        # the magnitude of D: measured over the theory's, against the cooling correction
        # 1/(1 − ζτ_v/2) of D = (T/m)/(1/τ_v − ζ/2) (Brey et al. 2000), ζ from the measured
        # cooling per collision, τ_v = 3/(1 + ε) collision times (diffusion.tau_v_constant)
        slope = out[f"const_msd_lnt_{eng}"][0]
        ratio = Measured(slope.value / out[f"const_msd_lnt_{eng}"][1],
                         slope.stderr / out[f"const_msd_lnt_{eng}"][1], slope.runs)  # fmt: skip
        zeta_tau_v = -out[f"const_T_N_{eng}"][0].value * float(diffusion.tau_v_constant(1.0, eps))
        out[f"const_D_ratio_{eng}"] = (ratio, 1.0 / (1.0 - zeta_tau_v / 2.0), None)
        out[f"const_msd_lnTT_{eng}"] = (
            member_slopes(-np.log(u_m), msd_m, scal),
            _theory_slope(-np.log(th.u), h.theory_msd, scal),
            None,
        )
    return out


def printed_verdict(printed: str, computed: float) -> str:
    """A printed decimal against the computed value: agrees when it is the computed value
    rounded to the printed digits."""
    digits = len(printed.split(".")[1]) if "." in printed else 0
    ok = round(computed, digits) == float(printed)
    return "**agrees**" if ok else f"**differs**: {computed:.{digits}f} rounded"


def _m(x, spec=".4f") -> str:
    return format(x, spec) if isinstance(x, Measured) else format(float(x), spec)


#: The columns of the conclusion tables.
HEADER = (
    "", "ε = const (paper)", "ε = ε(v_imp) (paper)", "measured quantity", "measured",
    "theory, same fit", "paper, asymptotic", "verdict",
)  # fmt: skip


def section_conclusion(ctx, dsmc_res, edmd_res) -> list[str]:
    """The paper's conclusion table (and its tables in 𝒩 and 𝒯), each entry measured, from the
    results of :func:`granulargas.report.dsmc.section_dsmc` and
    :func:`granulargas.report.edmd.section_edmd`."""
    m = conclusion_measurements(dsmc_res, edmd_res)
    printed = paper.printed_values()
    c1_printed = printed["C1_conclusion"]
    c1_section2 = printed["C1"]
    c1_measured, c1_closed, _ = m["C1"]
    h = edmd_res.haff
    rows = []

    def add(group, claim_const, claim_visco, what, key, note=""):
        meas, theory, asym = m[key]
        v = verdict(meas, theory) if isinstance(meas, Measured) else ""
        asym_s = "—" if asym is None else (asym if isinstance(asym, str) else f"{asym:.4g}")
        rows.append([group, claim_const, claim_visco, what, _m(meas), _m(theory), asym_s,
                     f"{v}{note}"])  # fmt: skip

    lines = [
        "## The conclusion table of the paper, measured",
        "",
        "Each row: the paper's statement for ε = const and for ε = ε(v_imp), what is measured, "
        "the measurement (mean ± standard error over independent runs), the kinetic theory's "
        "value of the same fit on the same times, the paper's asymptotic value, and the "
        "verdict of measured against theory (**agrees**: within the bound, the two-sided 3σ "
        "probability of Student's t for the number of runs). Finite "
        "times: a local exponent is not yet its asymptote; the theory column says what it "
        "should be at these times. Viscoelastic rows: DSMC at δ = 0.1 over the last decade of "
        f"its run (to t = {dsmc_res.times[-1]:.0e}) unless marked EDMD; constant ε = "
        f"{h.epsilon} (φ = {h.packing_fraction}) in its scaling state (𝒩 ≥ "
        f"{h.scaling_from:g}, homogeneous regime)."
        + (
            " **Scale `small`: a few short runs, for the test suite; the verdicts are "
            "indicative only (use the default or full scale).**"
            if ctx is not None and getattr(ctx, "scale", None) == "small"
            else ""
        ),
        "",
    ]
    rows += [
        ["restitution", "model parameter", f"ε = 1 − C1 β + C2 β² …, C1 = {c1_printed}",
         "C1 from the exact collision (fit, β → 0)", f"{c1_measured:.7f}",
         f"closed form {c1_closed:.7f}", c1_printed,
         f"{printed_verdict(c1_printed, c1_closed)} (section 2 prints {c1_section2}; errata E1)"],
        ["", "", "C2 = (3/5) C1²", "C2 from the exact collision", f"{m['C2'][0]:.7f}",
         f"{m['C2'][1]:.7f}", "(3/5) C1²",
         "**agrees**" if abs(m["C2"][0] - m["C2"][1]) < 1e-6 else "**differs**"],
    ]  # fmt: skip
    add("small parameter", "1 − ε², state-independent", "δ = A κ^{2/5} T0^{1/10}",
        "d ln(1 − u(t≈1))/d ln δ, δ = 0.01 → 0.05 (DSMC)", "delta_scaling")  # fmt: skip
    add("temperature", "T0 (1 + t/τ0')^{−2}", "", "const: d ln u/d ln t, DSMC", "const_T_t_dsmc")
    add("", "", "", "const: d ln u/d ln t, EDMD", "const_T_t_edmd")
    form = "slope in the second half of the window over the first (1: a straight line)"
    add("", "", "", f"const: u^{{−1/2}} against t, {form}, DSMC", "const_T_form_dsmc")
    add("", "", "", "const: the same, EDMD", "const_T_form_edmd")
    add("", "", "T0 (1 + t/τ0)^{−5/3}", "visco: d ln u/d ln t", "visco_T_t")
    add("", "", "", f"visco: u^{{−3/5}} against t, {form}", "visco_T_form")
    add("velocity distribution", "a2 = const", "", "const: a2, DSMC", "const_a2_dsmc")
    add("", "", "", "const: a2, EDMD (theory: its scaling-state value)", "const_a2_edmd")
    add("", "", "", "const: da2/d𝒩, DSMC", "const_a2_drift_dsmc")
    add("", "", "", "const: da2/d𝒩, EDMD", "const_a2_drift_edmd")
    if "visco_a2_extremum" in m:
        t_e, kind = m["visco_a2_extremum_where"]
        what = f"visco: a2 at the theory's first {kind} (t = {t_e:.3g})"
        add("", "", "a2 = a2(t), complicated", what, "visco_a2_extremum")
    add("self-diffusion", "⟨Δr²⟩ ∼ log t", "", "const: d⟨Δr²⟩/d ln t, DSMC", "const_msd_lnt_dsmc")
    add("", "", "", "const: d⟨Δr²⟩/d ln t, EDMD", "const_msd_lnt_edmd")
    add("", "", "", f"const: ⟨Δr²⟩ against ln t, {form}, DSMC", "const_msd_form_dsmc")
    add("", "", "", "const: the same, EDMD", "const_msd_form_edmd")
    add("", "", "", "const: that slope over the theory's, DSMC; theory column: 1/(1 − ζτ_v/2)",
        "const_D_ratio_dsmc")  # fmt: skip
    add("", "", "", "const: the same, EDMD", "const_D_ratio_edmd")
    add("", "", "⟨Δr²⟩ ∼ t^{1/6}", "visco: d ln⟨Δr²⟩/d ln t, DSMC", "visco_msd_t_dsmc")
    add("", "", "", "visco: d ln⟨Δr²⟩/d ln t, EDMD (its window)", "visco_msd_t_edmd")
    lines += markdown(HEADER, rows)
    rows.clear()
    lines += [
        "",
        "The paper's tables in the inherent times 𝒩 (collisions per particle) and "
        "𝒯 = T0/T, measured on the same runs:",
        "",
    ]
    add("T(𝒩)", "e^{−2(1−ε²)𝒩}", "", "const: d ln u/d𝒩, DSMC", "const_T_N_dsmc",
        " (the table's −2(1−ε²) is errata E8; the text's −2γ0 = "
        f"{-(1 - h.epsilon**2) / 3:.4f})")  # fmt: skip
    add("", "", "", "const: d ln u/d𝒩, EDMD", "const_T_N_edmd")
    add("", "", "𝒩^{−10}", "visco: d ln u/d ln 𝒩", "visco_T_N")
    lin = "d⟨Δr²⟩/d𝒩, second half of the window over first half"
    add("⟨Δr²⟩(𝒩)", "∼ 𝒩", "", f"const: {lin}, DSMC", "const_msd_N_dsmc")
    add("", "", "", f"const: {lin}, EDMD", "const_msd_N_edmd")
    add("", "", "∼ 𝒩", f"visco: {lin}", "visco_msd_N")
    add("⟨Δr²⟩(𝒯)", "∼ log 𝒯", "", "const: d⟨Δr²⟩/d ln 𝒯, DSMC", "const_msd_lnTT_dsmc")
    add("", "", "", "const: d⟨Δr²⟩/d ln 𝒯, EDMD", "const_msd_lnTT_edmd")
    add("", "", "∼ 𝒯^{1/10}", "visco: d ln⟨Δr²⟩/d ln 𝒯", "visco_msd_TT")
    lines += markdown(HEADER, rows)
    eps = h.epsilon
    zeta_tau_v = -m["const_T_N_dsmc"][0].value * float(diffusion.tau_v_constant(1.0, eps))
    lines += [
        "",
        "T(𝒯) ∼ 1/𝒯 holds by the definition of 𝒯 and is not a measurement. "
        "The magnitude of ⟨Δr²⟩ exceeds the theory's: its D(t) = T τ_v/m takes the velocity "
        "relaxation time τ_v of a gas at fixed temperature, while the gas cools during one "
        "τ_v. With D = (T/m)/(1/τ_v − ζ/2) for the cooling state (Brey, Ruiz-Montero, Cubero "
        "& García-Rojo, Phys. Fluids 12, 876 (2000)) D is larger by 1/(1 − ζτ_v/2): "
        f"2/(1 + ε) = {2 / (1 + eps):.4f} for a Maxwellian at constant ε (ζτ_v = 1 − ε), "
        f"{1 / (1 - zeta_tau_v / 2):.4f} with the measured cooling rate (ζτ_v = "
        f"{zeta_tau_v:.4f}; rows 'over the theory's' above), and first order in δ for "
        "viscoelastic particles, 4 q0 δ (1 + t/τ0)^{−1/6} (docs/errata.md N4). Nothing is "
        "fitted; what remains beyond it is not explained here. EDMD exceeds DSMC further by "
        "the correlated motion of the real dynamics (docs/validation.md §6). Where a row "
        "**differs**, the difference is a result, reported with its errors. The verdict's "
        "bound is 3σ for a normal mean, widened by Student's t for the number of runs.",
    ]
    return lines
