"""EDMD against the equation of state, DSMC and the kinetic theory: the validation runs behind
the EDMD part of ``docs/validation.md`` and of the report.

* :func:`edmd_elastic` / :func:`analyse_elastic`: an elastic gas (Z against the virial series
  and Carnahan–Starling, the collision frequency against Enskog, S(0), self-diffusion;
  :class:`ElasticRun`, its panels :func:`plot_elastic`);
* :func:`edmd_haff` / :func:`analyse_haff`: constant ε against Haff's law and DSMC, with the
  homogeneous regime (:func:`homogeneous_regime`) ended by the shear mode
  (:class:`ShearModeRecorder`, :func:`transverse_momentum`; linear theory in
  :func:`granulargas.theory.dense.shear_mode`; :class:`ShearModeMeasured`), an
  :class:`EdmdHaffRun`;
* :func:`edmd_viscoelastic` / :func:`analyse_viscoelastic`: u(t), a2(t) and ⟨Δr²⟩ against
  ``kinetics.solve`` and DSMC at the same δ, an :class:`EdmdViscoelasticRun`.

Each run draws its panels (``plot_u``, ``plot_a2``, …: one Axes each, returned); the report
composes them into figures (:mod:`granulargas.report.edmd`).

Layer 4 (analysis): imports the layers below (foundation, models, theory, engines).
"""

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from granulargas import checks, models
from granulargas.analysis import plotting
from granulargas.analysis.common import (
    Measured,
    Runs,
    across_members,
    axes,
    fields_dict,
    fit_slopes,
    haff_time,
    jsonable,
    member_values,
    ratio_of_means,
    ratio_series,
    window,
    z_limit,
)
from granulargas.engines import dsmc, edmd
from granulargas.theory import dense, diffusion, kinetics, moments
from granulargas.theory.dense import s0_carnahan_starling, shear_mode, virial_series_z

#: The homogeneous regime (:func:`homogeneous_regime`) ends at the first time where an
#: ensemble-mean indicator passes its limit: the transverse momentum at k = 2π/L (the shear
#: mode, the first to become unstable) at FLOW_MAX times equipartition; S(2π/L) at S_K_MAX times
#: the fluid's S(0); the count variance on the 4 σ grid at DENSITY_VARIANCE_MAX times its
#: initial value.
FLOW_MAX = 10.0
S_K_MAX = 3.0
DENSITY_VARIANCE_MAX = 1.1

#: The criteria of the validation (``tests/test_edmd_validation.py``) beyond statistics: in the
#: homogeneous regime u(t) follows the kinetic theory and DSMC to U_TOLERANCE (relative), and
#: a2(t) follows them within statistics plus A2_TOLERANCE of |a2|. Both allow for the velocity
#: correlations of the cooling state that molecular chaos (DSMC, the Boltzmann theory)
#: neglects: measured ≤ 1.6 % in u and 9–10 % in a2 (docs/validation.md §6).
U_TOLERANCE = 0.02
A2_TOLERANCE = 0.2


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


class ShearModeRecorder:
    """An observer for :func:`granulargas.engines.edmd.simulate`: :func:`transverse_momentum` at
    every recorded time, one row per ensemble member (``values()``: array (members, times))."""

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


def edmd_elastic(
    packing_fractions=(0.05, 0.1, 0.2, 0.3), n=2_000, ensemble=8, collisions=100.0, skip=5.0,
    seed=51,
):  # fmt: skip
    """Elastic gas at each φ: ``ensemble`` runs observed at t = 0, ``skip``, ``skip`` +
    collisions/3 and ``skip`` + collisions (τ_c(0); elastic: 𝒩 = t); analysed by
    :func:`analyse_elastic`, keyed by φ."""
    out = []
    for k, phi in enumerate(packing_fractions):
        times = np.array([0.0, skip, skip + collisions / 3.0, skip + collisions])
        ds = edmd.simulate(
            n, phi, models.Constant(1.0), times, seed=seed + k, ensemble=ensemble,
            progress=False,
        )  # fmt: skip
        out.append(analyse_elastic(ds))
    return Runs("packing_fraction", out)


@dataclass(frozen=True)
class ElasticRun:
    """An elastic EDMD ensemble at one φ (:func:`analyse_elastic`). Frequencies in units of
    Enskog's ν_E with the Carnahan–Starling (CS) g2; Z = p/(n T) the compressibility; D in
    units of D0 (Enskog, first Sonine); every :class:`~granulargas.analysis.common.Measured`
    a mean over the members with its standard error."""

    key: ClassVar[str] = "packing_fraction"

    #: the packing fraction φ
    packing_fraction: float
    #: the EDMD result (variables on ``t``, members)
    dataset: object = field(repr=False)
    #: CS's contact value g2(σ) and compressibility Z
    g2_carnahan_starling: float
    z_carnahan_starling: float
    #: the collision frequency over ν_E, Z, and Z/Z_CS over the window from the second time on
    frequency_ratio: Measured
    z: Measured
    z_ratio: Measured
    #: (Z − 1)/(4 φ g2 ν/ν_E): 1 in equilibrium whatever g(σ) is
    virial_identity: Measured
    #: the virial series through B10, its tail bound, Z − Z_virial, and the ν/ν_E it implies
    z_virial: float
    z_virial_tail: float
    z_minus_virial: Measured
    frequency_ratio_virial: float
    #: D/D0 from the slope of ⟨Δr²⟩ between the last two times
    D_over_D0: Measured
    #: 𝒩 at the last time
    collisions_per_particle: float

    def to_dict(self) -> dict:
        """The numbers for ``edmd.json`` (no dataset)."""
        return fields_dict(self, leave_out=("dataset",))


def analyse_elastic(ds) -> ElasticRun:
    """An elastic run of :func:`edmd_elastic`: the collision frequency over the window from
    its second time to its last, in units of Enskog's with the Carnahan–Starling g2 (1 if CS's
    g2 is the fluid's), Z over the same window against CS's Z, the exact equilibrium identity
    Z − 1 = 4φ g2(σ) ν/ν_E between them, and D/D0 from the slope of ⟨Δr²⟩ between the last
    two times. u = 1, so interval averages combine with weights Δt (exact)."""

    phi = float(ds.attrs["packing_fraction"])
    times = ds.t.values
    keep = np.arange(times.size) >= 2
    dt = np.diff(times, prepend=0.0)[keep]
    g2 = dense.g2_carnahan_starling(phi)
    z_cs = dense.carnahan_starling_z(phi)
    z_vir, tail = virial_series_z(phi)
    freq = member_values(ds, "collision_frequency")[:, keep] @ dt / dt.sum()
    z = member_values(ds, "compressibility")[:, keep] @ dt / dt.sum()
    msd = member_values(ds, "msd")
    return ElasticRun(
        packing_fraction=phi,
        dataset=ds,
        g2_carnahan_starling=g2,
        z_carnahan_starling=z_cs,
        frequency_ratio=across_members(freq),
        z=across_members(z),
        z_ratio=across_members(z / z_cs),
        virial_identity=across_members((z - 1.0) / (4.0 * phi * g2 * freq)),
        z_virial=z_vir,
        z_virial_tail=tail,
        z_minus_virial=across_members(z - z_vir),
        frequency_ratio_virial=(z_vir - 1.0) / (z_cs - 1.0),
        D_over_D0=across_members((msd[:, -1] - msd[:, -2]) / (6.0 * (times[-1] - times[-2]))),
        collisions_per_particle=float(ds.collisions_per_particle.values[-1]),
    )


#: The panels of :func:`plot_elastic`: quantity → y label.
ELASTIC_PANELS = {
    "frequency_ratio": "collision frequency / Enskog (CS g2)",
    "z_ratio": "Z / Z_CS",
    "D_over_D0": "D / D0 (Enskog, first Sonine)",
}


def plot_elastic(runs, quantity: str, ax=None):
    """One quantity of :data:`ELASTIC_PANELS` of the elastic runs (:class:`ElasticRun`)
    against φ, with standard errors, beside 1; for the collision frequency and Z also the
    ±1 % band and the virial series through B10. Returns the Axes."""
    checks.choice("quantity", quantity, tuple(ELASTIC_PANELS))
    ax = axes(ax)
    runs = list(runs)
    phi = [r.packing_fraction for r in runs]
    values = [getattr(r, quantity) for r in runs]
    ax.errorbar(
        phi, [m.value for m in values], yerr=[m.stderr for m in values], fmt="ko", capsize=3,
    )  # fmt: skip
    ax.axhline(1.0, color="C1")
    if quantity != "D_over_D0":
        ax.axhspan(0.99, 1.01, color="C1", alpha=0.15, label="±1 %")
        vir = [
            r.frequency_ratio_virial if quantity == "frequency_ratio"
            else r.z_virial / r.z_carnahan_starling
            for r in runs
        ]  # fmt: skip
        ax.plot(phi, vir, "C2x-", label="virial series through B10")
        ax.legend()
    ax.set_xlabel("packing fraction φ")
    ax.set_ylabel(ELASTIC_PANELS[quantity])
    return ax


def haff_grid(epsilon, collisions, n_early=12, n_late=50) -> np.ndarray:
    """Times for a constant-ε run: ``n_early`` log-spaced to 𝒩 = 8 (the relaxation of a2),
    then ``n_late`` at equal steps of 𝒩 to ``collisions`` (Haff's 𝒩(t),
    :func:`~granulargas.analysis.common.haff_time`),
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
    return across_members(fit_slopes(lt, y)), float(fit_slopes(lt, th)[0])


def initial_cooling(ds, theory_u, collisions=1.0) -> Measured:
    """(1 − u)/(1 − u_theory) per member at the time where 𝒩 is closest to ``collisions``: the
    energy lost in the first collisions of the equilibrium initial state, where molecular
    chaos holds, relative to the kinetic theory's."""
    i = int(np.argmin(np.abs(ds.collisions_per_particle.values - collisions)))
    return across_members((1.0 - member_values(ds, "u")[:, i]) / (1.0 - theory_u[i]))


@dataclass(frozen=True)
class ShearModeMeasured:
    """The shear-mode indicator against linear hydrodynamics
    (:func:`granulargas.theory.dense.shear_mode`) in one constant-ε run."""

    #: the prediction of :func:`granulargas.theory.dense.shear_mode`: k, k_c, L_c,
    #: box_length (σ), stable, growth_per_collision, enhancement, …
    predicted: dict
    #: the 𝒩 window of the measurement (first, last), or None
    window_collisions: tuple | None = None
    #: stable box: the indicator's mean per member after three relaxation times
    measured_enhancement: Measured | None = None
    #: unstable box: the growth rate per collision fitted per member
    measured_growth_per_collision: Measured | None = None

    @property
    def stable(self) -> bool:
        """The box is below the critical size L_c."""
        return bool(self.predicted["stable"])

    @property
    def enhancement(self) -> float:
        """The predicted enhancement of the indicator in a stable box."""
        return self.predicted["enhancement"]

    @property
    def growth_per_collision(self) -> float:
        """The predicted growth (stable: relaxation) rate per collision."""
        return self.predicted["growth_per_collision"]

    def to_dict(self) -> dict:
        """The prediction's entries and the measured ones (a stable box: window_collisions
        and measured_enhancement; an unstable one: window_collisions and
        measured_growth_per_collision where they were measured)."""
        out = dict(self.predicted)
        if self.stable:
            out["window_collisions"] = self.window_collisions
            out["measured_enhancement"] = self.measured_enhancement
        elif self.measured_growth_per_collision is not None:
            out["window_collisions"] = self.window_collisions
            out["measured_growth_per_collision"] = self.measured_growth_per_collision
        return jsonable(out)


def _shear_mode_measured(ds, pred, homog) -> ShearModeMeasured:
    """The shear-mode indicator against :func:`~granulargas.theory.dense.shear_mode`: in a
    stable box its mean per member after three relaxation times (𝒩 >= 3/|rate|), in an
    unstable one the growth rate per collision fitted to ln(indicator) per member where the
    ensemble mean lies in [5, 200] (past the initial transient, before the flow saturates)."""
    nc = ds.collisions_per_particle.values
    fl = member_values(ds, "transverse_momentum")
    if pred["stable"]:
        keep = homog & (nc >= 3.0 / abs(pred["growth_per_collision"]))
        return ShearModeMeasured(
            predicted=dict(pred),
            window_collisions=(float(nc[keep][0]), float(nc[keep][-1])) if keep.any() else None,
            measured_enhancement=across_members(fl[:, keep].mean(axis=1)) if keep.sum() else None,
        )
    mean = fl.mean(axis=0)
    keep = (mean >= 5.0) & (mean <= 200.0) & (np.arange(nc.size) > 0)
    if keep.sum() < 3:
        return ShearModeMeasured(predicted=dict(pred))
    nm = member_values(ds, "collisions_per_particle")
    return ShearModeMeasured(
        predicted=dict(pred),
        window_collisions=(float(nc[keep][0]), float(nc[keep][-1])),
        measured_growth_per_collision=across_members(
            [fit_slopes(nm[m, keep], np.log(fl[m, keep]))[0] for m in range(fl.shape[0])]
        ),
    )


def run_edmd(n, packing_fraction, restitution, times, seed, ensemble, progress=False, **options):
    """:func:`granulargas.engines.edmd.simulate` with the shear-mode indicator
    (:func:`transverse_momentum`, recorded by a :class:`ShearModeRecorder`) added to the
    dataset as ``transverse_momentum`` (ensemble mean) and ``transverse_momentum_member``, so
    that the dataset alone can be analysed (and stored)."""
    flow = ShearModeRecorder()
    ds = edmd.simulate(
        n, packing_fraction, restitution, times, seed=seed, ensemble=ensemble, observers=[flow],
        progress=progress, **options,
    )  # fmt: skip
    fl = flow.values()
    name = "shear-mode indicator |j_perp(k)|^2/(N <v^2>) at k = 2 pi/L (1: equipartition)"
    ds["transverse_momentum"] = ("t", fl.mean(axis=0), {"units": "1", "long_name": name})
    ds["transverse_momentum_member"] = (
        ("member", "t"), fl, {"units": "1", "long_name": f"{name}, each ensemble member"},
    )  # fmt: skip
    return ds


@dataclass(frozen=True)
class RegimeEnd:
    """The last time of the homogeneous regime (:func:`homogeneous_regime`): t (τ_c(0)) and
    the collisions per particle then."""

    t: float
    collisions_per_particle: float


_BULKY = ("dataset", "dsmc", "theory", "theory_msd", "homogeneous")


@dataclass(frozen=True, kw_only=True)
class EdmdRun:
    """What every analysed EDMD run against DSMC and the theory holds (:class:`EdmdHaffRun`,
    :class:`EdmdViscoelasticRun`): the run's size, the datasets and the homogeneous regime."""

    key: ClassVar[str] = ""

    #: the packing fraction φ, the particles and the ensemble members of the EDMD run
    packing_fraction: float
    n_particles: int
    ensemble: int
    #: the EDMD result (:func:`run_edmd`) and the DSMC reference on the same times
    dataset: object = field(repr=False)
    dsmc: object = field(repr=False)
    #: the kinetic theory on the same times, and its ⟨Δr²⟩ (units D0 τ_c(0))
    theory: object = field(repr=False)
    theory_msd: np.ndarray = field(repr=False)
    #: the homogeneous regime, boolean array on ``t`` (:func:`homogeneous_regime`)
    homogeneous: np.ndarray = field(repr=False)
    #: its last time (t > 0)
    homogeneous_until: RegimeEnd
    #: the regime ended before the last time
    clustering_seen: bool

    def to_dict(self) -> dict:
        """The run's numbers for ``edmd.json``: its parameter first, then the fields in order
        (None where not measured left out); no datasets, theory or masks."""
        d = {k: v for k, v in fields_dict(self, leave_out=_BULKY).items() if v is not None}
        return {self.key: d.pop(self.key), **d}

    def _mark_regime(self, ax, x):
        h = self.homogeneous
        if not h.all():
            ax.axvspan(x[np.argmin(h)], x[-1], color="0.85", zorder=0, label="clustering")

    def _msd_slope_points(self, ax, log_msd: bool) -> None:
        """The local slopes of ⟨Δr²⟩ (:func:`local_msd_slopes`) of EDMD and of its DSMC
        reference, with standard errors over the members."""
        t = self.dataset.t.values
        for members, fmt, label in ((member_values(self.dataset, "msd"), "ko", "EDMD"),
                                    (member_values(self.dsmc, "msd"), "s", "DSMC")):  # fmt: skip
            tm, s, e = local_msd_slopes(t, members, log_msd=log_msd)
            ax.errorbar(tm, s, yerr=e, fmt=fmt, ms=3, label=label)


def _common(ds, ref, th, th_msd, homog, until) -> dict:
    """The fields of :class:`EdmdRun` of a run."""
    return {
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
    }


def _regime_info(ds):
    homog = homogeneous_regime(ds, member_values(ds, "transverse_momentum"))
    h = homog & (np.arange(ds.sizes["t"]) > 0)
    last = int(np.flatnonzero(h)[-1])
    until = RegimeEnd(
        t=float(ds.t.values[last]),
        collisions_per_particle=float(ds.collisions_per_particle.values[last]),
    )
    return homog, h, last, until


def edmd_haff(
    epsilon=0.9, packing_fraction=0.05, n=5_000, ensemble=8, collisions=100.0, tc=1e-5,
    dsmc_n=50_000, dsmc_ensemble=8, seed=61, scaling_from=20.0,
):  # fmt: skip
    """Constant ε with EDMD to ``collisions`` per particle (:func:`haff_grid`), and DSMC at the
    same ε and times as the reference for a2; analysed by :func:`analyse_haff`."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    model = models.Constant(eps)
    times = haff_grid(eps, collisions)
    ds = run_edmd(n, packing_fraction, model, times, seed, ensemble, tc=tc)
    ref = dsmc.simulate(
        dsmc_n, model, times, seed=seed, ensemble=dsmc_ensemble, packing_fraction=packing_fraction,
        progress=False,
    )  # fmt: skip
    return analyse_haff(ds, ref, scaling_from)


@dataclass(frozen=True, kw_only=True)
class EdmdHaffRun(EdmdRun):
    """Constant ε by EDMD against DSMC and the kinetic theory (:func:`analyse_haff`), in the
    homogeneous regime; the scaling state is its part with 𝒩 >= ``scaling_from``. Times in
    τ_c(0), u = T/T0, frequencies in units of Enskog's for a Maxwellian, ⟨Δr²⟩ in D0 τ_c(0)."""

    key: ClassVar[str] = "epsilon"

    #: the constant restitution coefficient
    epsilon: float
    #: the 𝒩 from which the scaling state is sampled
    scaling_from: float
    #: the largest |u/u_theory − 1| in the regime, in standard errors, and its z_limit
    u_rel_max: float
    u_z_max: float
    u_z_limit: float
    #: u/u_theory and u at the end of the regime
    u_ratio_last: Measured
    u_last: float
    #: a2 and a3 of the scaling state, EDMD and DSMC over the same times
    a2: Measured
    a3: Measured
    a2_dsmc: Measured
    a3_dsmc: Measured
    #: the first-Sonine a2 and the theory's late a2 (both ``moments``)
    a2_first_sonine: float
    a2_theory: float
    #: the collision frequency of the scaling state and the theory's R(a2) = 1 − a2/16 + …
    collision_frequency: Measured
    collision_frequency_theory: float
    #: −d ln u/d𝒩 (per member) and the theory's (2/3)(8π)^{-1/2} μ2/R
    cooling_per_collision: Measured
    cooling_per_collision_theory: float
    #: the largest fraction of collisions the TC model made elastic
    tc_elastic_fraction: float
    #: (1 − u)/(1 − u_theory) at 𝒩 = 1 (:func:`initial_cooling`)
    initial_cooling: Measured
    #: the shear mode against linear hydrodynamics
    shear_mode: ShearModeMeasured
    #: the fit window (t) of dMSD/d ln t, and the slope of EDMD, DSMC, the theory and the
    #: Maxwellian ``msd_constant`` there; its t → ∞ limit 12/((1 + ε) γ0)
    msd_window: tuple
    msd_log_slope: Measured
    msd_log_slope_dsmc: Measured
    msd_log_slope_theory: float
    msd_log_slope_paper: float
    msd_log_slope_asymptotic_paper: float

    def plot_u(self, ax=None):
        """u/u_theory of EDMD and DSMC against t (log axis), standard errors; grey: clustering.
        Returns the Axes."""
        ax = axes(ax)
        ds, ref, th = self.dataset, self.dsmc, self.theory
        t = ds.t.values
        ax.errorbar(t[1:], ds.u.values[1:] / th.u[1:], yerr=ds.u_stderr.values[1:] / th.u[1:],
                    fmt="ko", ms=3, label="EDMD")  # fmt: skip
        ax.errorbar(t[1:], ref.u.values[1:] / th.u[1:], yerr=ref.u_stderr.values[1:] / th.u[1:],
                    fmt="s", color="C0", ms=3, label="DSMC")  # fmt: skip
        ax.axhline(1.0, color="C1", label="kinetic theory (constant ε)")
        self._mark_regime(ax, t)
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel(r"$u\ /\ u_{\rm theory}$")
        plotting.legend(ax, frameon=True)
        return ax

    def plot_a2(self, ax=None):
        """a2 of EDMD and DSMC against 𝒩, the theory's and the first-Sonine a2. Returns the
        Axes."""
        ax = axes(ax)
        ds, ref, th = self.dataset, self.dsmc, self.theory
        nc = ds.collisions_per_particle.values
        ax.errorbar(nc[1:], ds.a2.values[1:], yerr=ds.a2_stderr.values[1:], fmt="ko", ms=3,
                    label="EDMD")  # fmt: skip
        ax.errorbar(ref.collisions_per_particle.values[1:], ref.a2.values[1:],
                    yerr=ref.a2_stderr.values[1:], fmt="s", color="C0", ms=3,
                    label="DSMC")  # fmt: skip
        ax.plot(th.collisions_per_particle, th.a2, "C1-", label="kinetic theory")
        ax.axhline(self.a2_first_sonine, color="C1", ls=":", label="first Sonine")
        self._mark_regime(ax, nc)
        ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
        ax.set_ylabel(r"$a_2$")
        plotting.legend(ax, frameon=True)
        return ax

    def plot_indicators(self, ax=None):
        """The clustering indicators (ensemble means) against 𝒩, log y: the transverse
        momentum at 2π/L with linear hydrodynamics, S(2π/L)/S_CS(0), the count variance, and
        the limits of the homogeneous regime. Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        nc = ds.collisions_per_particle.values
        s0 = s0_carnahan_starling(self.packing_fraction)
        ax.plot(nc, ds.transverse_momentum.values, "C3-", label="transverse momentum at 2π/L")
        ax.plot(nc, ds.s_k_min.values / s0, "C2-", label="S(2π/L) / S_CS(0)")
        ax.plot(nc, ds.density_variance.values / ds.density_variance.values[0], "C4-",
                label="count variance (4σ grid) / initial")  # fmt: skip
        sm = self.shear_mode
        if sm.stable:
            ax.axhline(sm.enhancement, color="C3", ls="--", lw=0.8,
                       label="linear hydrodynamics (stable box)")  # fmt: skip
        elif sm.window_collisions:
            n0 = sm.window_collisions[0]
            i0 = int(np.argmin(np.abs(nc - n0)))
            f0 = ds.transverse_momentum.values[i0]
            ax.plot(nc[i0:], f0 * np.exp(sm.growth_per_collision * (nc[i0:] - n0)), "C3--",
                    lw=0.8, label="linear hydrodynamics: growth rate")  # fmt: skip
        ax.axhline(FLOW_MAX, color="C3", ls=":", label="limit of the homogeneous regime: momentum")
        ax.axhline(S_K_MAX, color="C2", ls=":", label="limit of the homogeneous regime: S(k)")
        ax.set_yscale("log")
        self._mark_regime(ax, nc)
        ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
        ax.set_ylabel("clustering indicators (ensemble means)")
        plotting.legend(ax, frameon=True)
        return ax

    def plot_msd_slope(self, ax=None):
        """The local dMSD/d ln t of EDMD and DSMC against t, the theory's, the Maxwellian's
        and its t → ∞ limit. Returns the Axes."""
        ax = axes(ax)
        t = self.dataset.t.values
        self._msd_slope_points(ax, log_msd=False)
        tm, s, _ = local_msd_slopes(t, self.theory_msd, log_msd=False)
        ax.plot(tm, s, "C1-", label="kinetic theory (diffusion.msd)")
        tm, s, _ = local_msd_slopes(t, diffusion.msd_constant(t, self.epsilon), log_msd=False)
        ax.plot(tm, s, "C1--", label="Maxwellian (msd_constant)")
        ax.axhline(self.msd_log_slope_asymptotic_paper, color="C1", ls=":",
                   label="t → ∞: 12/((1+ε)γ0)")  # fmt: skip
        self._mark_regime(ax, t)
        ax.set_xscale("log")
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel(r"d⟨Δr²⟩/d ln t  (units $D_0\,\tau_c(0)$)")
        plotting.legend(ax, frameon=True)
        return ax

    def plot_msd(self, ax=None):
        """⟨Δr²⟩ of EDMD, DSMC, the theory and the Maxwellian ∝ ln(1 + γ0 t) against t (log
        axis: ln t growth is a straight line). Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values[1:]
        ax.errorbar(t, ds.msd.values[1:], yerr=ds.msd_stderr.values[1:],
                    fmt="ko", ms=3, label=f"EDMD ε = {self.epsilon}")  # fmt: skip
        ax.plot(t, self.dsmc.msd.values[1:], "C0:", label="DSMC")
        ax.plot(t, self.theory_msd[1:], "C1-", label="kinetic theory (diffusion.msd)")
        ax.plot(t, diffusion.msd_constant(t, self.epsilon), "C1--",
                label="Maxwellian ∝ ln(1 + γ0 t)")  # fmt: skip
        self._mark_regime(ax, ds.t.values)
        ax.set_xscale("log")
        ax.set_xlabel(r"$t\ /\ \tau_c(0)$  (log scale: ln t growth is a straight line)")
        ax.set_ylabel(r"⟨Δr²⟩ / ($D_0\,\tau_c(0)$)")
        plotting.legend(ax)
        return ax


def analyse_haff(ds, ref, scaling_from=20.0) -> EdmdHaffRun:
    """Constant ε: EDMD ``ds`` (from :func:`run_edmd`) against DSMC ``ref`` (same times) and the
    kinetic theory (constant model). Every comparison uses only the homogeneous regime
    (:func:`homogeneous_regime`); the scaling state is its part with 𝒩 >= ``scaling_from``.
    Returns an :class:`EdmdHaffRun`: the datasets, the theory and its MSD, the end of the
    regime, u/u_theory − 1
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
            f"the homogeneous regime ends at 𝒩 = {until.collisions_per_particle:.1f}, before "
            f"a scaling state from 𝒩 = {scaling_from} could be sampled"
        )
    ru, eu = ratio_series(ds.u.values, ds.u_stderr.values, th.u)
    nm = member_values(ds, "collisions_per_particle")[:, scaling]
    lu = np.log(member_values(ds, "u")[:, scaling])
    per = [-fit_slopes(nm[m], lu[m])[0] for m in range(nm.shape[0])]
    a2_th = float(th.a2[-1])
    rate_th = 2.0 / 3.0 * th.mu2[-1] / math.sqrt(8.0 * math.pi) / moments.frequency_ratio(a2_th)
    late = scaling & (nc >= 0.5 * (scaling_from + nc[last]))
    th_msd = diffusion.msd(th)
    msd = member_values(ds, "msd")
    slope, slope_th = _msd_fits(msd, times, late, th_msd, log_slope=False)
    _, slope_paper = _msd_fits(msd, times, late, diffusion.msd_constant(times, eps), False)
    slope_dsmc, _ = _msd_fits(member_values(ref, "msd"), times, late, th_msd, log_slope=False)
    gamma0 = (1.0 - eps * eps) / 6.0
    phi = float(ds.attrs["packing_fraction"])
    box = (ds.attrs["n_particles"] * math.pi / (6.0 * phi)) ** (1.0 / 3.0)
    return EdmdHaffRun(
        epsilon=eps,
        **_common(ds, ref, th, th_msd, homog, until),
        scaling_from=scaling_from,
        u_rel_max=float(np.max(np.abs(ru[h]))),
        u_z_max=float(np.max(np.abs(ru[h] / eu[h]))),
        u_z_limit=z_limit(int(ds.attrs["ensemble"]), int(h.sum())),
        u_ratio_last=Measured(float(ru[last] + 1.0), float(eu[last])),
        u_last=float(ds.u.values[last]),
        a2=window(ds, "a2", scaling),
        a3=window(ds, "a3", scaling),
        a2_dsmc=window(ref, "a2", scaling),
        a3_dsmc=window(ref, "a3", scaling),
        a2_first_sonine=float(moments.haff_a2(eps)),
        a2_theory=a2_th,
        collision_frequency=window(ds, "collision_frequency", scaling),
        collision_frequency_theory=float(moments.frequency_ratio(a2_th)),
        cooling_per_collision=across_members(per),
        cooling_per_collision_theory=float(rate_th),
        tc_elastic_fraction=float(np.nanmax(ds.tc_elastic_fraction.values)),
        initial_cooling=initial_cooling(ds, th.u),
        shear_mode=_shear_mode_measured(ds, shear_mode(rate_th, phi, box), homog),
        msd_window=(float(times[late][0]), float(times[late][-1])),
        msd_log_slope=slope,
        msd_log_slope_dsmc=slope_dsmc,
        msd_log_slope_theory=slope_th,
        msd_log_slope_paper=slope_paper,
        # t → ∞: dMSD/d ln t → 6 t D = 12/((1 + ε) γ0) for a Maxwellian (msd_constant)
        msd_log_slope_asymptotic_paper=12.0 / ((1.0 + eps) * gamma0),
    )


def edmd_viscoelastic(
    delta=0.1, packing_fraction=0.05, n=5_000, ensemble=8, t_max=1e4, dsmc_n=50_000,
    dsmc_ensemble=8, seed=71,
):  # fmt: skip
    """Viscoelastic spheres (exact ε) with EDMD and DSMC on one log grid to ``t_max``; analysed
    by :func:`analyse_viscoelastic`."""
    model = models.Viscoelastic(delta)
    times = dsmc.log_times(t_max, 48, t_min=0.05)
    ds = run_edmd(n, packing_fraction, model, times, seed, ensemble)
    ref = dsmc.simulate(
        dsmc_n, model, times, seed=seed, ensemble=dsmc_ensemble, packing_fraction=packing_fraction,
        progress=False,
    )  # fmt: skip
    return analyse_viscoelastic(ds, ref)


@dataclass(frozen=True, kw_only=True)
class EdmdViscoelasticRun(EdmdRun):
    """Viscoelastic spheres by EDMD against DSMC (same times) and ``kinetics.solve(model=
    "full")`` (:func:`analyse_viscoelastic`), in the homogeneous regime. Times in τ_c(0),
    u = T/T0, ⟨Δr²⟩ in D0 τ_c(0). ``u_vs_dsmc_*``/``u_vs_full_*`` and ``a2_vs_*``: against DSMC
    and against the full theory."""

    key: ClassVar[str] = "delta"

    #: the dissipation parameter δ
    delta: float
    #: u at the end of the regime, and (1 − u)/(1 − u_full) at 𝒩 = 1
    u_last: float
    initial_cooling: Measured
    #: the largest |u/u_ref − 1| in the regime, in standard errors, and u/u_ref at its end
    u_vs_dsmc_rel_max: float
    u_vs_dsmc_z_max: float
    u_vs_dsmc_last: Measured
    u_vs_full_rel_max: float
    u_vs_full_z_max: float
    u_vs_full_last: Measured
    #: the largest |a2 − a2_ref| in the regime, in standard errors, and whether every time is
    #: within statistics plus A2_TOLERANCE of |a2_ref|
    a2_vs_dsmc_abs_max: float
    a2_vs_dsmc_z_max: float
    a2_vs_dsmc_within: bool
    a2_vs_full_abs_max: float
    a2_vs_full_z_max: float
    a2_vs_full_within: bool
    #: the Student-t (Bonferroni) limits of those largest deviations
    z_limit_dsmc: float
    z_limit_full: float
    #: the largest |a3| in the regime
    a3_abs_max: float
    #: ν/ν_E over the last decade of the regime
    collision_frequency_late: Measured
    #: ⟨Δr²⟩ increments from t = 100 to the end of the regime (None where the regime ends
    #: before): the window, EDMD/theory, EDMD/DSMC, DSMC/theory
    msd_increment_window: tuple | None = None
    msd_ratio_full: Measured | None = None
    msd_ratio_dsmc: Measured | None = None
    msd_ratio_dsmc_full: Measured | None = None
    #: the local exponent d ln MSD/d ln t over the last decade of the regime: its window,
    #: EDMD (per member), the theory's and DSMC's (the same fit)
    msd_window: tuple
    msd_exponent: Measured
    msd_exponent_full: float
    msd_exponent_dsmc: Measured

    def _finish(self, ax):
        ax.set_xscale("log")
        ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
        self._mark_regime(ax, self.dataset.t.values)
        plotting.legend(ax, frameon=True)
        return ax

    def plot_u(self, ax=None):
        """u/u_full of EDMD and DSMC against t (log axis), standard errors; grey: clustering.
        Returns the Axes."""
        ax = axes(ax)
        th = self.theory
        t = self.dataset.t.values
        for d, fmt, label in ((self.dataset, "ko", "EDMD"), (self.dsmc, "s", "DSMC")):
            ax.errorbar(t[1:], d.u.values[1:] / th.u[1:], yerr=d.u_stderr.values[1:] / th.u[1:],
                        fmt=fmt, ms=3, label=label)  # fmt: skip
        ax.axhline(1.0, color="C1", label='theory, model="full"')
        ax.set_ylabel(r"$u\ /\ u_{\rm full}$")
        return self._finish(ax)

    def plot_a2(self, ax=None):
        """a2 of EDMD, DSMC and the full theory against t. Returns the Axes."""
        ax = axes(ax)
        t = self.dataset.t.values
        for d, fmt, label in ((self.dataset, "ko", "EDMD"), (self.dsmc, "s", "DSMC")):
            ax.errorbar(t[1:], d.a2.values[1:], yerr=d.a2_stderr.values[1:], fmt=fmt, ms=3,
                        label=label)  # fmt: skip
        ax.plot(t[1:], self.theory.a2[1:], "C1-", label='theory, model="full"')
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_ylabel(r"$a_2$")
        return self._finish(ax)

    def plot_msd_exponent(self, ax=None):
        """The local exponent d ln⟨Δr²⟩/d ln t of EDMD and DSMC, the theory's, and 1/6.
        Returns the Axes."""
        ax = axes(ax)
        t = self.dataset.t.values
        self._msd_slope_points(ax, log_msd=True)
        tm, s, _ = local_msd_slopes(t, self.theory_msd, log_msd=True)
        ax.plot(tm, s, "C1-", label="theory (diffusion.msd, full)")
        ax.axhline(1.0 / 6.0, color="C1", ls=":", label="t → ∞: 1/6")
        ax.set_ylabel("d ln⟨Δr²⟩ / d ln t")
        return self._finish(ax)

    def plot_msd(self, ax=None, color=None):
        """⟨Δr²⟩ of EDMD (points, labelled by δ), the theory (line), DSMC (dotted) and
        ∝ t^{1/6} through the theory's last value (dashed), in ``color``, on log–log axes'
        data (the caller sets scales, labels and the legend). Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values[1:]
        ax.errorbar(t, ds.msd.values[1:], yerr=ds.msd_stderr.values[1:], fmt="o", color=color,
                    ms=3, label=f"EDMD δ = {self.delta}")  # fmt: skip
        ax.plot(t, self.theory_msd[1:], "-", color=color)
        ax.plot(t, self.dsmc.msd.values[1:], ":", color=color)
        ax.plot(t, self.theory_msd[-1] * (t / t[-1]) ** (1.0 / 6.0), "--", color=color, lw=0.8)
        return ax


def analyse_viscoelastic(ds, ref) -> EdmdViscoelasticRun:
    """Viscoelastic: EDMD ``ds`` against DSMC ``ref`` (same times) and
    ``kinetics.solve(model="full")``, in the homogeneous regime (:func:`homogeneous_regime`).
    Returns an :class:`EdmdViscoelasticRun`: the datasets, the theory and its MSD, the end of
    the regime; u and a2 against DSMC and the theory (largest deviation, relative or absolute
    and in standard errors; u at the end of the regime); the collision frequency (units of
    Enskog's) over the last decade of the regime; ⟨Δr²⟩ against the theory's and DSMC's
    (increments from t = 100 τ_c(0) to the end of the regime, so that the ballistic offset
    cancels); and the local exponent d ln MSD/d ln t fitted over the last decade of the
    regime, per member, against the same fit of the theory's and of DSMC's MSD (t → ∞:
    1/6)."""
    delta = float(ds.attrs["delta"])
    times = ds.t.values
    th = kinetics.solve(delta, times, "full")
    th_msd = diffusion.msd(th)
    homog, h, last, until = _regime_info(ds)
    t_last = times[last]
    row = {
        "delta": delta,
        **_common(ds, ref, th, th_msd, homog, until),
        "u_last": float(ds.u.values[last]),
        "initial_cooling": initial_cooling(ds, th.u),
    }
    u, ue = ds.u.values, ds.u_stderr.values
    min_ensemble = min(int(ds.attrs["ensemble"]), int(ref.attrs["ensemble"]))
    for name, other, other_err in (
        ("dsmc", ref.u.values, ref.u_stderr.values),
        ("full", th.u, None),
    ):
        r, e = ratio_series(u, ue, other, other_err)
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
        ensemble = ds.attrs["ensemble"] if name == "full" else min_ensemble
        z = z_limit(int(ensemble), int(h.sum()))
        row[f"a2_vs_{name}_within"] = bool(
            np.all(np.abs(d[h]) <= z * e[h] + A2_TOLERANCE * np.abs(other[h]))
        )
    # the largest deviation over the regime's times is judged against the Student-t quantile
    # with a Bonferroni correction for that many times (analysis.common.z_limit)
    row["z_limit_dsmc"] = z_limit(int(min_ensemble), int(h.sum()))
    row["z_limit_full"] = z_limit(int(ds.attrs["ensemble"]), int(h.sum()))
    row["a3_abs_max"] = float(np.max(np.abs(ds.a3.values[h])))
    late = h & (times >= t_last / 10.0)
    row["collision_frequency_late"] = window(ds, "collision_frequency", late)
    a = int(np.argmin(np.abs(times - 100.0)))
    if times[a] < t_last:
        inc = member_values(ds, "msd")[:, last] - member_values(ds, "msd")[:, a]
        inc_dsmc = member_values(ref, "msd")[:, last] - member_values(ref, "msd")[:, a]
        row["msd_increment_window"] = (float(times[a]), float(t_last))
        row["msd_ratio_full"] = across_members(inc / (th_msd[last] - th_msd[a]))
        row["msd_ratio_dsmc"] = ratio_of_means(inc, inc_dsmc)
        row["msd_ratio_dsmc_full"] = across_members(inc_dsmc / (th_msd[last] - th_msd[a]))
    slope, slope_th = _msd_fits(member_values(ds, "msd"), times, late, th_msd, log_slope=True)
    slope_dsmc, _ = _msd_fits(member_values(ref, "msd"), times, late, th_msd, log_slope=True)
    row["msd_window"] = (float(times[late][0]), float(times[late][-1]))
    row["msd_exponent"] = slope
    row["msd_exponent_full"] = slope_th
    row["msd_exponent_dsmc"] = slope_dsmc
    return EdmdViscoelasticRun(**row)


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
