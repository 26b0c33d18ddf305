"""Driven gases in DSMC and EDMD against the kinetic theory: the steady state of a gas held
hot by a forcing (:mod:`granulargas.forcing`), the runs behind ``docs/validation.md`` "Driven
gases: steady states".

Units as everywhere: m = 1, T0 = 1 (the initial temperature), u = T/T0, time in τ_c(0), the
drive's noise ξ0² in (T0/m)/τ_c(0) and friction γ in 1/τ_c(0).

* :func:`steady` — one DSMC (or EDMD: ``engine="edmd"`` at a ``packing_fraction``) ensemble
  from the Maxwellian at u = 1 to its steady state: u_st,
  a2, a3, a4 measured (per member the mean over the snapshots from ``t_relax`` on, then the
  mean and standard error across the members: the snapshots of one member are correlated,
  the members are not) beside :func:`granulargas.theory.kinetics.steady_state` of orders 2 and
  3, linear and quadratic (:data:`THEORIES`), and the energy balance; a :class:`SteadyRun`.
* :func:`white_noise` (constant ε, keyed by ε) and :func:`viscoelastic` (one δ at several
  strengths ξ0², keyed by ``strength``): sets of runs
  (:class:`~granulargas.analysis.common.Runs`); :func:`validation` runs both at the sizes of
  :data:`SIZES` and :meth:`DrivenValidation.to_dict` is ``docs/validation/driven.json``.
* :func:`edmd_against_dsmc` — the actual dynamics against molecular chaos: EDMD at
  φ = :data:`EDMD_PACKING_FRACTION` and DSMC of the same (law, drive) at the same sizes
  (:data:`EDMD_SIZES`), each a :func:`steady` run, compared case by case
  (:class:`EngineComparison`); :meth:`DrivenEdmd.to_dict` is
  ``docs/validation/driven_edmd.json``. EDMD's τ_c(0) is Enskog's (Carnahan–Starling's g2(σ)
  in it), so on these axes the Enskog theory's steady u and a2 are the dilute ones: what
  EDMD and DSMC differ by are the velocity correlations molecular chaos leaves out.
* :func:`steady_sensitivity` — what an order neglects: the shift of the steady a_k (and of
  ln u) per unit of the next coefficient, from which :meth:`SteadyRun.check` takes the
  truncation allowance with the next coefficient as measured (as
  :func:`granulargas.analysis.dsmc.sonine_check` does for the scaling state).

The energy balance. Both cores count the kinetic energy every collision takes out (the
observation's ``energy_lost``, T0, summed collision by collision; not a Dataset variable, so
:func:`steady` records it with an observer). Over the averaging window of a member the
collisions' cooling rate is (2/(3N)) ΔE_lost/Δt (du/dt, 1/τ_c(0)); in the steady state its
mean equals the drive's mean heating ξ0² − 2γ⟨u⟩ (:attr:`SteadyRun.cooling`,
:attr:`SteadyRun.heating`; the energy a noise puts in fluctuates about ξ0² per τ_c(0) with the
work of the kicks, 2v·Δv, and u fluctuates, so this holds within the statistics, not
identically), and the kinetic theory's cooling at the measured state,
ζu = (2/3)(8π)^{-1/2} ⟨u^{3/2}⟩ μ2(u, a2, a3, a4) with μ2 of the Sonine distribution of order 4
at the member's measured coefficients (:attr:`SteadyRun.cooling_theory`), tests the theory's
μ2; :attr:`SteadyRun.u_balance` is the T_st that balance gives for the measured shape.

May import every layer below (here the foundation, the mechanics' forcing and laws, the
engines' DSMC and EDMD and the theory).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from granulargas import checks, forcing, io, models
from granulargas.analysis.common import (
    Measured,
    Runs,
    across_members,
    axes,
    fields_dict,
    z_limit,
)
from granulargas.engines import dsmc, edmd
from granulargas.theory import driven as driven_theory
from granulargas.theory import hierarchy, kinetics, law_moments

#: The kinetic theories a steady state is compared with: (order, linear), keyed
#: "2 linear" … "3 quadratic" in :attr:`SteadyRun.theory`.
THEORIES = ((2, True), (2, False), (3, True), (3, False))

#: The constant ε of the white-noise runs of :func:`validation`.
EPSILONS = (0.9, 0.7, 0.5)
#: The viscoelastic δ of the runs of :func:`validation`.
DELTA = 0.1
#: The strengths ξ0² [(T0/m)/τ_c(0)] of the viscoelastic runs of :func:`validation`.
STRENGTHS = (0.01, 0.1, 1.0)

#: The sizes of :func:`validation`, by scale: ``n`` particles, ``ensemble`` members, the
#: averaging window in ``collisions`` per particle (of the theory's steady collision
#: frequency) with ``points`` snapshots in it, and the ``steps`` (collisions per particle per
#: step) of the step study at ε = 0.5 (:attr:`DrivenValidation.steps`). ``small`` (the CI
#: test) takes about 40 s on one core, ``full`` (``docs/validation.md``) about 10 minutes.
SIZES = {
    "small": {"n": 20_000, "ensemble": 8, "collisions": 60.0, "points": 60, "steps": ()},
    "full": {"n": 100_000, "ensemble": 8, "collisions": 200.0, "points": 200,
             "steps": (4.0, 2.0, 1.0)},
}  # fmt: skip
#: The DSMC step of the validation runs (collisions per particle per step): small enough
#: that the step error of the steady cooling rate at the measured state is below the full
#: size's statistics (at ε = 0.5 with the drive's earlier step bound, u changed by at most
#: collisions_per_step/16 per step: +0.18 % at 4, +0.04 % at 1, +0.004 % at 0.5).
COLLISIONS_PER_STEP = 0.5

#: The engines of :func:`steady`.
ENGINES = ("dsmc", "edmd")


def _key(order: int, linear: bool) -> str:
    return f"{order} {'linear' if linear else 'quadratic'}"


def white_noise_strength(epsilon: float) -> float:
    """ξ0² [(T0/m)/τ_c(0)] of the white noise that holds a Maxwellian gas of constant ε at
    u = 1: the heating ξ0² balancing Haff's cooling (1 − ε²)/3 u^{3/2}; the runs start at
    their steady temperature, to a2's correction (1 + 3a2/16)^{-2/3} of it."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    return (1.0 - eps * eps) / 3.0


def steady_sensitivity(state) -> tuple[tuple, float]:
    """What the Sonine order K of a steady state (:class:`granulargas.theory.driven.SteadyState`)
    neglects, to first order in the next coefficient a_{K+1}: ((∂a_2/∂a_{K+1}, …,
    ∂a_K/∂a_{K+1}), ∂ln u/∂a_{K+1}).

    The shape equations G(a; u) = F(a; u) − (2γ/B + (2/3) μ2) N K a = 0
    (:mod:`granulargas.theory.driven`) with μ_p of order K + 1 give
    S = −(∂G/∂a)^{-1} ∂G/∂a_{K+1} at fixed u (at a = 0 for the linear variant, as it is
    linearised there; at the state's a for the quadratic one); the energy balance
    ξ0² − 2γu = c u^{3/2} μ2, c = (2/3)(8π)^{-1/2}, then moves ln u by
    −c u^{3/2} δμ2/μ2/(2γu + (3/2) c u^{3/2} μ2) with δμ2 = ∇μ2·(S, 1) (the u dependence of
    a law's μ_p neglected: a second-order term)."""
    law, k, u, drive = state.law, state.order, state.u, state.drive
    nxt = law_moments.LawMoments(law, k + 1, n_moments=k, u_max=u)
    eq = hierarchy.Equations(k, nxt.polynomials(u))
    a = np.asarray(state.a, dtype=float)
    lin = state.variant == "linear"
    at = np.append(np.zeros(k - 1) if lin else a, 0.0)
    n, _ = hierarchy.moment_matrix(k)
    nk = n * np.arange(2, k + 1)[None, :]
    mu2 = eq.mu[0]
    r = 2.0 * drive.friction / (driven_theory.B0 * math.sqrt(u))
    g = eq.jacobian(at)
    g[:, :-1] -= (r + 2.0 / 3.0 * mu2(at)) * nk
    g -= 2.0 / 3.0 * np.outer(nk @ at[:-1], mu2.gradient(at))
    s = np.linalg.solve(g[:, :-1], -g[:, -1])
    here = np.append(a, 0.0)
    dmu2 = float(mu2.gradient(here) @ np.append(s, 1.0))
    cool = 2.0 / 3.0 * driven_theory.B0 * u**1.5 * mu2(here)
    dlnu = -cool * dmu2 / mu2(here) / (2.0 * drive.friction * u + 1.5 * cool)
    return tuple(float(x) for x in s), float(dlnu)


def relaxation_time(law, drive, tolerance: float = 1e-4, t_max: float = 2000.0) -> float:
    """The time [τ_c(0)] after which the order-3 kinetic solution from the Maxwellian at u = 1
    stays within ``tolerance`` of its steady state in ln u and within ``tolerance``/10 in a2
    (quadratic variant; at least 10 τ_c(0), rounded up to a whole τ_c(0)). ``ValueError`` if
    it has not settled by ``t_max``."""
    st = kinetics.steady_state(law, drive, order=3, linear=False)
    t = np.linspace(0.0, t_max, 4001)
    sol = kinetics.solve(law, t, order=3, drive=drive)
    bad = (np.abs(np.log(sol.u / st.u)) > tolerance) | (np.abs(sol.a2 - st.a2) > tolerance / 10)
    if bad[-1]:
        raise ValueError(f"t_max: the gas has not settled by t = {t_max:g} τ_c(0)")
    last = t[np.flatnonzero(bad)[-1] + 1] if bad.any() else 0.0
    return float(max(10.0, math.ceil(last)))


class _EnergyLog:
    """An observer of :func:`granulargas.engines.dsmc.simulate` or
    :func:`granulargas.engines.edmd.simulate`: per member (one list each, in
    the order the members run) the energy lost in collisions at each time, T0."""

    def __init__(self):
        self.members: list[list[float]] = []
        self._sim = None

    def __call__(self, sim, obs) -> None:
        if sim is not self._sim:
            self._sim = sim
            self.members.append([])
        self.members[-1].append(float(obs.energy_lost))


@dataclass(frozen=True)
class SteadyRun:
    """A DSMC or EDMD ensemble in the steady state of a drive, against the kinetic theory (one
    run of :func:`steady`). Every :class:`~granulargas.analysis.common.Measured` is per member the
    mean over the snapshots from ``t_relax`` on, then the mean and standard error across the
    members. Units: u = T/T0, rates in 1/τ_c(0), times in τ_c(0)."""

    #: the restitution law and the drive (:class:`granulargas.forcing.Drive`)
    law: object
    drive: object
    #: particles and members
    n_particles: int
    ensemble: int
    #: the DSMC step: mean collisions per particle per step at most (the engine shortens it
    #: further under a strong drive: the drive changes u by at most this/16 in a step); None
    #: for EDMD
    collisions_per_step: float | None
    #: the start of the averaging window and its length, τ_c(0)
    t_relax: float
    t_average: float
    #: the engine's result (:func:`granulargas.engines.dsmc.simulate` or
    #: :func:`granulargas.engines.edmd.simulate`)
    dataset: object = field(repr=False)
    #: u_st and the Sonine coefficients measured in the steady state
    u: Measured
    a2: Measured
    a3: Measured
    a4: Measured
    #: the collisions' cooling rate, (2/(3N)) dE_lost/dt over the window [1/τ_c(0)], and the
    #: drive's heating ξ0² − 2γ u (per member): equal in a steady state
    cooling: Measured
    heating: Measured
    #: the kinetic theory's cooling ζu at the measured state, (2/3)(8π)^{-1/2} ⟨u^{3/2}⟩
    #: μ2(u, a2, a3, a4) [1/τ_c(0)], and the u of the energy balance with the measured shape
    cooling_theory: Measured
    u_balance: Measured
    #: collisions per particle per τ_c(0) in the window
    collision_frequency: Measured
    #: per member ratios, then across members: the measured cooling over the drive's mean
    #: heating (1 within the statistics), over the kinetic theory's cooling at the measured
    #: state, and u_st over the u of that balance
    cooling_over_heating: Measured
    cooling_over_theory: Measured
    u_over_balance: Measured
    #: the steady states of :data:`THEORIES` (:class:`granulargas.theory.driven.SteadyState`),
    #: keyed "2 linear" … "3 quadratic"
    theory: dict = field(default_factory=dict, repr=False)
    #: per theory key: (∂a_k/∂a_{K+1} for k = 2 … K, ∂ln u/∂a_{K+1}) (:func:`steady_sensitivity`)
    sensitivity: dict = field(default_factory=dict, repr=False)
    #: the engine (:data:`ENGINES`); for EDMD its packing fraction φ and the drive's kick
    #: interval [τ_c(0)] (0: chosen at each kick from the temperature); None for DSMC
    engine: str = "dsmc"
    packing_fraction: float | None = None
    kick_interval: float | None = None
    #: EDMD observing its collective fields (``structure=`` with grids): per grid (cells per
    #: axis ascending) the edge [σ] and the kinetic energy of the coarse-grained flow over the
    #: whole in excess of its value for velocities independent of the positions
    #: (``flow_energy_fraction − flow_energy_baseline``,
    #: :mod:`granulargas.engines.structure`); empty otherwise
    cell_edges: tuple = ()
    flow_energy_excess: tuple = ()

    @property
    def epsilon(self) -> float | None:
        """The constant ε of the law (None for a law whose ε depends on the impact speed)."""
        return self.law.constant_epsilon

    @property
    def strength(self) -> float:
        """ξ0², the drive's noise [(T0/m)/τ_c(0)]."""
        return float(self.drive.noise)

    def measured(self, name: str) -> Measured:
        """``u``, ``a2``, ``a3`` or ``a4`` as measured."""
        checks.choice("name", name, ("u", "a2", "a3", "a4"))
        return getattr(self, name)

    def check(self, key: str, name: str, z: float) -> dict:
        """u (relative), a2 or a3 (``name``) against the theory ``key`` ("2 linear" …): the
        allowance z σ + |S| (|a_{K+1}| + z σ_{K+1}), the statistical error plus the first-order
        shift by the next coefficient as measured (:func:`steady_sensitivity`); for u the
        difference and allowance are in ln u. Returns a dict: predicted, difference,
        allowance, truncation_bound, z (the difference in standard errors) and ``within``."""
        checks.choice("key", key, tuple(self.theory))
        checks.choice("name", name, ("u", "a2", "a3"))
        state = self.theory[key]
        k = state.order
        if name == "a3" and k < 3:
            raise ValueError(f"name: order {k} has no a3")
        nxt = self.measured(f"a{k + 1}")
        s, dlnu = self.sensitivity[key]
        if name == "u":
            diff, err = math.log(self.u.value / state.u), self.u.stderr / self.u.value
            sens, predicted = dlnu, state.u
        else:
            i = int(name[1:]) - 2
            m = self.measured(name)
            diff, err, sens, predicted = m.value - state.a[i], m.stderr, s[i], state.a[i]
        bound = abs(sens) * (abs(nxt.value) + z * nxt.stderr)
        allowance = z * err + bound
        return {
            "predicted": float(predicted),
            "difference": float(diff),
            "allowance": float(allowance),
            "truncation_bound": float(bound),
            "z": float(diff / err) if err > 0 else math.inf,
            "within": bool(abs(diff) <= allowance),
        }

    def energy_check(self, z: float) -> dict:
        """The energy balance: the measured cooling against the drive's heating (the engine's
        budget), against the kinetic theory's cooling at the measured state, and u_st against
        the u of that balance. Each as {difference, stderr, z, within} (relative differences,
        the errors of independent members' ratios; ``within``: |z| <= ``z``)."""

        def entry(ratio: Measured) -> dict:
            d = ratio.value - 1.0
            zz = d / ratio.stderr if ratio.stderr > 0 else math.inf
            return {"difference": d, "stderr": ratio.stderr, "z": zz, "within": abs(zz) <= z}

        return {
            name: entry(getattr(self, name))
            for name in ("cooling_over_heating", "cooling_over_theory", "u_over_balance")
        }

    def to_dict(self) -> dict:
        """The run's numbers for ``driven.json``: the measured values, the theories with their
        sensitivities and the checks at the Student-t bound of the ensemble for one point."""
        z = z_limit(self.ensemble, 1)
        out = fields_dict(self, leave_out=("dataset", "theory", "sensitivity"))
        out["law"], out["drive"] = self.law.to_dict(), self.drive.to_dict()
        out["theory"] = {k: s.to_dict() for k, s in self.theory.items()}
        out["sensitivity"] = {
            k: {"da": list(s), "dlnu": d} for k, (s, d) in self.sensitivity.items()
        }
        out["checks"] = {
            k: {
                n: self.check(k, n, z)
                for n in ("u", "a2", "a3")
                if n != "a3" or self.theory[k].order >= 3
            }
            for k in self.theory
        }
        out["energy_checks"] = self.energy_check(z)
        out["z_one_point"] = z
        return out

    def plot_a2(self, ax=None, color=None):
        """a2(t): the ensemble mean with its standard error (band), the theories' steady
        a2 (order 2 linear dotted, order 3 quadratic dashed) and the start of the averaging
        window (grey). Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t, a2, err = ds.t.values, ds.a2.values, ds.a2_stderr.values
        (line,) = ax.plot(t, a2, "-", color=color, lw=1, label=self._label())
        c = line.get_color()
        ax.fill_between(t, a2 - err, a2 + err, color=c, alpha=0.25, lw=0)
        ax.axhline(self.theory["2 linear"].a2, ls=":", color=c)
        ax.axhline(self.theory["3 quadratic"].a2, ls="--", color=c)
        ax.axvline(self.t_relax, color="0.6", lw=0.8)
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("a2")
        return ax

    def plot_u(self, ax=None, color=None):
        """u(t)/u_st of the order-3 quadratic theory: the ensemble mean with its standard
        error (band), 1 (the theory) and the start of the averaging window. Returns the Axes."""
        ax = axes(ax)
        ds, u_st = self.dataset, self.theory["3 quadratic"].u
        t, u, err = ds.t.values, ds.u.values / u_st, ds.u_stderr.values / u_st
        (line,) = ax.plot(t, u, "-", color=color, lw=1, label=self._label())
        ax.fill_between(t, u - err, u + err, color=line.get_color(), alpha=0.25, lw=0)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axvline(self.t_relax, color="0.6", lw=0.8)
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("u / u_st (order 3)")
        return ax

    def _label(self) -> str:
        law = f"ε = {self.epsilon:g}" if self.epsilon is not None else self.law.label()
        return f"{law}, ξ0² = {self.strength:g}"


def _member_window(ds, name: str, keep) -> np.ndarray:
    return ds[f"{name}_member"].values[:, keep]


def steady(
    law,
    drive,
    n: int,
    ensemble: int,
    seed: int = 0,
    t_relax: float | None = None,
    t_average: float = 100.0,
    points: int = 100,
    *,
    engine: str = "dsmc",
    packing_fraction: float | None = None,
    **options,
) -> SteadyRun:
    """A DSMC (``engine="dsmc"``) or EDMD (``engine="edmd"``, at ``packing_fraction`` φ)
    ensemble of ``law`` under ``drive`` (``n`` particles, ``ensemble`` members) from the
    Maxwellian at u = 1 to ``t_relax`` + ``t_average`` [τ_c(0)], observed at ``points`` + 1
    equally spaced times from ``t_relax`` on (and 10 before): the steady state measured over
    those and compared with the theory (module docstring), the same statistics for both
    engines. ``t_relax`` None: :func:`relaxation_time`. ``options`` go to
    :func:`granulargas.engines.dsmc.simulate` (``collisions_per_step``, ``threads``, …) or
    :func:`granulargas.engines.edmd.simulate` (``kick_interval``, ``tc``, …)."""
    engine = checks.choice("engine", engine, ENGINES)
    if engine == "edmd":
        if packing_fraction is None:
            raise ValueError("packing_fraction: EDMD needs one (in (0, 0.5))")
        packing_fraction = checks.scalar(
            "packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True,
            high_open=True,
        )  # fmt: skip
    elif packing_fraction is not None:
        raise ValueError("packing_fraction: DSMC has none; give it with engine='edmd'")
    law = models.check_law("law", law)
    drive = forcing.as_drive(drive)
    if drive.is_free:
        raise ValueError("drive: free cooling has no steady state; give a drive with noise")
    if t_relax is None:
        t_relax = relaxation_time(law, drive)
    t_relax = checks.scalar("t_relax", t_relax, low=0.0, low_open=True)
    t_average = checks.scalar("t_average", t_average, low=0.0, low_open=True)
    points = checks.integer("points", points, low=2)
    times = np.concatenate(
        [np.linspace(0.0, t_relax, 11)[:-1], np.linspace(t_relax, t_relax + t_average, points + 1)]
    )
    log = _EnergyLog()
    run = {"seed": seed, "ensemble": ensemble, "drive": drive, "observers": (log,),
           "progress": False, **options}  # fmt: skip
    if engine == "edmd":
        ds = edmd.simulate(n, packing_fraction, law, times, **run)
    else:
        ds = dsmc.simulate(n, law, times, **run)
    keep = times >= t_relax
    first, last = int(np.flatnonzero(keep)[0]), times.size - 1
    span = times[last] - times[first]
    u_m = _member_window(ds, "u", keep)
    flow = ()
    if "flow_energy_fraction_member" in ds:
        excess = (ds["flow_energy_fraction_member"] - ds["flow_energy_baseline_member"]).values
        flow = tuple(across_members(x) for x in excess[:, keep].mean(axis=1).T)
    a_m = {k: _member_window(ds, k, keep).mean(axis=1) for k in ("a2", "a3", "a4")}
    lost = np.array(log.members)
    if lost.shape != (ensemble, times.size):
        raise RuntimeError(f"energy log: expected {ensemble} members × {times.size} times")
    cooling = 2.0 / (3.0 * n) * (lost[:, last] - lost[:, first]) / span
    heating = drive.noise - 2.0 * drive.friction * u_m.mean(axis=1)
    ncoll = ds["collisions_per_particle_member"].values
    frequency = (ncoll[:, last] - ncoll[:, first]) / span
    # the kinetic theory's cooling and energy balance at each member's measured a2, a3, a4
    mom = law_moments.LawMoments(law, 4, n_moments=1, u_max=1.5 * float(np.max(u_m)))
    c = 2.0 / 3.0 * driven_theory.B0
    cool_th, u_bal = [], []
    for m in range(ensemble):
        a = np.array([a_m["a2"][m], a_m["a3"][m], a_m["a4"][m]])
        u_mean = float(u_m[m].mean())
        cool_th.append(c * float(np.mean(u_m[m] ** 1.5)) * mom.polynomials(u_mean)[0](a))

        def excess(x, a=a):
            v = math.exp(x)
            return c * v**1.5 * mom.polynomials(v)[0](a) + 2.0 * drive.friction * v - drive.noise

        x0 = math.log(u_mean)
        u_bal.append(math.exp(optimize.brentq(excess, x0 - 1.0, x0 + 1.0, xtol=1e-14)))
    u_bal = np.array(u_bal)
    cool_th = np.array(cool_th)
    theory, sens = {}, {}
    for order, lin in THEORIES:
        st = kinetics.steady_state(law, drive, order=order, linear=lin)
        theory[_key(order, lin)] = st
        sens[_key(order, lin)] = steady_sensitivity(st)
    return SteadyRun(
        law=law,
        drive=drive,
        n_particles=int(n),
        ensemble=int(ensemble),
        collisions_per_step=(float(ds.attrs["collisions_per_step"]) if engine == "dsmc" else None),
        t_relax=float(t_relax),
        t_average=float(t_average),
        dataset=ds,
        u=across_members(u_m.mean(axis=1)),
        a2=across_members(a_m["a2"]),
        a3=across_members(a_m["a3"]),
        a4=across_members(a_m["a4"]),
        cooling=across_members(cooling),
        heating=across_members(heating),
        cooling_theory=across_members(cool_th),
        u_balance=across_members(u_bal),
        collision_frequency=across_members(frequency),
        cooling_over_heating=across_members(cooling / heating),
        cooling_over_theory=across_members(cooling / cool_th),
        u_over_balance=across_members(u_m.mean(axis=1) / u_bal),
        theory=theory,
        sensitivity=sens,
        engine=engine,
        packing_fraction=packing_fraction,
        kick_interval=float(ds.attrs["kick_interval"]) if engine == "edmd" else None,
        cell_edges=tuple(float(x) for x in ds["cell_edge"].values) if flow else (),
        flow_energy_excess=flow,
    )


def _window(law, drive, collisions: float) -> float:
    """The averaging window [τ_c(0)] of ``collisions`` per particle at the theory's steady
    collision frequency (order 3, quadratic)."""
    st = kinetics.steady_state(law, drive, order=3, linear=False)
    return float(math.ceil(collisions / st.collision_frequency))


def white_noise(epsilons=EPSILONS, n=20_000, ensemble=8, collisions=60.0, points=60, seed=1,
                **options) -> Runs[SteadyRun]:  # fmt: skip
    """Constant ε under the white noise that holds the Maxwellian at u = 1
    (:func:`white_noise_strength`): one :func:`steady` run per ε, averaged over ``collisions``
    per particle after :func:`relaxation_time`; keyed by ε. ``options``: of
    :func:`granulargas.engines.dsmc.simulate`."""
    out = []
    for k, eps in enumerate(epsilons):
        law = models.Constant(eps)
        drive = forcing.WhiteNoise(white_noise_strength(eps))
        t_avg = _window(law, drive, collisions)
        out.append(steady(law, drive, n, ensemble, seed=seed + k, t_average=t_avg,
                          points=points, **options))  # fmt: skip
    return Runs("epsilon", out)


def viscoelastic(delta=DELTA, strengths=STRENGTHS, n=20_000, ensemble=8, collisions=60.0,
                 points=60, seed=101, **options) -> Runs[SteadyRun]:  # fmt: skip
    """A viscoelastic gas of ``delta`` under white noise of each of ``strengths`` (ξ0²): one
    :func:`steady` run each, keyed by ``strength``; as :func:`white_noise` otherwise."""
    law = models.Viscoelastic(checks.scalar("delta", delta, low=0.0, low_open=True))
    out = []
    for k, xi2 in enumerate(strengths):
        drive = forcing.WhiteNoise(xi2)
        t_avg = _window(law, drive, collisions)
        out.append(steady(law, drive, n, ensemble, seed=seed + k, t_average=t_avg,
                          points=points, **options))  # fmt: skip
    return Runs("strength", out)


@dataclass(frozen=True)
class DrivenValidation:
    """The driven-gas validation (:func:`validation`): the white-noise runs at constant ε, the
    viscoelastic runs at several strengths, and the step study (ε = 0.5 at several DSMC
    steps; empty at the small scale)."""

    #: the scale of :data:`SIZES` and its sizes
    scale: str
    sizes: dict
    white_noise: Runs = field(repr=False)
    viscoelastic: Runs = field(repr=False)
    steps: Runs = field(repr=False)
    #: wall-clock seconds of the whole
    wall_seconds: float = 0.0

    def to_dict(self) -> dict:
        """``driven.json``: the sizes, every run's :meth:`SteadyRun.to_dict` (keyed by ε, by
        ξ0² and by the step) and the provenance."""
        return {
            "scale": self.scale,
            "sizes": {k: list(v) if isinstance(v, tuple) else v for k, v in self.sizes.items()},
            "collisions_per_step": COLLISIONS_PER_STEP,
            "white_noise": {f"{r.epsilon:g}": r.to_dict() for r in self.white_noise},
            "viscoelastic": {f"{r.strength:g}": r.to_dict() for r in self.viscoelastic},
            "steps": {f"{r.collisions_per_step:g}": r.to_dict() for r in self.steps},
            "wall_seconds": self.wall_seconds,
            **io.provenance(),
        }


def validation(scale: str = "small", threads=None) -> DrivenValidation:
    """The runs of ``docs/validation.md`` "Driven gases: steady states" at ``scale`` ("small"
    or "full", :data:`SIZES`), every DSMC step :data:`COLLISIONS_PER_STEP`, except the step
    study's."""
    scale = checks.choice("scale", scale, tuple(SIZES))
    size = SIZES[scale]
    common = {
        "n": size["n"], "ensemble": size["ensemble"], "collisions": size["collisions"],
        "points": size["points"], "threads": threads,
    }  # fmt: skip
    start = time.perf_counter()
    wn = white_noise(collisions_per_step=COLLISIONS_PER_STEP, **common)
    ve = viscoelastic(collisions_per_step=COLLISIONS_PER_STEP, **common)
    steps = []
    for k, cps in enumerate(size["steps"]):
        eps = 0.5
        law, drive = models.Constant(eps), forcing.WhiteNoise(white_noise_strength(eps))
        steps.append(
            steady(law, drive, size["n"], size["ensemble"], seed=201 + k,
                   t_average=_window(law, drive, size["collisions"]), points=size["points"],
                   threads=threads, collisions_per_step=cps)
        )  # fmt: skip
    return DrivenValidation(
        scale=scale,
        sizes=dict(size),
        white_noise=wn,
        viscoelastic=ve,
        steps=Runs("collisions_per_step", steps),
        wall_seconds=time.perf_counter() - start,
    )


#: The packing fraction φ of the EDMD runs of :func:`edmd_against_dsmc`.
EDMD_PACKING_FRACTION = 0.05
#: The constant ε of the white-noise cases of :func:`edmd_against_dsmc` (ξ0² = (1 − ε²)/3).
EDMD_EPSILONS = (0.9, 0.7)
#: The strength ξ0² of the viscoelastic case of :func:`edmd_against_dsmc` (δ = :data:`DELTA`).
EDMD_STRENGTH = 0.1
#: The lower φ at which the ε = 0.7 case of :func:`edmd_against_dsmc` runs again.
EDMD_LOWER_PACKING_FRACTION = 0.02
#: The middle cell edge [σ] of the coarse grids on which :func:`edmd_against_dsmc` observes
#: EDMD's flow energy (:attr:`SteadyRun.flow_energy_excess`): the grids of about half, one and
#: two of it.
FLOW_CELL_EDGE = 4.0

#: The sizes of :func:`edmd_against_dsmc` by scale, for both engines (as :data:`SIZES`):
#: ``small`` (the CI test) takes about 25 s on one core, ``full`` (``docs/validation.md``)
#: about 15 minutes of one core (EDMD's about 1.5 µs per collision of a particle, 85 % of
#: it, against DSMC's 0.3 µs).
EDMD_SIZES = {
    "small": {"n": 3_000, "ensemble": 8, "collisions": 40.0, "points": 40},
    "full": {"n": 20_000, "ensemble": 16, "collisions": 200.0, "points": 200},
}


def edmd_cases() -> tuple:
    """The (label, law, drive, φ) of :func:`edmd_against_dsmc`: at φ =
    :data:`EDMD_PACKING_FRACTION` constant ε of :data:`EDMD_EPSILONS` under the white noise
    (1 − ε²)/3 ("ε = 0.9", …) and viscoelastic δ = :data:`DELTA` under white noise of
    :data:`EDMD_STRENGTH` ("δ = 0.1, ξ0² = 0.1"); then ε = 0.7 at φ =
    :data:`EDMD_LOWER_PACKING_FRACTION` ("ε = 0.7, φ = 0.02")."""
    phi, low = EDMD_PACKING_FRACTION, EDMD_LOWER_PACKING_FRACTION

    def white(eps):
        return models.Constant(eps), forcing.WhiteNoise(white_noise_strength(eps))

    out = [(f"ε = {eps:g}", *white(eps), phi) for eps in EDMD_EPSILONS]
    out.append((f"δ = {DELTA:g}, ξ0² = {EDMD_STRENGTH:g}", models.Viscoelastic(DELTA),
                forcing.WhiteNoise(EDMD_STRENGTH), phi))  # fmt: skip
    out.append((f"ε = 0.7, φ = {low:g}", *white(0.7), low))
    return tuple(out)


def flow_grids(n: int, packing_fraction: float) -> tuple:
    """The cells per axis of the grids on which :func:`edmd_against_dsmc` observes the flow
    energy of ``n`` particles at ``packing_fraction``: m = ⌊L/e⌋, m/2 and 2m (those within
    1 … 128), L the box edge [σ], e the edge :data:`FLOW_CELL_EDGE`."""
    edge = (n * math.pi / (6.0 * packing_fraction)) ** (1.0 / 3.0)
    m = max(1, int(edge // FLOW_CELL_EDGE))
    return tuple(sorted({k for k in (m // 2, m, 2 * m) if 1 <= k <= 128}))


@dataclass(frozen=True)
class EngineComparison:
    """One (law, drive) in EDMD at a packing fraction and in DSMC (molecular chaos) at the
    same sizes (:func:`edmd_against_dsmc`), each a :class:`SteadyRun` with its theories.

    :meth:`difference` is EDMD − DSMC: relative for u and the collision frequency
    (EDMD/DSMC − 1), absolute for a2 and a3, with the standard error of the difference of
    the two independent ensembles (each across its members) and z = difference/error."""

    #: the case's label (:func:`edmd_cases`)
    label: str
    edmd: SteadyRun = field(repr=False)
    dsmc: SteadyRun = field(repr=False)

    def difference(self, name: str) -> dict:
        """EDMD − DSMC of ``u``, ``a2``, ``a3`` or ``collision_frequency`` (collisions per
        particle per τ_c(0)): {difference, stderr, z}."""
        checks.choice("name", name, ("u", "a2", "a3", "collision_frequency"))
        e, d = getattr(self.edmd, name), getattr(self.dsmc, name)
        if name in ("u", "collision_frequency"):
            diff = e.value / d.value - 1.0
            err = e.value / d.value * math.hypot(e.stderr / e.value, d.stderr / d.value)
        else:
            diff, err = e.value - d.value, math.hypot(e.stderr, d.stderr)
        return {"difference": diff, "stderr": err, "z": diff / err if err > 0 else math.inf}

    def to_dict(self) -> dict:
        """The case for ``driven_edmd.json``: both runs' :meth:`SteadyRun.to_dict`, the
        differences of u, a2, a3 and the collision frequency, and each engine's checks of u
        and a2 against order 3 (quadratic) at the Student-t bound for one point."""
        z = z_limit(self.edmd.ensemble, 1)
        names = ("u", "a2", "a3", "collision_frequency")
        return {
            "label": self.label,
            "edmd_minus_dsmc": {n: self.difference(n) for n in names},
            "order_3": {
                engine: {n: run.check("3 quadratic", n, z) for n in ("u", "a2")}
                for engine, run in (("edmd", self.edmd), ("dsmc", self.dsmc))
            },
            "edmd": self.edmd.to_dict(),
            "dsmc": self.dsmc.to_dict(),
        }


@dataclass(frozen=True)
class DrivenEdmd:
    """EDMD against DSMC in the steady state of a drive (:func:`edmd_against_dsmc`): one
    :class:`EngineComparison` per case of :func:`edmd_cases`, keyed by ``label``."""

    #: the scale of :data:`EDMD_SIZES` and its sizes
    scale: str
    sizes: dict
    #: EDMD's φ (of every case but the last, :func:`edmd_cases`)
    packing_fraction: float
    cases: Runs = field(repr=False)
    #: wall-clock seconds of the whole and of each engine's runs
    wall_seconds: float = 0.0
    edmd_seconds: float = 0.0
    dsmc_seconds: float = 0.0

    def to_dict(self) -> dict:
        """``driven_edmd.json``: the sizes, each case's :meth:`EngineComparison.to_dict` (keyed
        by its label) and the provenance."""
        return {
            "scale": self.scale,
            "sizes": dict(self.sizes),
            "packing_fraction": self.packing_fraction,
            "collisions_per_step": COLLISIONS_PER_STEP,
            "cases": {c.label: c.to_dict() for c in self.cases},
            "wall_seconds": self.wall_seconds,
            "edmd_seconds": self.edmd_seconds,
            "dsmc_seconds": self.dsmc_seconds,
            **io.provenance(),
        }


def edmd_against_dsmc(scale: str = "small", threads=1, **edmd_options) -> DrivenEdmd:
    """EDMD against DSMC for each case of :func:`edmd_cases`, both engines at the sizes of
    :data:`EDMD_SIZES` (``scale``: "small" or "full"), the same relaxation
    (:func:`relaxation_time`) and window (``collisions`` per particle at the theory's steady
    collision frequency), independent seeds; DSMC at the step :data:`COLLISIONS_PER_STEP` on
    ``threads``, EDMD with ``edmd_options`` (:func:`granulargas.engines.edmd.simulate`:
    ``kick_interval``, …), observing its flow energy on the grids of :func:`flow_grids` (S(k)
    on the 6 shortest wave vectors, no clusters; passive)."""
    scale = checks.choice("scale", scale, tuple(EDMD_SIZES))
    size = EDMD_SIZES[scale]
    start = time.perf_counter()
    out, wall = [], {"edmd": 0.0, "dsmc": 0.0}
    for k, (label, law, drive, phi) in enumerate(edmd_cases()):
        common = {"t_average": _window(law, drive, size["collisions"]), "points": size["points"]}
        fields = {"n2_max": 1, "grids": flow_grids(size["n"], phi), "cluster_cutoff": None}
        e = steady(law, drive, size["n"], size["ensemble"], seed=301 + k, engine="edmd",
                   packing_fraction=phi, structure=fields, **common, **edmd_options)  # fmt: skip
        d = steady(law, drive, size["n"], size["ensemble"], seed=401 + k, threads=threads,
                   collisions_per_step=COLLISIONS_PER_STEP, **common)  # fmt: skip
        for name, r in (("edmd", e), ("dsmc", d)):
            wall[name] += float(r.dataset.attrs["wall_seconds"])
        out.append(EngineComparison(label, e, d))
    return DrivenEdmd(
        scale=scale,
        sizes=dict(size),
        packing_fraction=EDMD_PACKING_FRACTION,
        cases=Runs("label", out),
        wall_seconds=time.perf_counter() - start,
        edmd_seconds=wall["edmd"],
        dsmc_seconds=wall["dsmc"],
    )
