"""Clustering in EDMD: the paper's last claim (section 5: clustering may be retarded for
viscoelastic particles, and the crossover happens at similar 𝒯_c = T0/T where 𝒩_c differs),
as runs and their typed results.

* The matched systems: :func:`mean_first_epsilon` (the mean ε of the collisions of a
  Maxwellian gas at T0), :func:`matched_delta` (the δ whose viscoelastic gas starts at a
  given mean ε) and :func:`systems` (constant ε beside its matched viscoelastic gas).
* The runs: :func:`run` (an EDMD ensemble with the collective fields, to a stated 𝒩 or 𝒯 of
  the homogeneous gas, :func:`time_for_collisions`, :func:`time_for_temperature`; member 0
  takes :func:`density_slice` s) and :func:`analyse` (a :class:`ClusteringRun`: its onsets
  and transient, :mod:`granulargas.analysis.onsets`, against the linear theory);
  :func:`pairs` pairs each constant-ε run with its matched viscoelastic one by key.
* A box against the linear theory: :func:`box_check` (a :class:`BoxCheck`).
* The panels of the figures, one Axes each (``ax=None``: a new figure; each returns the
  Axes): :meth:`ClusteringRun.plot_onset`, :meth:`ClusteringRun.plot_structure_factor`,
  :meth:`BoxCheck.plot` and :func:`plot_slice` of a :class:`SlicePanel`
  (:func:`slice_panels`). The report (:mod:`granulargas.report.clustering`) composes them
  into its figures.

Layer 4 (analysis): imports the layers below (foundation, models, theory, engines).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import integrate, optimize

from granulargas import checks, io, models
from granulargas.analysis.common import Measured, across_members, member_values, pyplot
from granulargas.analysis.onsets import (
    SHEAR_ONSET,
    Crossover,
    Transient,
    density_onset,
    grid_index,
    shear_onset,
    transient,
)
from granulargas.engines import driver, edmd
from granulargas.theory import dense, kinetics, stability

# -- the matched systems ---------------------------------------------------------------------


def mean_first_epsilon(restitution, u: float = 1.0) -> float:
    """The mean ε of the collisions of a Maxwellian gas at temperature ``u`` = T/T0: the
    normal impact velocity g of colliding pairs has the density ∝ g e^{−g²/(4u)} (velocities
    in (T0/m)^{1/2}: g is a component of the relative velocity, of variance 2u, weighted by
    the collision rate ∝ g), so ⟨ε⟩ = ∫ ε(g) g e^{−g²/4u} dg / (2u)."""
    models.check_law("restitution", restitution)
    u = checks.scalar("u", u, low=0.0, low_open=True)
    if restitution.constant_epsilon is not None:
        return float(restitution.constant_epsilon)
    # in x = g²/(4u): ⟨ε⟩ = ∫_0^∞ ε(2 (u x)^{1/2}) e^{−x} dx, split where ε is not smooth
    kinks = sorted({b * b / (4.0 * u) for b in restitution.breakpoints if b * b < 4e3 * u})
    edges = [0.0, *kinks, np.inf]
    return float(
        sum(
            integrate.quad(
                lambda x: float(restitution(2.0 * math.sqrt(u * x))) * math.exp(-x), a, b,
                epsabs=1e-13, epsrel=1e-12, limit=200,
            )[0]
            for a, b in itertools.pairwise(edges)
        )
    )  # fmt: skip


def matched_delta(epsilon: float, *, method: str = "exact", end: str = "force") -> float:
    """The δ of the viscoelastic gas whose collisions at T0 have the mean ε ``epsilon``
    (:func:`mean_first_epsilon`), in (0.5, 1)."""
    eps = checks.scalar("epsilon", epsilon, low=0.5, high=1.0, low_open=True, high_open=True)

    def gap(delta):
        return mean_first_epsilon(models.Viscoelastic(delta, method, end)) - eps

    hi = 0.05
    while gap(hi) > 0:
        hi *= 2.0
        if hi > 100:
            raise ValueError(f"no δ reaches a mean ε of {eps}")
    return float(optimize.brentq(gap, 0.0, hi, xtol=1e-14, rtol=1e-13))


class System(NamedTuple):
    """One system of the study: its ``label``, its ``restitution`` model and the mean ε at T0
    (``epsilon``) it is matched at."""

    label: str
    restitution: object
    epsilon: float


def systems(epsilons=(0.9, 0.8)) -> list[System]:
    """The compared systems: for each ε, constant ε and the viscoelastic gas of the same mean
    ε at T0 (:func:`matched_delta`), in that order."""
    out = []
    for eps in epsilons:
        eps = checks.scalar("epsilon", eps, low=0.5, high=1.0, low_open=True, high_open=True)
        out.append(System(f"constant ε = {eps:g}", models.Constant(eps), eps))
        delta = matched_delta(eps)
        out.append(System(f"viscoelastic δ = {delta:.4f}", models.Viscoelastic(delta), eps))
    return out


# -- the runs ---------------------------------------------------------------------------------


def time_for_collisions(restitution, collisions: float) -> float:
    """The time (τ_c(0)) at which the homogeneous gas would have ``collisions`` per particle
    (:func:`granulargas.engines.driver.expected_collisions`: Haff's law, or the zero order of
    the viscoelastic gas), by root finding in ln t."""
    coll = checks.scalar("collisions", collisions, low=0.0, low_open=True)

    def gap(s):
        return driver.expected_collisions(restitution, math.exp(s)) - coll

    top = math.log(kinetics.T_MAX)
    if gap(top) < 0:
        raise ValueError(f"collisions = {coll:g} is out of range for {restitution}: the "
                         f"homogeneous gas has fewer by t = {kinetics.T_MAX:g}")  # fmt: skip
    return float(math.exp(optimize.brentq(gap, math.log(coll) - 5.0, top, xtol=1e-12)))


def time_for_temperature(restitution, tau_T: float) -> float:
    """The time (τ_c(0)) at which the homogeneous gas would have cooled to 𝒯 = T0/T =
    ``tau_T`` (:func:`granulargas.engines.driver.expected_u`), by root finding in ln t."""
    tt = checks.scalar("tau_T", tau_T, low=1.0, low_open=True)
    if models.check_law("restitution", restitution).constant_epsilon == 1.0:
        raise ValueError("restitution: an elastic gas does not cool; give collisions instead")

    def gap(s):
        return math.log(driver.expected_u(restitution, math.exp(s))) + math.log(tt)

    top = math.log(kinetics.T_MAX)
    if gap(top) > 0:
        raise ValueError(f"tau_T = {tt:g} is out of range: not reached by t = {kinetics.T_MAX:g}")
    return float(math.exp(optimize.brentq(gap, -20.0, top, xtol=1e-12)))


def density_slice(positions, box_length, *, thickness: float = 0.25, bins: int | None = None):
    """The particle density in the slab of relative ``thickness`` about z = L/2, on a
    ``bins`` × ``bins`` grid in (x, y), over its mean: array (bins, bins). ``bins`` None:
    about 8 particles per bin on average, (N · thickness/8)^{1/2} (at least 4)."""
    r = checks.array("positions", positions, min_value=None)
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    thickness = checks.scalar("thickness", thickness, low=0.0, high=1.0, low_open=True)
    if bins is None:
        bins = max(4, round(math.sqrt(r.shape[0] * thickness / 8.0)))
    bins = checks.integer("bins", bins, low=1, high=4096)
    w = np.mod(r, box)
    keep = np.abs(w[:, 2] - 0.5 * box) < 0.5 * thickness * box
    h, _, _ = np.histogram2d(w[keep, 0], w[keep, 1], bins=bins, range=[[0, box], [0, box]])
    mean = h.mean()
    return h / mean if mean > 0 else h


def run(restitution, n_particles, packing_fraction, collisions=None, *, tau_T=None,
        ensemble=4, seed=0,
        points=48, slices_at=(), snapshots=None, progress=False, structure=True):  # fmt: skip
    """One system: an EDMD ensemble with the collective fields observed at ``points``
    log-spaced times from 0.5 τ_c(0) to the time of ``collisions`` per particle
    (:func:`time_for_collisions`) or of the temperature-based time ``tau_T``
    (:func:`time_for_temperature`; one of the two), plus t = 0. Member 0, at the first
    recorded time its 𝒩
    reaches each of ``slices_at``, adds a :func:`density_slice` to the result (variable
    ``density_slice`` on (``slice``, ``sx``, ``sy``), with ``slice_collisions``, ``slice_t``,
    ``slice_tau_T``; NaN where the run ends first) and, with ``snapshots`` (a path), a GSD
    frame there (for OVITO). Returns the ``xarray.Dataset``."""
    import xarray as xr

    if (collisions is None) == (tau_T is None):
        raise ValueError("give one of collisions and tau_T")
    if collisions is not None:
        t_max = time_for_collisions(restitution, collisions)
    else:
        t_max = time_for_temperature(restitution, tau_T)
    times = driver.log_times(t_max, n=points, t_min=min(0.5, t_max / 2))
    marks = sorted(checks.scalar("slices_at", x, low=0.0) for x in slices_at)
    bins = max(4, round(math.sqrt(int(n_particles) * 0.25 / 8.0)))  # density_slice's default
    path = None if snapshots is None else checks.output_path("snapshots", snapshots)
    taken: dict[int, tuple] = {}

    def slicer(sim, obs):
        if sim.seed != seed:  # member 0 runs with the seed itself
            return
        for q, mark in enumerate(marks):
            if q not in taken and obs.collisions_per_particle >= mark:
                taken[q] = (obs.collisions_per_particle, obs.t, 1.0 / obs.u,
                            density_slice(sim.positions(), sim.box_length, bins=bins))  # fmt: skip
                if path is not None:
                    sim.write_snapshot(path, mode="a" if len(taken) > 1 else "w")

    ds = edmd.simulate(
        n_particles, packing_fraction, restitution, times, seed=seed, ensemble=ensemble,
        structure=structure, progress=progress, observers=[slicer] if marks else [],
    )  # fmt: skip
    if marks:
        empty = (math.nan, math.nan, math.nan, np.full((bins, bins), math.nan))
        got = [taken.get(q, empty) for q in range(len(marks))]
        box = edmd.length_of(ds.attrs | {"n_particles": n_particles,
                                         "packing_fraction": packing_fraction})  # fmt: skip
        centres = (np.arange(bins) + 0.5) * box / bins
        ds = ds.assign_coords(
            slice_collisions=("slice", [g[0] for g in got],
                              {"units": "1", "long_name": "collisions per particle of a slice"}),
            slice_t=("slice", [g[1] for g in got],
                     {**io.reduced_units("tau_c(0)"), "long_name": "time of a slice"}),
            slice_tau_T=("slice", [g[2] for g in got],
                         {**io.reduced_units("T0/T"), "long_name": "T0/T of a slice"}),
            sx=("sx", centres, {**io.reduced_units("sigma"), "long_name": "x of a bin centre"}),
            sy=("sy", centres, {**io.reduced_units("sigma"), "long_name": "y of a bin centre"}),
        )  # fmt: skip
        ds["density_slice"] = xr.DataArray(
            np.stack([g[3] for g in got]), dims=("slice", "sx", "sy"),
            attrs={"units": "1", "long_name": "density over its mean in the slab of L/4 about "
                   "z = L/2, member 0"},
        )  # fmt: skip
    return ds


# -- the analysed run -------------------------------------------------------------------------


@dataclass
class LinearShear:
    """The linear theory's shear energy E_⊥(2π/L) of a box with thermal noise
    (:func:`granulargas.theory.fluctuations.shear_energy`) on a grid of 𝒩: float arrays of one
    length."""

    #: collisions per particle 𝒩 of the homogeneous gas
    collisions: np.ndarray
    #: 𝒯 = T0/T of the homogeneous gas at those 𝒩
    tau_T: np.ndarray
    #: E_⊥(2π/L) over equipartition
    e_transverse: np.ndarray


@dataclass
class ClusteringRun:
    """One system's run (:func:`run`) analysed against the linear theory (:func:`analyse`).
    Lengths in σ; 𝒩 collisions per particle, 𝒯 = T0/T."""

    #: the system's name (:class:`System`), the key the report shows and looks it up by
    label: str
    #: the index of its ε among the study's (its colour, and the key of its pair: :func:`pairs`)
    index: int
    #: the mean ε at T0 the system is matched at
    epsilon: float
    #: whether ε depends on the impact speed (the study's viscoelastic spheres)
    viscoelastic: bool
    #: the restitution model
    restitution: object
    #: the run: an ``xarray.Dataset`` of :func:`run`
    dataset: object
    box_length: float
    n_particles: int
    packing_fraction: float
    #: the critical box sides of the shear (L_⊥) and heat (L_∥) modes at T0
    L_shear: float
    L_heat: float
    #: the onsets (:func:`granulargas.analysis.onsets.shear_onset`, ``density_onset``)
    shear: Crossover
    density: Crossover
    #: the rise and fall of the count variance on cells of ≈ 4σ
    transient: Transient
    #: the linear theory's E_⊥(2π/L) against 𝒩 and 𝒯
    linear: LinearShear
    #: the linear theory's 𝒩 of the shear onset (``stability.onset``)
    linear_onset: float
    #: mode ("shear", "heat") → when the box is stable again
    #: (:class:`granulargas.theory.quasistatic.Restabilisation`); None for constant ε (never)
    restabilisation: dict | None
    #: the run's end as it was asked for: ("collisions", 𝒩) or ("tau_T", 𝒯) of the
    #: homogeneous gas (None: not known)
    until: tuple | None = None
    #: the GSD file of member 0's frames at its slices (None: none written)
    gsd: Path | None = None

    def style(self) -> dict:
        """The line style of the system: the colour of its ε, constant ε solid and the
        viscoelastic gas dashed (matplotlib keywords)."""
        return {"color": COLOURS[self.index % len(COLOURS)],
                "ls": "--" if self.viscoelastic else "-"}  # fmt: skip

    def plot_onset(self, panel: str, ax=None, *, against: str = "collisions",
                   grid_edge: float = 4.0):  # fmt: skip
        """One panel of the onset and the nonlinear stage: ``panel`` (one of
        :data:`ONSET_PANELS`: E_⊥ at the smallest wave number, with the linear theory;
        S(2π/L) over Carnahan–Starling's S(0); the kinetic-energy fraction in the flow on
        cells of about ``grid_edge`` σ; the fraction of the particles in the largest cluster,
        where the run has it) against ``against``: "collisions" (𝒩) or "tau_T" (𝒯), on log
        axes, the ensemble mean from the first time after t = 0. Returns the Axes."""
        checks.choice("panel", panel, ONSET_PANELS)
        checks.choice("against", against, ("collisions", "tau_T"))
        ax = _axes(ax)
        ds = self.dataset
        style = self.style()
        x = ds.collisions_per_particle.values if against == "collisions" else 1.0 / ds.u.values
        if panel == "e_transverse":
            y = ds.e_transverse.values[:, 0]
        elif panel == "s_k":
            y = ds.s_k.values[:, 0] / dense.s0_carnahan_starling(self.packing_fraction)
        elif panel == "flow_energy_fraction":
            y = ds.flow_energy_fraction.values[:, grid_index(ds, grid_edge)]
        else:
            y = ds.largest_cluster_fraction.values if panel in ds else None
        if y is not None:
            ax.plot(x[1:], y[1:], label=self.label, **style)
        if panel == "e_transverse" and self.linear is not None:
            lin = self.linear
            ax.plot(lin.collisions if against == "collisions" else lin.tau_T,
                    lin.e_transverse, lw=0.9, color=style["color"],
                    ls="-." if self.viscoelastic else ":",
                    label=f"{self.label}: linear theory")  # fmt: skip
        names = {
            "e_transverse": r"$E_\perp(2\pi/L)$ (1: equipartition)",
            "s_k": r"$S(2\pi/L)\,/\,S_{\rm CS}(0)$",
            "flow_energy_fraction": (
                f"kinetic energy fraction in the flow (cells ≈ {grid_edge:g} σ)"
            ),
            "largest_cluster_fraction": "fraction of particles in the largest cluster",
        }
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"collisions per particle $\mathcal{N}$" if against == "collisions"
                      else r"$\mathcal{T} = T_0/T$")  # fmt: skip
        ax.set_ylabel(names[panel])
        return ax

    def plot_structure_factor(self, ax=None, *, times: int = 4):
        """S(k) over the box's smallest shells at ``times`` times (log-spaced indices), with
        Carnahan–Starling's S(0); log S. Returns the Axes."""
        from granulargas.analysis import plotting

        times = checks.integer("times", times, low=1)
        ax = _axes(ax)
        ds = self.dataset
        nt = ds.t.size
        picks = np.unique(np.geomspace(1, nt - 1, times).astype(int))
        cmap = pyplot().get_cmap("viridis")
        for q, i in enumerate(picks):
            n_i = ds.collisions_per_particle.values[i]
            ax.plot(ds.k.values, ds.s_k.values[i], "o-", ms=3,
                    color=cmap(q / max(1, len(picks) - 1)),
                    label=rf"$\mathcal{{N}}$ = {n_i:.0f}")  # fmt: skip
        ax.axhline(dense.s0_carnahan_starling(self.packing_fraction), color="0.5", lw=0.8,
                   label="S_CS(0)")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel(r"$k\sigma$")
        ax.set_ylabel(r"$S(k)$")
        plotting.legend(ax, frameon=True)
        return ax


#: The panels of :meth:`ClusteringRun.plot_onset`.
ONSET_PANELS = ("e_transverse", "s_k", "flow_energy_fraction", "largest_cluster_fraction")
#: Colour of each ε (:meth:`ClusteringRun.style`).
COLOURS = ("C3", "C0", "C2", "C1")


def _axes(ax):
    if ax is None:
        _, ax = pyplot().subplots(figsize=(5.5, 4.0))
    return ax


def analyse(ds, restitution, epsilon: float, *, label: str = "", index: int = 0,
            until=None, gsd=None) -> ClusteringRun:  # fmt: skip
    """One system's run (:func:`run`) against the linear theory
    (:mod:`granulargas.theory.stability`), as a :class:`ClusteringRun`: the onsets
    (:func:`~granulargas.analysis.onsets.shear_onset`,
    :func:`~granulargas.analysis.onsets.density_onset`), the rise and fall of the density
    variance on cells of ≈ 4 σ (:func:`~granulargas.analysis.onsets.transient`), the critical
    box sides at the start, the linear prediction of the shear energy E_⊥(2π/L) against 𝒩 and
    of its onset, and, for viscoelastic spheres, when each mode is stable again in this box.
    ``label``, ``index``, ``until`` and ``gsd`` are kept as given (:class:`ClusteringRun`)."""
    phi = float(ds.attrs["packing_fraction"])
    n = int(ds.attrs["n_particles"])
    box = (math.pi * n / (6.0 * phi)) ** (1.0 / 3.0)
    # a law whose ε depends on the impact speed ("viscoelastic": the study's viscoelastic
    # spheres) is followed along its kinetic solution; a constant ε in closed form
    visco = models.check_law("restitution", restitution).constant_epsilon is None
    sizes = stability.unstable_sizes(restitution, phi)
    coll = ds.collisions_per_particle.values
    grid = np.linspace(0.0, float(np.nanmax(coll)), 200)
    if visco:
        # the kinetic solution to beyond the run's end, for 𝒩 and the quasi-static rates
        t_end = float(ds.t.values[-1])
        sol = kinetics.solve(restitution, driver.log_times(4.0 * t_end, 400, 1e-3))
        grid = grid[grid <= sol.collisions_per_particle[-1]]
        source = sol
        restab = stability.restabilisation(restitution, phi, box, t_max=kinetics.T_MAX)
        u_grid = np.interp(grid, sol.collisions_per_particle, sol.u)
    else:
        source = restitution.constant_epsilon
        restab = None
        # the homogeneous gas: Haff's law with the scaling state's a2, per collision
        rate = stability.transport(source, phi).cooling_per_collision
        u_grid = np.exp(-rate * grid)
    y = stability.shear_energy(source, phi, box, grid)
    onset_n = stability.onset(source, phi, box, factor=SHEAR_ONSET["factor"])
    return ClusteringRun(
        label=label,
        index=index,
        epsilon=float(epsilon),
        viscoelastic=visco,
        restitution=restitution,
        dataset=ds,
        box_length=box,
        n_particles=n,
        packing_fraction=phi,
        L_shear=sizes["shear"]["L"],
        L_heat=sizes["heat"]["L"],
        shear=shear_onset(ds),
        density=density_onset(ds),
        # structures: the count variance on cells of ≈ 4σ at twice its homogeneous value
        # (S(2π/L) is no measure of dissolution: it falls also when clusters merge into one)
        transient=transient(
            ds,
            "density_variance_grid",
            grid_edge=4.0,
            level=2.0 * float(ds.density_variance_grid.values[0, grid_index(ds, 4.0)]),
        ),
        linear=LinearShear(collisions=grid, tau_T=1.0 / u_grid, e_transverse=y),
        linear_onset=float(onset_n),
        restabilisation=restab,
        until=None if until is None else tuple(until),
        gsd=gsd,
    )


def pairs(runs) -> list[tuple[ClusteringRun, ClusteringRun]]:
    """(constant-ε run, viscoelastic run) for each ε of ``runs``, paired by their key
    :attr:`ClusteringRun.index`, in the order of ``runs``. Raises ValueError where a key has
    not exactly one run of each kind."""
    by: dict[int, dict[bool, ClusteringRun]] = {}
    for r in runs:
        kinds = by.setdefault(r.index, {})
        if r.viscoelastic in kinds:
            raise ValueError(f"runs: two {'viscoelastic' if r.viscoelastic else 'constant-ε'} "
                             f"runs of index {r.index} ({kinds[r.viscoelastic].label!r}, "
                             f"{r.label!r})")  # fmt: skip
        kinds[r.viscoelastic] = r
    out = []
    for k, kinds in by.items():
        if len(kinds) != 2:
            (only,) = kinds.values()
            raise ValueError(f"runs: {only.label!r} (index {k}) has no matched partner")
        out.append((kinds[False], kinds[True]))
    return out


# -- a box against the linear theory ----------------------------------------------------------


@dataclass
class BoxCheck:
    """EDMD in one box against the linear theory's E_⊥(2π/L) (:func:`box_check`). Lengths in
    σ; 𝒩 collisions per particle."""

    #: the restitution model
    restitution: object
    #: the runs: an ``xarray.Dataset`` of :func:`granulargas.engines.edmd.simulate`
    dataset: object
    n_particles: int
    box_length: float
    #: the mean 𝒩 of the runs at each output time: float array (times,)
    collisions: np.ndarray
    #: the linear theory's E_⊥(2π/L) at those 𝒩: float array (times,)
    theory: np.ndarray
    #: E_⊥ over the last third of the times: measured (mean and standard error over the runs)
    #: and the theory's mean there
    late_measured: Measured
    late_theory: float
    #: for constant ε: the slope of ln E_⊥ in 𝒩 where the theory lies within the window,
    #: measured per run (mean and standard error) and of the theory; None otherwise
    slope_measured: Measured | None = None
    slope_theory: float | None = None
    #: the 𝒩 of the first and last times of the slopes' window (None without slopes)
    window_collisions: tuple | None = None
    #: the caller's name of the box's system
    label: str = ""
    #: the box side over the critical side the caller sized it from (NaN: not given)
    factor: float = math.nan
    #: when the box is stable again (:class:`granulargas.theory.quasistatic.Restabilisation`),
    #: where the caller computed it
    restabilisation: object | None = None

    def peak(self) -> dict:
        """The maximum of the ensemble-mean E_⊥ (``measured``, its ``measured_stderr``) and
        its 𝒩 (``measured_collisions``), the same of the theory (``theory``,
        ``theory_collisions``), and the last values (``last``, ``last_theory``)."""
        ds = self.dataset
        e = ds.e_transverse.values[:, 0]
        i = int(np.argmax(e))
        j = int(np.argmax(self.theory))
        return {
            "measured": float(e[i]),
            "measured_stderr": float(ds.e_transverse_stderr.values[i, 0]),
            "measured_collisions": float(self.collisions[i]),
            "theory": float(self.theory[j]),
            "theory_collisions": float(self.collisions[j]),
            "last": float(e[-1]),
            "last_theory": float(self.theory[-1]),
        }

    def plot(self, ax=None, *, color=None):
        """E_⊥(2π/L) against 𝒩: EDMD (ensemble mean with its standard error, markers) and the
        linear theory (a line), in ``color``, labelled with :attr:`label` and
        :attr:`factor`; log axes. Returns the Axes."""
        ax = _axes(ax)
        ds = self.dataset
        lab = f"{self.label}, L = {self.factor:g} L_⊥(T0)"
        ax.errorbar(self.collisions[1:], ds.e_transverse.values[1:, 0],
                    yerr=ds.e_transverse_stderr.values[1:, 0], fmt="o", ms=3, color=color,
                    label=f"EDMD: {lab}")  # fmt: skip
        ax.plot(self.collisions[1:], self.theory[1:], "-", color=color,
                label=f"linear theory: {lab}")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
        ax.set_ylabel(r"$E_\perp(2\pi/L)$ (1: equipartition)")
        return ax


def box_check(restitution, packing_fraction, box_length, *, ensemble=16, collisions=120.0,
              seed=0, points=40, window=(2.0, 12.0), progress=False) -> BoxCheck:  # fmt: skip
    """EDMD in a box of side ``box_length`` (σ; the particle number rounded from it) against
    the linear theory's E_⊥(2π/L) (:func:`granulargas.theory.fluctuations.shear_energy`, along the
    kinetic solution for viscoelastic spheres), as a :class:`BoxCheck`. Measured: the mean of
    E_⊥ over the last third of the times and, for constant ε (an exponential growth or a
    stationary level), per run the slope of ln E_⊥ in 𝒩 where the theory lies within
    ``window``, each with its standard error over the runs, beside the same numbers of the
    theory (its slope fitted the same way)."""
    from granulargas.analysis.common import fit_slopes

    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True,
                        high_open=True)  # fmt: skip
    n = max(2, round(6.0 * phi * float(box_length) ** 3 / math.pi))
    box = (math.pi * n / (6.0 * phi)) ** (1.0 / 3.0)
    spec = {"n2_max": 1, "cluster_cutoff": None}
    t_max = time_for_collisions(restitution, collisions)
    times = driver.log_times(t_max, n=points, t_min=min(0.5, t_max / 2))
    ds = edmd.simulate(n, phi, restitution, times, seed=seed, ensemble=ensemble,
                       structure=spec, progress=progress)  # fmt: skip
    coll = member_values(ds, "collisions_per_particle")
    e = member_values(ds, "e_transverse")[..., 0]
    nbar = coll.mean(axis=0)
    varying = models.check_law("restitution", restitution).constant_epsilon is None
    if varying:
        sol = kinetics.solve(restitution, driver.log_times(2.0 * t_max, 400, 1e-3))
        source = sol
        nbar = np.minimum(nbar, sol.collisions_per_particle[-1])
    else:
        source = restitution.constant_epsilon
    y = stability.shear_energy(source, phi, box, nbar)
    keep = (y >= window[0]) & (y <= window[1])
    late = np.arange(nbar.size) >= (2 * nbar.size) // 3
    out = BoxCheck(
        restitution=restitution,
        dataset=ds,
        n_particles=n,
        box_length=box,
        collisions=nbar,
        theory=y,
        late_measured=across_members(e[:, late].mean(axis=1)),
        late_theory=float(y[late].mean()),
    )
    if keep.sum() >= 3 and not varying:
        slopes = [fit_slopes(coll[m, keep], np.log(e[m, keep]))[0] for m in range(e.shape[0])]
        out.slope_measured = across_members(slopes)
        out.slope_theory = float(fit_slopes(nbar[keep], np.log(y[keep]))[0])
        out.window_collisions = (float(nbar[keep][0]), float(nbar[keep][-1]))
    return out


# -- the density slices -----------------------------------------------------------------------


class SlicePanel(NamedTuple):
    """One panel of the density slices (:func:`slice_panels`, :func:`plot_slice`): its
    ``title``, the slice (a :func:`density_slice`, or None for a slice not taken), the box
    side ``box_length`` (σ), and for a slice not taken the ``reason``."""

    title: str
    density: np.ndarray | None
    box_length: float
    reason: str = ""


def slice_panels(runs, slices_at=None) -> list[list[SlicePanel]]:
    """The density-slice panels of analysed runs (:class:`ClusteringRun` of runs made with
    ``slices_at``): one row of panels per system, a :class:`SlicePanel` at each slice member 0
    recorded; systems without slices are left out. Every row has a panel for every slice that
    some system took: one that member 0 did not reach (its run ended first: the constant-ε
    runs end at 𝒯 = 10⁶, after fewer collisions than the viscoelastic runs) has no density
    and a reason saying where the run ended; ``slices_at`` (the 𝒩 of the slices, as given to
    :func:`run`) names the 𝒩 that was not reached."""
    sliced = [r for r in runs if "density_slice" in r.dataset]
    # the slices some system took (one that none reached is no column)
    taken = sorted({q for r in sliced for q in range(r.dataset.slice.size)
                    if math.isfinite(float(r.dataset.slice_collisions.values[q]))})  # fmt: skip
    panels = []
    for r in sliced:
        ds = r.dataset
        row = []
        for q in taken:
            c = float(ds.slice_collisions.values[q]) if q < ds.slice.size else math.nan
            if math.isfinite(c):
                tau = float(ds.slice_tau_T.values[q])
                title = f"{r.label}\n" + rf"$\mathcal{{N}}$ = {c:.0f}, $\mathcal{{T}}$ = {tau:.3g}"
                row.append(SlicePanel(title, ds.density_slice.values[q], r.box_length))
            else:
                which = (f"slice {q + 1}" if slices_at is None
                         else rf"$\mathcal{{N}}$ = {sorted(slices_at)[q]:g}")  # fmt: skip
                end_n = float(member_values(ds, "collisions_per_particle")[0, -1])
                end_tau = 1.0 / float(member_values(ds, "u")[0, -1])
                reason = (
                    f"not reached: the run ends\nat $\\mathcal{{N}}$ = {end_n:.0f}, "
                    rf"$\mathcal{{T}}$ = {end_tau:.3g}"
                )
                row.append(SlicePanel(f"{r.label}\n{which}", None, r.box_length, reason))
        panels.append(row)
    return panels


#: The colour scale of :func:`plot_slice`: density over its mean from 0 to 4.
SLICE_RANGE = (0.0, 4.0)


def plot_slice(panel: SlicePanel, ax=None):
    """One density slice (a :class:`SlicePanel`) as an image over the box's (x, y) in σ, in
    :data:`SLICE_RANGE`, without ticks, titled; a slice not taken as its reason written in the
    empty panel. Returns the Axes."""
    ax = _axes(ax)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(panel.title, fontsize=8)
    if panel.density is None:
        ax.text(0.5, 0.5, panel.reason, ha="center", va="center", fontsize=9, color="0.3",
                transform=ax.transAxes)  # fmt: skip
        return ax
    box = panel.box_length
    ax.imshow(np.asarray(panel.density).T, origin="lower", cmap="magma", vmin=SLICE_RANGE[0],
              vmax=SLICE_RANGE[1], extent=(0, box, 0, box))  # fmt: skip
    return ax
