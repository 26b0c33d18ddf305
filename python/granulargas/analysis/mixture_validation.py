"""Granular mixtures, DSMC against the kinetic theory: the runs behind ``docs/validation.md``
"Granular mixtures: species temperatures, theory against DSMC".

Units of :mod:`granulargas.mixture`: masses in the mean mass m̄, temperatures T_i/T0 with T0
the initial temperature of the mixture (T = Σ x_i T_i), time in τ_c(0) = 1/ν0 of the mixture.
Every number is a mean over independent ensemble members with its standard error
(:func:`granulargas.analysis.common.across_members`); never from correlated times of one run.

* **Constant α** (:data:`CASES`): binary mixtures of m1/m2 ∈ {2, 8} and σ1/σ2 ∈ {1, 2} at
  x1 = 1/2 and α = 0.9, 0.8 for every pair, each member from the engine's Maxwellians at T0,
  observed for about :data:`COLLISIONS` collisions per particle; per member, T1/T2 averaged
  over the scaling state (every time with at least :data:`SETTLED` collisions per particle),
  and a2 of each species likewise. The theory: the Maxwellian approximation's scaling
  state (:func:`granulargas.theory.mixture.temperature_ratios`) and the first Sonine correction
  (:func:`granulargas.theory.mixture_sonine.scaling_state`), whose a2_i are compared with
  DSMC's.
* **Viscoelastic binary** (:func:`viscoelastic_mixture`): two sizes of one material,
  σ1/σ2 = 2 (so m1/m2 = 8), x1 = 1/2, each pair's δ_ij from the contact of its two spheres
  (:class:`granulargas.mixture.Mixture` with ``restitution="materials"``); T1/T2(t) from DSMC
  against :func:`granulargas.theory.mixture.solve`, on a logarithmic grid to :data:`T_VISCO`.
  The non-equipartition |T1/T2 − 1| first grows from 0 and then fades as the gas cools and its
  collisions become elastic (the dissipation relative to the exchange goes as δ_ij u^{1/10});
  :class:`ViscoBinary` measures the peak and the last value with their errors.
* **EDMD against DSMC** (:func:`edmd_run`, :class:`EdmdCase`): the binary
  :data:`EDMD_CASE` in EDMD at each φ of :data:`EDMD_PHIS`, its T1/T2 against DSMC's (the
  dilute gas) shifted by the Enskog theory's change of T1/T2 at that φ (the contact values
  χ_ij weight each pair's collisions), and its growth between an early and a late window.
* **One species** (:func:`one_species`): a mixture of one species against the monodisperse run
  of the same law and seed, variable by variable.

:func:`validation` runs all at a scale of :data:`SIZES`; :meth:`MixtureValidation.to_dict` is
``docs/validation/mixtures.json``.

Layer 4 (analysis): imports the foundation, the mechanics (models, contact, mixture), the
theory and the engines.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from granulargas import checks, contact, io, models
from granulargas.analysis.common import Measured, across_members, jsonable
from granulargas.engines import dsmc, edmd
from granulargas.mixture import Mixture, Species
from granulargas.theory import mixture as mixture_theory
from granulargas.theory import mixture_sonine

#: The constant-α cases (m1/m2, σ1/σ2, α), x1 = :data:`X1`.
CASES = tuple((m, s, a) for a in (0.9, 0.8) for m in (2, 8) for s in (1, 2))
#: The number fraction of species 1 in every binary.
X1 = 0.5
#: The constant-α runs' length in collisions per particle (of a monodisperse gas of the same
#: α: the grid of :func:`constant_times`).
COLLISIONS = 100.0
#: The constant-α runs' number of observation intervals.
POINTS = 50
#: The collisions per particle after which a constant-α run is taken to be in its scaling
#: state: the ratios relax from T1 = T2 within 30–40 collisions per particle for the heavy
#: species of m1/m2 = 8, σ1/σ2 = 1 (an earlier window from 15 biased its T1/T2 low).
SETTLED = 40.0
#: The viscoelastic binary's material (SI units: Pa, 1, Pa s, Pa s, kg/m³).
VISCO_MATERIAL = {"young": 1e7, "poisson": 0.3, "eta1": 1e3, "eta2": 1e3, "density": 1e3}
#: The viscoelastic binary's diameters, big and small [:data:`VISCO_LENGTH` m].
VISCO_DIAMETERS = (2.0, 1.0)
#: The unit of :data:`VISCO_DIAMETERS` [m].
VISCO_LENGTH = 0.01
#: The viscoelastic binary's initial temperature T0 [J].
VISCO_T0 = 1e-8
#: The viscoelastic runs' last time [τ_c(0)].
T_VISCO = 1e5
#: The viscoelastic runs' observation times: 0 and a logarithmic grid from 0.1 τ_c(0).
VISCO_POINTS = 36

#: EDMD against DSMC: the binary (m1/m2, σ1/σ2, α) of :data:`CASES` run in EDMD at the
#: packing fractions :data:`EDMD_PHIS`, from nearly the dilute gas of DSMC to one where the
#: box exceeds the shear instability's size within the run; :data:`EDMD_PHI` is the report's.
EDMD_CASE = (8, 2, 0.9)
#: The packing fractions of the EDMD runs of :data:`EDMD_CASE`.
EDMD_PHIS = (0.01, 0.05, 0.1, 0.2)
#: The packing fraction of the report's EDMD run.
EDMD_PHI = 0.05

#: The sizes by scale, (particles, members): ``constant`` (each case), ``viscoelastic``,
#: ``edmd`` (:data:`EDMD_CASE` in EDMD) and ``one`` (the one-species comparison). ``small``
#: (the CI test) takes about half a minute on one core; ``full`` (``docs/validation.md``)
#: about fifteen minutes on one core.
SIZES = {
    "small": {"constant": (20_000, 4), "viscoelastic": (20_000, 4), "edmd": (2_000, 4),
              "one": (5_000, 1)},
    "full": {"constant": (400_000, 8), "viscoelastic": (200_000, 8), "edmd": (20_000, 8),
             "one": (50_000, 1)},
}  # fmt: skip


def binary(mass_ratio: float, diameter_ratio: float, alpha: float, x1: float = X1) -> Mixture:
    """The binary of species 1 (mass m1/m2 = ``mass_ratio``, diameter σ1/σ2 =
    ``diameter_ratio``, fraction ``x1``) and species 2 with the constant α for every pair."""
    return Mixture(
        [Species(float(mass_ratio), float(diameter_ratio), float(x1), name="1"),
         Species(1.0, 1.0, 1.0 - float(x1), name="2")],
        models.Constant(float(alpha)),
    )  # fmt: skip


def viscoelastic_mixture() -> Mixture:
    """The viscoelastic binary: two sizes (:data:`VISCO_DIAMETERS`) of one material
    (:data:`VISCO_MATERIAL`), x1 = :data:`X1`, pair laws from the materials."""
    mat = contact.Material(**VISCO_MATERIAL)
    big, small = VISCO_DIAMETERS
    return Mixture(
        [Species.of_material(mat, big, X1, name="big"),
         Species.of_material(mat, small, 1.0 - X1, name="small")],
        "materials", T0=VISCO_T0, length=VISCO_LENGTH,
    )  # fmt: skip


def constant_times(alpha: float) -> np.ndarray:
    """The constant-α runs' times [τ_c(0)]: uniform in the collisions per particle c of a
    monodisperse gas of the same α, t = t0 (exp(c/t0) − 1) with Haff's t0 = 6/(1 − α²), c from
    0 to :data:`COLLISIONS` at :data:`POINTS` intervals."""
    t0 = 6.0 / (1.0 - float(alpha) ** 2)
    return t0 * np.expm1(np.linspace(0.0, COLLISIONS, POINTS + 1) / t0)


def _members(ds, name: str) -> np.ndarray:
    """The per-member values of ``name`` (members first), also for one member."""
    member = f"{name}_member"
    return ds[member].values if member in ds else ds[name].values[None]


@dataclass
class ConstantCase:
    """A constant-α binary: DSMC's scaling state against the theory."""

    mass_ratio: float
    diameter_ratio: float
    alpha: float
    #: DSMC's T1/T2 over the scaling state, mean and standard error across the members
    ratio: Measured
    #: DSMC's a2 of each species over the scaling state
    a2: tuple[Measured, Measured]
    #: the Maxwellian approximation's T1/T2
    maxwellian: float
    #: the first Sonine correction's T1/T2 and a2 of each species
    sonine: float
    sonine_a2: tuple[float, float]
    #: the collisions per particle at the end of the window's start, and at the end
    settled_at: float
    collisions: float

    def gap(self, theory: str) -> float:
        """(DSMC − theory)/theory of T1/T2, ``theory`` "maxwellian" or "sonine"."""
        return self.ratio.value / getattr(self, theory) - 1.0

    def z(self, theory: str) -> float:
        """(DSMC − theory)/σ of T1/T2."""
        return self.ratio.z(getattr(self, theory))

    def to_dict(self) -> dict:
        return jsonable({
            "mass_ratio": self.mass_ratio, "diameter_ratio": self.diameter_ratio,
            "alpha": self.alpha, "ratio": self.ratio.value, "ratio_stderr": self.ratio.stderr,
            "members": self.ratio.runs,
            "a2": [a.value for a in self.a2], "a2_stderr": [a.stderr for a in self.a2],
            "maxwellian": self.maxwellian, "sonine": self.sonine,
            "sonine_a2": list(self.sonine_a2),
            "gap_maxwellian": self.gap("maxwellian"), "z_maxwellian": self.z("maxwellian"),
            "gap_sonine": self.gap("sonine"), "z_sonine": self.z("sonine"),
            "settled_at": self.settled_at, "collisions": self.collisions,
        })  # fmt: skip


def constant_run(mass_ratio, diameter_ratio, alpha, size, seed: int = 0, threads=None):
    """The DSMC runs of a constant-α case (module docstring), ``size`` = (particles,
    members): the Dataset of :func:`granulargas.engines.dsmc.simulate`."""
    n, members = size
    mix = binary(mass_ratio, diameter_ratio, alpha)
    times = constant_times(alpha)
    return dsmc.simulate(n, None, times, seed=seed, ensemble=members, mixture=mix,
                         threads=threads, progress=False)  # fmt: skip


def constant_of(ds) -> ConstantCase:
    """The constant-α case of a Dataset of :func:`constant_run` (its mixture from the
    attributes)."""
    mix = Mixture.from_dict(json.loads(ds.attrs["mixture"]))
    law = next(iter(mix.laws.values()))
    cpp = ds.collisions_per_particle.values
    keep = cpp >= SETTLED
    if keep.sum() < 3:
        raise RuntimeError(f"the run reached only {cpp[-1]:.1f} collisions per particle")
    u = _members(ds, "u_species")[:, keep]
    a2 = _members(ds, "a2_species")[:, keep]
    ratio = across_members((u[:, :, 0] / u[:, :, 1]).mean(axis=1))
    a2_m = tuple(across_members(a2[:, :, k].mean(axis=1)) for k in range(2))
    state = mixture_sonine.scaling_state(mix)
    maxw = mixture_theory.temperature_ratios(mix)
    return ConstantCase(
        float(mix.masses[0] / mix.masses[1]), float(mix.diameters[0] / mix.diameters[1]),
        float(law.constant_epsilon), ratio, a2_m,
        float(maxw[0] / maxw[1]), float(state.ratios[0] / state.ratios[1]),
        (float(state.a2[0]), float(state.a2[1])), float(cpp[keep][0]), float(cpp[-1]),
    )  # fmt: skip


def constant_case(mass_ratio, diameter_ratio, alpha, size, seed: int = 0,
                  threads=None) -> ConstantCase:  # fmt: skip
    """One constant-α case (module docstring) with ``size`` = (particles, members)."""
    return constant_of(constant_run(mass_ratio, diameter_ratio, alpha, size, seed, threads))


@dataclass
class ViscoBinary:
    """The viscoelastic binary's T1/T2(t): DSMC against the Maxwellian theory."""

    mixture: Mixture
    t: np.ndarray
    #: DSMC's T1/T2 per time: mean and standard error across the members (shape (n_t,))
    ratio: np.ndarray
    ratio_stderr: np.ndarray
    #: the theory's T1/T2 (Maxwellian, first Sonine correction) and u = T/T0 at the same
    #: times
    theory: np.ndarray
    sonine: np.ndarray
    u: np.ndarray
    u_theory: np.ndarray
    collisions: float
    members: int

    @property
    def peak_index(self) -> int:
        """The time index of DSMC's largest |T1/T2 − 1|."""
        return int(np.argmax(np.abs(self.ratio - 1.0)))

    @property
    def theory_peak_index(self) -> int:
        """The time index of the theory's largest |T1/T2 − 1| on the output grid."""
        return int(np.argmax(np.abs(self.theory - 1.0)))

    @property
    def fade(self) -> Measured:
        """How far the non-equipartition has faded by the last time: DSMC's
        |T1/T2 − 1| at its peak minus that at the last time, with its error (the two times'
        errors combined as independent, an upper bound for positively correlated times)."""
        k = self.peak_index
        d = abs(self.ratio[k] - 1.0) - abs(self.ratio[-1] - 1.0)
        return Measured(float(d), float(math.hypot(self.ratio_stderr[k], self.ratio_stderr[-1])),
                        self.members)  # fmt: skip

    def z(self, theory: str = "theory") -> np.ndarray:
        """(DSMC − theory)/σ of T1/T2 per time (0 where σ = 0, at t = 0); ``theory``
        "theory" (Maxwellian) or "sonine"."""
        err = np.where(self.ratio_stderr > 0, self.ratio_stderr, np.inf)
        return (self.ratio - getattr(self, theory)) / err

    def to_dict(self) -> dict:
        k, kt = self.peak_index, self.theory_peak_index
        return _plain({
            "mixture": self.mixture.to_dict(),
            "deltas": {f"{i}-{j}": law.delta for (i, j), law in self.mixture.laws.items()},
            "members": self.members, "collisions": self.collisions,
            "t": self.t, "ratio": self.ratio, "ratio_stderr": self.ratio_stderr,
            "theory": self.theory, "sonine": self.sonine, "u": self.u, "u_theory": self.u_theory,
            "z": self.z(), "z_sonine": self.z("sonine"),
            "peak": {"t": self.t[k], "ratio": self.ratio[k], "stderr": self.ratio_stderr[k],
                     "theory_t": self.t[kt], "theory_ratio": self.theory[kt]},
            "fade": self.fade.value, "fade_stderr": self.fade.stderr,
        })  # fmt: skip


def _plain(d: dict) -> dict:
    """:func:`~granulargas.analysis.common.jsonable` with numpy arrays as lists."""
    return jsonable({k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in d.items()})


def visco_times() -> np.ndarray:
    """0 and :data:`VISCO_POINTS` logarithmic times from 0.1 τ_c(0) to :data:`T_VISCO`."""
    return np.concatenate([[0.0], np.geomspace(0.1, T_VISCO, VISCO_POINTS)])


def viscoelastic_run(size, seed: int = 1, threads=None):
    """The DSMC runs of the viscoelastic binary (module docstring), ``size`` = (particles,
    members), at :func:`visco_times`: the Dataset of
    :func:`granulargas.engines.dsmc.simulate`."""
    n, members = size
    return dsmc.simulate(n, None, visco_times(), seed=seed, ensemble=members,
                         mixture=viscoelastic_mixture(), threads=threads,
                         progress=False)  # fmt: skip


def visco_of(ds) -> ViscoBinary:
    """The viscoelastic binary of a Dataset of :func:`viscoelastic_run` (or of any binary
    mixture's run: its mixture from the attributes, the theory at its times)."""
    mix = Mixture.from_dict(json.loads(ds.attrs["mixture"]))
    times = ds.t.values
    u = _members(ds, "u_species")
    members = u.shape[0]
    r = u[:, :, 0] / u[:, :, 1]
    mean = r.mean(axis=0)
    err = r.std(axis=0, ddof=1) / math.sqrt(members) if members > 1 else np.zeros_like(mean)
    sol = mixture_theory.solve(mix, times)
    son = mixture_sonine.solve(mix, times)
    return ViscoBinary(
        mix, times, mean, err, sol.ratio(0, 1), son.ratio(0, 1),
        ds.u.values, sol.u, float(ds.collisions_per_particle.values[-1]), members,
    )  # fmt: skip


def viscoelastic_binary(size, seed: int = 1, threads=None) -> ViscoBinary:
    """The viscoelastic binary (module docstring) with ``size`` = (particles, members)."""
    return visco_of(viscoelastic_run(size, seed, threads))


#: The early window of an EDMD run's growth test, in collisions per particle: the first
#: stretch of its scaling state.
EARLY = (SETTLED, 60.0)
#: The late window of an EDMD run's growth test, in collisions per particle: its last
#: stretch.
LATE = (80.0, math.inf)


@dataclass
class EdmdCase:
    """:data:`EDMD_CASE` in EDMD at one packing fraction against DSMC (the dilute gas) and the
    theory. The Enskog theory's T1/T2 at φ differs from the dilute one by the contact values
    χ_ij weighting each pair's collisions
    (:meth:`granulargas.mixture.Mixture.contact_values`): ``enskog_shift`` is that relative
    change in the Maxwellian approximation, and ``expected`` the first Sonine correction's
    dilute T1/T2 times it, what EDMD should show if the gas stays homogeneous and
    uncorrelated beyond χ_ij. ``early`` and ``late``: T1/T2 over the windows :data:`EARLY`
    and :data:`LATE` (a ratio that grows between them is no scaling state: the flow of an
    inhomogeneous cooling state counts in the kinetic temperatures, the heavy species'
    more)."""

    packing_fraction: float
    #: EDMD's T1/T2 over its scaling state, and DSMC's of the same binary (dilute)
    edmd: Measured
    dsmc: Measured
    #: the Maxwellian approximation's T1/T2 at φ and at 0, the first Sonine correction's at 0
    enskog: float
    dilute: float
    sonine: float
    #: EDMD's a2 of each species and the collisions per particle of its window's start
    a2: tuple[Measured, Measured]
    settled_at: float
    collisions: float
    #: EDMD's T1/T2 over the early and the late window, and late − early per member then
    #: across them (the two windows of a member are correlated; their difference is not)
    early: Measured
    late: Measured
    growth: Measured
    particles: int = 0

    @property
    def enskog_shift(self) -> float:
        """T1/T2 of the Enskog theory at φ over the dilute one's, minus 1 (Maxwellian)."""
        return self.enskog / self.dilute - 1.0

    @property
    def expected(self) -> float:
        """The first Sonine correction's T1/T2 with the Enskog shift."""
        return self.sonine * (1.0 + self.enskog_shift)

    @property
    def difference(self) -> Measured:
        """EDMD − DSMC of T1/T2, the two independent."""
        return Measured(self.edmd.value - self.dsmc.value,
                        math.hypot(self.edmd.stderr, self.dsmc.stderr),
                        min(self.edmd.runs or 0, self.dsmc.runs or 0))  # fmt: skip

    @property
    def excess(self) -> Measured:
        """EDMD's T1/T2 over DSMC's shifted by the Enskog theory, minus 1: what neither the
        dilute theory nor χ_ij explains (DSMC stands in for the dilute gas's exact T1/T2)."""
        want = self.dsmc.value * (1.0 + self.enskog_shift)
        err = math.hypot(self.edmd.stderr, self.dsmc.stderr * (1.0 + self.enskog_shift))
        return Measured(self.edmd.value / want - 1.0, err / want, self.edmd.runs)

    def to_dict(self) -> dict:
        d, x, g = self.difference, self.excess, self.growth
        return jsonable({
            "case": list(EDMD_CASE), "packing_fraction": self.packing_fraction,
            "particles": self.particles, "members": self.edmd.runs,
            "edmd": self.edmd.value, "edmd_stderr": self.edmd.stderr,
            "dsmc": self.dsmc.value, "dsmc_stderr": self.dsmc.stderr,
            "difference": d.value, "difference_stderr": d.stderr,
            "enskog": self.enskog, "dilute": self.dilute, "sonine": self.sonine,
            "enskog_shift": self.enskog_shift, "expected": self.expected,
            "excess": x.value, "excess_stderr": x.stderr,
            "early": self.early.value, "early_stderr": self.early.stderr,
            "late": self.late.value, "late_stderr": self.late.stderr,
            "growth": g.value, "growth_stderr": g.stderr,
            "a2": [a.value for a in self.a2], "a2_stderr": [a.stderr for a in self.a2],
            "settled_at": self.settled_at, "collisions": self.collisions,
        })  # fmt: skip


def edmd_run(size, packing_fraction: float = EDMD_PHI, seed: int = 30):
    """:data:`EDMD_CASE` in EDMD at ``packing_fraction`` on the constant-α runs' time grid
    (:func:`constant_times`), ``size`` = (particles, members): the Dataset of
    :func:`granulargas.engines.edmd.simulate`."""
    n, members = size
    times = constant_times(EDMD_CASE[2])
    return edmd.simulate(n, packing_fraction, None, times, seed=seed, ensemble=members,
                         mixture=binary(*EDMD_CASE), progress=False)  # fmt: skip


def _window(cpp, r, bounds) -> np.ndarray:
    keep = (cpp >= bounds[0]) & (cpp < bounds[1])
    if keep.sum() < 2:
        raise RuntimeError(f"no two output times with {bounds} collisions per particle")
    return r[:, keep].mean(axis=1)


def edmd_of(ds, reference: ConstantCase) -> EdmdCase:
    """The EDMD case of a Dataset of :func:`edmd_run` (its φ from the attributes), against
    the DSMC ``reference`` (the constant-α case of the same binary)."""
    phi = float(ds.attrs["packing_fraction"])
    cpp = ds.collisions_per_particle.values
    keep = cpp >= SETTLED
    if keep.sum() < 3:
        raise RuntimeError(f"the EDMD run reached only {cpp[-1]:.1f} collisions per particle")
    u = _members(ds, "u_species")
    a2 = _members(ds, "a2_species")[:, keep]
    r = u[:, :, 0] / u[:, :, 1]
    mix = binary(*EDMD_CASE)
    enskog = mixture_theory.temperature_ratios(mix, packing_fraction=phi)
    dilute = mixture_theory.temperature_ratios(mix)
    early, late = _window(cpp, r, EARLY), _window(cpp, r, LATE)
    return EdmdCase(
        phi, across_members(r[:, keep].mean(axis=1)), reference.ratio,
        float(enskog[0] / enskog[1]), float(dilute[0] / dilute[1]), reference.sonine,
        tuple(across_members(a2[:, :, k].mean(axis=1)) for k in range(2)),
        float(cpp[keep][0]), float(cpp[-1]), across_members(early), across_members(late),
        across_members(late - early), int(ds.attrs["n_particles"]),
    )  # fmt: skip


def one_species(size, seed: int = 4) -> dict:
    """A mixture of one species (mass 3, diameter 1/2 in its own units: the mixture's units
    make both 1) of viscoelastic δ = 0.1 against the monodisperse run of the law at the same
    seed: for each of u, a2, a3, the collisions, ⟨Δr²⟩ and the histogram, whether they are
    equal bit for bit, and the largest relative difference of u_species from u."""
    n, members = size
    law = models.Viscoelastic(0.1)
    one = Mixture([Species(3.0, 0.5, 1.0)], law)
    times = [0.0, 1.0, 10.0, 100.0, 1000.0]
    a = dsmc.simulate(n, law, times, seed=seed, ensemble=members, progress=False)
    b = dsmc.simulate(n, None, times, seed=seed, ensemble=members, mixture=one, progress=False)
    names = ("u", "a2", "a3", "collisions_per_particle", "msd", "histogram")
    equal = {k: bool(np.array_equal(a[k].values, b[k].values)) for k in names}
    rel = float(np.max(np.abs(b.u_species.values[:, 0] / a.u.values - 1.0)))
    return {"particles": n, "members": members, "times": times, "equal": equal,
            "u_species_over_u": rel}  # fmt: skip


@dataclass
class MixtureValidation:
    """All the runs of :func:`validation`."""

    scale: str
    sizes: dict
    constant: list[ConstantCase]
    viscoelastic: ViscoBinary
    edmd: list[EdmdCase]
    one: dict
    wall_seconds: float = 0.0
    provenance: dict = field(default_factory=io.provenance)

    def to_dict(self) -> dict:
        return jsonable({
            "scale": self.scale, "sizes": self.sizes,
            "constant": [c.to_dict() for c in self.constant],
            "viscoelastic": self.viscoelastic.to_dict(),
            "edmd": [e.to_dict() for e in self.edmd],
            "one_species": self.one,
            "wall_seconds": self.wall_seconds, "provenance": self.provenance,
        })  # fmt: skip


def validation(scale: str = "small", threads=None) -> MixtureValidation:
    """Every run of the module at ``scale`` (:data:`SIZES`)."""
    checks.choice("scale", scale, tuple(SIZES))
    size = SIZES[scale]
    start = time.monotonic()
    cases = [constant_case(m, s, a, size["constant"], seed=10 + k, threads=threads)
             for k, (m, s, a) in enumerate(CASES)]  # fmt: skip
    visco = viscoelastic_binary(size["viscoelastic"], threads=threads)
    reference = cases[CASES.index(EDMD_CASE)]
    md = [edmd_of(edmd_run(size["edmd"], phi, seed=30 + k), reference)
          for k, phi in enumerate(EDMD_PHIS)]  # fmt: skip
    one = one_species(size["one"])
    return MixtureValidation(scale, size, cases, visco, md, one, time.monotonic() - start)
