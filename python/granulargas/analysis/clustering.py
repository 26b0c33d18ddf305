"""Clustering in EDMD: the paper's last claim (section 5: clustering may be retarded for
viscoelastic particles, and the crossover happens at similar 𝒯_c = T0/T where 𝒩_c differs).

* Independent recomputations of the engine's collective fields with numpy from positions and
  velocities (a snapshot, a GSD frame): :func:`structure_factor`, :func:`flow_fields`.
* The matched systems: :func:`mean_first_epsilon` (the mean ε of the collisions of a
  Maxwellian gas at T0) and :func:`matched_delta` (the δ whose viscoelastic gas starts at a
  given mean ε).
* The crossover from the homogeneous cooling state: :func:`crossover` (the first time a
  variable exceeds a stated factor, per ensemble member, with 𝒩_c and 𝒯_c and their
  standard errors over the members).

Layer 4 (analysis): imports the layers below (foundation, models, theory, engines).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

from granulargas import checks, io, models
from granulargas.analysis.common import Measured, across_members, member_values
from granulargas.engines import driver, edmd
from granulargas.engines.structure import MAX_GRID, MAX_N2
from granulargas.theory import dense, kinetics, stability

# -- the collective fields, recomputed --------------------------------------------------------


def _wave_vectors(n2_max: int) -> np.ndarray:
    # written apart from the core's: every integer vector of the ball, then one of each ±n
    m = math.isqrt(n2_max) + 1
    r = np.arange(-m, m + 1)
    n = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    n2 = (n * n).sum(axis=1)
    first = np.where(n[:, 0] != 0, n[:, 0], np.where(n[:, 1] != 0, n[:, 1], n[:, 2]))
    return n[(n2 >= 1) & (n2 <= n2_max) & (first > 0)]


def structure_factor(positions, velocities, box_length, n2_max: int = 9) -> dict:
    """S(k), E_⊥ and E_∥ on the shells of wave vectors 2π n/L with 0 < |n|² <= ``n2_max``
    (the definitions of :mod:`granulargas.engines.structure`), by direct summation of
    e^{−ik·r} in numpy.

    positions : array (N, 3), σ; velocities : array (N, 3), any unit; box_length : L, σ.
    Returns a dict of arrays over the shells: ``n2``, ``vectors``, ``s_k``, ``e_transverse``,
    ``e_longitudinal``."""
    r, v, box = _configuration(positions, velocities, box_length)
    n2_max = checks.integer("n2_max", n2_max, low=1, high=MAX_N2)
    ns = _wave_vectors(n2_max)
    k = 2.0 * math.pi * ns / box
    phase = np.exp(-1j * (r @ k.T))  # (N, K)
    rho = phase.sum(axis=0)
    j = v.T @ phase  # (3, K)
    khat = (ns / np.linalg.norm(ns, axis=1)[:, None]).T  # (3, K)
    jl = (khat * j).sum(axis=0)
    n = r.shape[0]
    temp = float((v * v).sum()) / (3.0 * n)
    s = np.abs(rho) ** 2 / n
    el = np.abs(jl) ** 2 / (n * temp)
    et = ((np.abs(j) ** 2).sum(axis=0) - np.abs(jl) ** 2) / (2.0 * n * temp)
    n2 = (ns * ns).sum(axis=1)
    shells = np.unique(n2)
    out = {"n2": shells, "vectors": np.array([(n2 == s_).sum() for s_ in shells])}
    for name, x in (("s_k", s), ("e_transverse", et), ("e_longitudinal", el)):
        out[name] = np.array([x[n2 == s_].mean() for s_ in shells])
    return out


def flow_fields(positions, velocities, box_length, grids) -> dict:
    """On grids of m³ cells for each m of ``grids``: the density variance var/mean of the
    counts, the fraction of the kinetic energy in the coarse-grained flow and the occupied
    cells (the definitions of :mod:`granulargas.engines.structure`), with numpy's
    histograms. Returns a dict of arrays over the grids."""
    r, v, box = _configuration(positions, velocities, box_length)
    grids = [checks.integer("grids", m, low=1, high=MAX_GRID) for m in np.ravel(grids)]
    w = np.mod(r, box)
    e_total = float((v * v).sum())
    out = {"grids": np.array(grids), "density_variance": [], "flow_fraction": [],
           "occupied": []}  # fmt: skip
    for m in grids:
        idx = np.minimum((w / box * m).astype(np.int64), m - 1)
        flat = (idx[:, 2] * m + idx[:, 1]) * m + idx[:, 0]
        count = np.bincount(flat, minlength=m**3).astype(float)
        p = np.stack([np.bincount(flat, weights=v[:, a], minlength=m**3) for a in range(3)])
        occ = count > 0
        out["density_variance"].append(count.var() / count.mean())
        out["flow_fraction"].append(((p[:, occ] ** 2).sum(axis=0) / count[occ]).sum() / e_total)
        out["occupied"].append(int(occ.sum()))
    return {k: np.asarray(x) for k, x in out.items()}


def _configuration(positions, velocities, box_length):
    r = checks.array("positions", positions, min_value=None)
    v = checks.array("velocities", velocities, min_value=None)
    if r.ndim != 2 or r.shape[1] != 3 or r.shape != v.shape or r.shape[0] < 1:
        raise ValueError(
            f"positions and velocities must both have shape (N, 3), N >= 1; got {r.shape} "
            f"and {v.shape}"
        )
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    return r, v, box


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


# -- the crossover ----------------------------------------------------------------------------


@dataclass
class Crossover:
    """The crossover of an ensemble: the time ``t`` (τ_c(0)), the collisions per particle
    ``collisions`` 𝒩_c and the temperature-based time ``tau_T`` 𝒯_c = T0/T at which
    ``variable`` first reaches ``factor`` (× its value at t = 0 when ``relative``), each a
    mean over the members that crossed with its standard error; ``crossed``: how many did,
    of ``members``."""

    variable: str
    factor: float
    relative: bool
    t: Measured
    collisions: Measured
    tau_T: Measured
    crossed: int
    members: int
    per_member: dict
    #: the mean of ln 𝒯_c over the members (𝒯 spans decades: its geometric mean and the
    #: factor e^{±stderr} describe it better than the arithmetic mean)
    ln_tau_T: Measured | None = None

    def to_dict(self) -> dict:
        out = {"variable": self.variable, "factor": self.factor, "relative": self.relative,
               "crossed": self.crossed, "members": self.members}  # fmt: skip
        for k in ("t", "collisions", "tau_T", "ln_tau_T"):
            m = getattr(self, k)
            out[k], out[f"{k}_stderr"] = m.value, m.stderr
        return out


def crossing(t, y, level) -> float:
    """The first time where the series ``y`` (on the times ``t``) reaches ``level``: the
    crossing of the segment between the last time below and the first at or above, linear
    in ln y against t; NaN if it never does (or is there at the first time: 0 is returned
    then only if ``t[0]`` is the crossing)."""
    t = checks.array("t", t, min_value=None, ndim=1)
    y = np.asarray(y, dtype=float)
    level = checks.scalar("level", level, low=0.0, low_open=True)
    above = np.flatnonzero(y >= level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    if not (y0 > 0 and y1 > 0):
        return float(t[i])
    f = (math.log(level) - math.log(y0)) / (math.log(y1) - math.log(y0))
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def crossover(ds, variable: str = "e_transverse", factor: float = 10.0, *, shell: int = 1,
              reference=1.0) -> Crossover:  # fmt: skip
    """The crossover of an EDMD ensemble ``ds`` (with ``structure``): per member, the first
    time at which ``variable`` (on the shell |n|² = ``shell`` for shell variables) reaches
    ``factor`` × ``reference`` (a number, or ``"initial"``: the member's value at the first
    time); 𝒩_c and 𝒯_c = 1/u at that time by linear interpolation of 𝒩 and ln u in t. The
    project's definitions (:data:`SHEAR_ONSET`, :data:`DENSITY_ONSET`): the transverse flow
    energy at the smallest wave number reaches 10 times equipartition (the default), and
    S(2π/L) reaches 10 times Carnahan–Starling's S(0)."""
    factor = checks.scalar("factor", factor, low=1.0, low_open=True)
    relative = isinstance(reference, str)
    if relative:
        checks.choice("reference", reference, ("initial",))
    else:
        reference = checks.scalar("reference", reference, low=0.0, low_open=True)
    if variable not in ds:
        raise ValueError(f"variable {variable!r} is not in the dataset (run with structure)")
    x = member_values(ds, variable)
    if "shell" in ds[variable].dims:
        n2 = ds.n2.values
        if shell not in n2:
            raise ValueError(f"shell = {shell} is out of range; allowed: one of {list(n2)}")
        x = x[..., int(np.flatnonzero(n2 == shell)[0])]
    elif x.ndim != 2:
        raise ValueError(f"variable {variable!r} must be on (t,) or (t, shell)")
    t = ds.t.values
    coll = member_values(ds, "collisions_per_particle")
    lnu = np.log(member_values(ds, "u"))
    tc, nc, tt = [], [], []
    for m in range(x.shape[0]):
        level = factor * (x[m, 0] if relative else reference)
        tm = crossing(t, x[m], level)
        if math.isnan(tm):
            continue
        tc.append(tm)
        nc.append(float(np.interp(tm, t, coll[m])))
        tt.append(float(math.exp(-np.interp(tm, t, lnu[m]))))

    def measured(vals):
        if len(vals) >= 2:
            return across_members(vals)
        return Measured(vals[0] if vals else math.nan, math.nan, len(vals))

    return Crossover(
        variable=variable, factor=factor, relative=relative, t=measured(tc),
        collisions=measured(nc), tau_T=measured(tt), crossed=len(tc), members=x.shape[0],
        per_member={"t": tc, "collisions": nc, "tau_T": tt},
        ln_tau_T=measured([math.log(x) for x in tt]),
    )  # fmt: skip


#: The onset of the shear instability: E_⊥ at the smallest wave number reaches 10 times
#: equipartition (its homogeneous value is of order 1; the linear growth is exponential in 𝒩).
SHEAR_ONSET = {"variable": "e_transverse", "factor": 10.0, "shell": 1}
#: The onset of clustering: S(2π/L) reaches 10 times Carnahan–Starling's S(0) (the value of a
#: homogeneous fluid at k → 0).
DENSITY_ONSET = {"variable": "s_k", "factor": 10.0, "shell": 1}


def density_onset(ds) -> Crossover:
    """:data:`DENSITY_ONSET` of an EDMD ensemble (the reference S_CS(0) at its φ)."""
    s0 = dense.s0_carnahan_starling(float(ds.attrs["packing_fraction"]))
    return crossover(ds, **DENSITY_ONSET, reference=s0)


def shear_onset(ds) -> Crossover:
    """:data:`SHEAR_ONSET` of an EDMD ensemble."""
    return crossover(ds, **SHEAR_ONSET)


@dataclass
class Transient:
    """The rise and fall of a clustering indicator over an ensemble: per member the time of
    its maximum and the time from which its excess over the initial value stays at or below
    ``fraction`` of the excess at the maximum to the end of the run, over at least the last
    two output times (NaN if there is none: a fall that rises again is no dissolution).
    ``peak``, ``t_peak``, ``t_end``, ``collisions_end``, ``tau_T_end``: means with standard
    errors over the members (``t_end`` … over those that fell, ``fell`` of ``members``)."""

    variable: str
    fraction: float
    peak: Measured
    t_peak: Measured
    t_end: Measured
    collisions_end: Measured
    tau_T_end: Measured
    fell: int
    members: int
    #: members whose peak reached ``level`` (the others formed no structure to dissolve)
    formed: int = 0
    level: float = 0.0


def transient(ds, variable: str = "density_variance_grid", *, grid_edge: float = 4.0,
              shell: int = 1, fraction: float = 0.5, level: float = 0.0) -> Transient:  # fmt: skip
    """Whether the structures dissolve again (:class:`Transient`) in ``variable``: a grid
    variable on the grid whose cell edge is nearest ``grid_edge`` (σ), or a shell variable on
    the shell |n|² = ``shell``. The maximum is taken after a running median of three times
    (one noisy point makes no peak); only members whose maximum reaches ``level`` formed a
    structure, and only they can dissolve it. A member dissolved it where the (smoothed)
    excess has fallen to ``fraction`` of the peak's and stays there for the rest of the run
    (its last two output times at least): the first fall is not counted if the excess rises
    above it again."""
    level = checks.scalar("level", level, low=0.0)
    fraction = checks.scalar("fraction", fraction, low=0.0, high=1.0, low_open=True,
                             high_open=True)  # fmt: skip
    if variable not in ds:
        raise ValueError(f"variable {variable!r} is not in the dataset (run with structure)")
    x = member_values(ds, variable)
    dims = ds[variable].dims
    if "grid" in dims:
        j = int(np.argmin(np.abs(ds.cell_edge.values - grid_edge)))
        x = x[..., j]
    elif "shell" in dims:
        n2 = ds.n2.values
        if shell not in n2:
            raise ValueError(f"shell = {shell} is out of range; allowed: one of {list(n2)}")
        x = x[..., int(np.flatnonzero(n2 == shell)[0])]
    t = ds.t.values
    coll = member_values(ds, "collisions_per_particle")
    lnu = np.log(member_values(ds, "u"))
    peaks, tp, te, ne, tte = [], [], [], [], []
    formed = 0
    for m in range(x.shape[0]):
        y = np.asarray(x[m], dtype=float)
        smooth = y.copy()
        smooth[1:-1] = np.median(np.stack([y[:-2], y[1:-1], y[2:]]), axis=0)
        i = int(np.argmax(smooth))
        excess = smooth[i] - smooth[0]
        peaks.append(float(smooth[i]))
        tp.append(float(t[i]))
        if smooth[i] < level or not excess > 0:
            continue
        formed += 1
        # the dissolved stretch: from after the last time above the threshold to the end
        above = np.flatnonzero(smooth[i:] - smooth[0] > fraction * excess)
        k = i + int(above[-1]) + 1
        if k <= len(smooth) - 2:
            te.append(float(t[k]))
            ne.append(float(coll[m, k]))
            tte.append(float(math.exp(-lnu[m, k])))

    def measured(vals):
        if len(vals) >= 2:
            return across_members(vals)
        return Measured(vals[0] if vals else math.nan, math.nan, len(vals))

    return Transient(
        variable=variable, fraction=fraction, peak=measured(peaks), t_peak=measured(tp),
        t_end=measured(te), collisions_end=measured(ne), tau_T_end=measured(tte),
        fell=len(te), members=x.shape[0], formed=formed, level=level,
    )  # fmt: skip


# -- the runs ---------------------------------------------------------------------------------


def systems(epsilons=(0.9, 0.8)) -> list[tuple[str, object, float]]:
    """The compared systems: for each ε, constant ε and the viscoelastic gas of the same mean
    ε at T0 (:func:`matched_delta`): (label, restitution model, ε) each."""
    out = []
    for eps in epsilons:
        eps = checks.scalar("epsilon", eps, low=0.5, high=1.0, low_open=True, high_open=True)
        out.append((f"constant ε = {eps:g}", models.Constant(eps), eps))
        delta = matched_delta(eps)
        out.append((f"viscoelastic δ = {delta:.4f}", models.Viscoelastic(delta), eps))
    return out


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


def analyse(ds, restitution, epsilon: float, *, label: str = "", index: int = 0) -> dict:
    """One system's run (:func:`run`) against the linear theory
    (:mod:`granulargas.theory.stability`): the onsets (:func:`shear_onset`,
    :func:`density_onset`), the rise and fall of the density variance on cells of ≈ 4 σ and
    of S(2π/L) (:func:`transient`), the critical box sides at the start, the box's ratio to
    them, the linear prediction of the shear energy E_⊥(2π/L) against 𝒩 and of its onset,
    and, for viscoelastic spheres, when each mode is stable again in this box."""
    phi = float(ds.attrs["packing_fraction"])
    n = int(ds.attrs["n_particles"])
    box = (math.pi * n / (6.0 * phi)) ** (1.0 / 3.0)
    # a law whose ε depends on the impact speed ("viscoelastic" in the row: the study's
    # viscoelastic spheres) is followed along its kinetic solution; a constant ε in closed form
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
        again = stability.restabilisation(restitution, phi, box, t_max=kinetics.T_MAX)
        restab = {
            m: {"collisions": r.collisions_per_particle, "tau_T": r.temperature_time,
                "unstable_initially": r.unstable_initially}
            for m, r in again.items()
        }  # fmt: skip
        u_grid = np.interp(grid, sol.collisions_per_particle, sol.u)
    else:
        source = restitution.constant_epsilon
        restab = None
        # the homogeneous gas: Haff's law with the scaling state's a2, per collision
        rate = stability.transport(source, phi).cooling_per_collision
        u_grid = np.exp(-rate * grid)
    y = stability.shear_energy(source, phi, box, grid)
    onset_n = stability.onset(source, phi, box, factor=SHEAR_ONSET["factor"])
    return {
        "label": label,
        "index": index,
        "epsilon": float(epsilon),
        "viscoelastic": visco,
        "restitution": restitution,
        "dataset": ds,
        "box_length": box,
        "n_particles": n,
        "packing_fraction": phi,
        "L_shear": sizes["shear"]["L"],
        "L_heat": sizes["heat"]["L"],
        "shear": shear_onset(ds),
        "density": density_onset(ds),
        # structures: the count variance on cells of ≈ 4σ at twice its homogeneous value
        # (S(2π/L) is no measure of dissolution: it falls also when clusters merge into one)
        "transient": transient(
            ds,
            "density_variance_grid",
            grid_edge=4.0,
            level=2.0 * float(ds.density_variance_grid.values[0, _grid_index(ds, 4.0)]),
        ),
        "linear": {"collisions": grid, "tau_T": 1.0 / u_grid, "e_transverse": y},
        "linear_onset": float(onset_n),
        "restabilisation": restab,
    }


def box_check(restitution, packing_fraction, box_length, *, ensemble=16, collisions=120.0,
              seed=0, points=40, window=(2.0, 12.0), progress=False) -> dict:  # fmt: skip
    """EDMD in a box of side ``box_length`` (σ; the particle number rounded from it) against
    the linear theory's E_⊥(2π/L) (:func:`granulargas.theory.stability.shear_energy`, along the
    kinetic solution for viscoelastic spheres). Measured: the mean of E_⊥ over the last third
    of the times and, for constant ε (an exponential growth or a stationary level), per run
    the slope of ln E_⊥ in 𝒩 where the theory lies within ``window``, each with its standard
    error over the runs, beside the same numbers of the theory (its slope fitted the same
    way)."""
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
    out = {
        "dataset": ds,
        "restitution": restitution,
        "n_particles": n,
        "box_length": box,
        "collisions": nbar,
        "theory": y,
        "late_measured": across_members(e[:, late].mean(axis=1)),
        "late_theory": float(y[late].mean()),
        "slope_measured": None,
        "slope_theory": None,
    }
    if keep.sum() >= 3 and not varying:
        slopes = [fit_slopes(coll[m, keep], np.log(e[m, keep]))[0] for m in range(e.shape[0])]
        out["slope_measured"] = across_members(slopes)
        out["slope_theory"] = float(fit_slopes(nbar[keep], np.log(y[keep]))[0])
        out["window_collisions"] = (float(nbar[keep][0]), float(nbar[keep][-1]))
    return out


def log_ratio(a: Crossover, b: Crossover) -> Measured:
    """ln(𝒯_c of ``a`` / 𝒯_c of ``b``) of two independent ensembles, from their means of
    ln 𝒯_c, with the standard errors in quadrature (the runs: the fewer that crossed)."""
    return Measured(
        a.ln_tau_T.value - b.ln_tau_T.value,
        math.hypot(a.ln_tau_T.stderr, b.ln_tau_T.stderr),
        min(a.crossed, b.crossed),
    )


# -- figures ----------------------------------------------------------------------------------

#: Colour of each ε; constant ε solid, viscoelastic dashed.
_COLOURS = ("C3", "C0", "C2", "C1")


def _style(k: int, viscoelastic: bool) -> dict:
    return {"color": _COLOURS[k % len(_COLOURS)], "ls": "--" if viscoelastic else "-"}


def _grid_index(ds, edge: float) -> int:
    return int(np.argmin(np.abs(ds.cell_edge.values - edge)))


def plot_onset(rows, path=None, *, grid_edge: float = 4.0):
    """The onset and the nonlinear stage against 𝒩 (top) and 𝒯 = T0/T (bottom): E_⊥ at the
    smallest wave number (with the linear theory where ``row["linear"]`` holds it), S(2π/L)
    over Carnahan–Starling's S(0), the kinetic-energy fraction in the flow on cells of about
    ``grid_edge`` σ, and the fraction of the particles in the largest cluster. ``rows``: dicts
    with ``label``, ``dataset``, ``viscoelastic``, ``index`` (the ε's colour)."""
    from granulargas.analysis.common import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 4, figsize=(16, 8.8))
    for row in rows:
        ds = row["dataset"]
        style = _style(row["index"], row["viscoelastic"])
        s0 = dense.s0_carnahan_starling(float(ds.attrs["packing_fraction"]))
        j = _grid_index(ds, grid_edge)
        xs = (ds.collisions_per_particle.values, 1.0 / ds.u.values)
        ys = (
            ds.e_transverse.values[:, 0],
            ds.s_k.values[:, 0] / s0,
            ds.flow_energy_fraction.values[:, j],
            ds.largest_cluster_fraction.values if "largest_cluster_fraction" in ds else None,
        )
        for r, x in enumerate(xs):
            for c, y in enumerate(ys):
                if y is not None:
                    axes[r, c].plot(x[1:], y[1:], label=row["label"], **style)
            lin = row.get("linear")
            if lin is not None:
                xl = lin["collisions"] if r == 0 else lin["tau_T"]
                axes[r, 0].plot(xl, lin["e_transverse"], lw=0.9, color=style["color"],
                                ls="-." if row["viscoelastic"] else ":",
                                label=f"{row['label']}: linear theory")  # fmt: skip
    names = (
        r"$E_\perp(2\pi/L)$ (1: equipartition)",
        r"$S(2\pi/L)\,/\,S_{\rm CS}(0)$",
        f"kinetic energy fraction in the flow (cells ≈ {grid_edge:g} σ)",
        "fraction of particles in the largest cluster",
    )
    for r, xlabel in enumerate((r"collisions per particle $\mathcal{N}$",
                                r"$\mathcal{T} = T_0/T$")):  # fmt: skip
        for c in range(4):
            ax = axes[r, c]
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(names[c])
    from granulargas.analysis import plotting

    # one legend for the figure: every panel shows the same systems in the same styles
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), frameon=False,
               fontsize=plotting.LEGEND_FONTSIZE)  # fmt: skip
    if path is None:
        return fig
    fig.savefig(path, dpi=130)
    pyplot().close(fig)
    return None


def plot_structure_factor(rows, path=None, *, times=4):
    """S(k) over the box's smallest shells at ``times`` times (log-spaced indices) for each
    system (one panel each), with Carnahan–Starling's S(0)."""
    from granulargas.analysis import plotting
    from granulargas.analysis.common import finish_figure, pyplot

    plt = pyplot()
    fig, axes = plt.subplots(1, len(rows), figsize=(4.5 * len(rows), 4.2), squeeze=False)
    for ax, row in zip(axes[0], rows, strict=True):
        ds = row["dataset"]
        nt = ds.t.size
        picks = np.unique(np.geomspace(1, nt - 1, times).astype(int))
        cmap = plt.get_cmap("viridis")
        for q, i in enumerate(picks):
            n_i = ds.collisions_per_particle.values[i]
            ax.plot(ds.k.values, ds.s_k.values[i], "o-", ms=3,
                    color=cmap(q / max(1, len(picks) - 1)),
                    label=rf"$\mathcal{{N}}$ = {n_i:.0f}")  # fmt: skip
        ax.axhline(dense.s0_carnahan_starling(float(ds.attrs["packing_fraction"])),
                   color="0.5", lw=0.8, label="S_CS(0)")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel(r"$k\sigma$")
        ax.set_ylabel(r"$S(k)$")
        ax.set_title(row["label"])
        plotting.legend(ax, frameon=True)
    return finish_figure(fig, path)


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


def slice_panels(rows, slices_at=None) -> list[list[tuple]]:
    """The panels of :func:`plot_density_slices` from analysed rows (:func:`analyse` of runs
    made with ``slices_at``): one row of panels per system, (title, slice, box length) at each
    slice member 0 recorded; systems without slices are left out. Every row has a panel for
    every slice that some system took: one that member 0 did not reach (its run ended first:
    the constant-ε runs end at 𝒯 = 10⁶, after fewer collisions than the viscoelastic runs) is
    (title, None, reason), the reason saying where the run ended; ``slices_at`` (the 𝒩 of the
    slices, as given to :func:`run`) names the 𝒩 that was not reached."""
    sliced = [r for r in rows if "density_slice" in r["dataset"]]
    # the slices some system took (one that none reached is no column)
    taken = sorted({q for r in sliced for q in range(r["dataset"].slice.size)
                    if math.isfinite(float(r["dataset"].slice_collisions.values[q]))})  # fmt: skip
    panels = []
    for r in sliced:
        ds = r["dataset"]
        row = []
        for q in taken:
            c = float(ds.slice_collisions.values[q]) if q < ds.slice.size else math.nan
            if math.isfinite(c):
                tau = float(ds.slice_tau_T.values[q])
                title = (
                    f"{r['label']}\n" + rf"$\mathcal{{N}}$ = {c:.0f}, $\mathcal{{T}}$ = {tau:.3g}"
                )
                row.append((title, ds.density_slice.values[q], r["box_length"]))
            else:
                which = (f"slice {q + 1}" if slices_at is None
                         else rf"$\mathcal{{N}}$ = {sorted(slices_at)[q]:g}")  # fmt: skip
                end_n = float(member_values(ds, "collisions_per_particle")[0, -1])
                end_tau = 1.0 / float(member_values(ds, "u")[0, -1])
                reason = (
                    f"not reached: the run ends\nat $\\mathcal{{N}}$ = {end_n:.0f}, "
                    rf"$\mathcal{{T}}$ = {end_tau:.3g}"
                )
                row.append((f"{r['label']}\n{which}", None, reason))
        panels.append(row)
    return panels


def plot_density_slices(panels, path=None):
    """Density slices side by side: ``panels`` is a list of rows (one per system) of
    (title, slice, box_length) at increasing times, ``slice`` a :func:`density_slice`, or
    (title, None, reason) for a slice not taken (the reason written in the empty panel)."""
    from granulargas.analysis.common import pyplot

    plt = pyplot()
    nr, nc = len(panels), max(len(p) for p in panels)
    fig, axes = plt.subplots(nr, nc, figsize=(3.3 * nc, 3.4 * nr), squeeze=False)
    image = None
    for r, row in enumerate(panels):
        for c in range(nc):
            ax = axes[r, c]
            ax.set_xticks([])
            ax.set_yticks([])
            if c >= len(row):
                ax.set_axis_off()
                continue
            title, d, box = row[c]
            ax.set_title(title, fontsize=8)
            if d is None:
                ax.text(0.5, 0.5, box, ha="center", va="center", fontsize=9, color="0.3",
                        transform=ax.transAxes)  # fmt: skip
                continue
            image = ax.imshow(np.asarray(d).T, origin="lower", cmap="magma", vmin=0.0, vmax=4.0,
                              extent=(0, box, 0, box))  # fmt: skip
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.8, label="density / mean (slab of L/4)")
    if path is None:
        return fig
    fig.savefig(path, dpi=130)
    pyplot().close(fig)
    return None
