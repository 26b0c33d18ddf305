"""Event-driven molecular dynamics of viscoelastic hard spheres (the Rust engine
``granulargas-core::edmd``; its module documentation describes the algorithm).

DSMC and the kinetic theory assume molecular chaos; EDMD simulates the actual dynamics of N
spheres of diameter σ in a periodic cubic box at packing fraction φ, with its velocity
correlations and, eventually, its clusters.

Units, as in :mod:`granulargas.engines.dsmc` and :mod:`granulargas.theory.kinetics`: m = 1,
velocities in (T0/m)^{1/2}, time ``t`` in τ_c(0), the Enskog mean collision time of the
initial state with the Carnahan–Starling g2(σ) (τ_c(0)^{-1} = 4 √π g2(σ) σ² n T0^{1/2}), so
that the three lie on the same axes. ``msd`` is in D0 τ_c(0) (the unit of
:func:`granulargas.theory.diffusion.msd` and of DSMC); ``msd_sigma2`` in σ². Positions are in
σ.

* :class:`Simulation`: one run; ``advance``, ``observe``/``record``, observers, checkpoints,
  GSD snapshots.
* :func:`simulate`: runs on a time grid, ensembles, checkpoint/resume, an ``xarray.Dataset``.

A drive (``drive=``, :mod:`granulargas.forcing`: white noise, a Langevin bath) heats the gas
in kicks, events of all particles at once: at each kick time every particle is brought to
that time, gets the exact Ornstein–Uhlenbeck update of the drive over the kick's interval
(the kicks' mean removed in groups of about 1024 particles, so that the momentum stays zero,
and their variance restored, so that the heating is exactly ξ0² per τ_c(0)), and every event
is predicted afresh. The interval (``kick_interval``; by default chosen at each kick: a
quarter of the mean free time at the current temperature, shortened until the drive alone
changes u by at most 1/32 in it) is centred on its kick, so that the temperature's saw-tooth
is unbiased; the steady temperature and a2 converge as it shrinks
(``tests/test_drive_edmd.py``).

An initial state (``initial=``, :mod:`granulargas.engines.initial`: a Sonine shape, a
temperature u ≠ 1, a velocity array, the final state of another run) gives the velocities,
sampled with each member's own seed and given to the engine as they are; the positions are
the engine's own melted lattice, or those of an EDMD final state of the same box. The units
stay those of T0, so that u(0) is the state's temperature and t is in τ_c(0) of T0, as in
``kinetics.solve(u0=...)``. ``None`` and ``Maxwellian()`` are the engine's own equilibrated
state, bit for bit.

Observables at each time (interval quantities refer to the interval since the previous
time, NaN at the first): u, a2, a3, a4, ``collisions_per_particle`` 𝒩, ``mean_epsilon``, ``msd``;
``vacf`` ⟨v(t)·v(t_0)⟩/⟨v(t_0)²⟩ with t_0 the first time; ``collision_frequency`` per particle
in units of the Enskog value √u/τ_c(0), averaged exactly over the interval (1 for a
Maxwellian gas whose pair correlation at contact is Carnahan–Starling's);
``compressibility`` Z = PV/(N⟨T⟩) from the collisional virial; ``pressure`` n⟨T⟩Z in T0/σ³;
the clustering indicators ``density_variance`` (variance/mean of counts on a coarse grid of
≈ 4σ cells; ≈ S(0) in a homogeneous gas) and ``s_k_min`` (S(k) at k = 2π/L);
``tc_elastic_fraction``; the histogram of c = v/v0.

A mixture (``mixture=``, :class:`granulargas.mixture.Mixture`; its part in
:mod:`granulargas.engines.edmd_species`) has spheres of their own diameter and mass and a law
per pair, in its units (lengths in the largest diameter σ_max, masses in the mean mass,
τ_c(0) of the mixture's Enskog frequency with the BMCSL contact values); the result adds
``u_species``, ``a2_species``, ``histogram_species`` and ``pair_collisions_per_particle`` on
a ``species`` dimension, as DSMC's (:mod:`granulargas.engines.species`).
"""

from __future__ import annotations

import base64
import json
import logging
import math
import os
from dataclasses import dataclass

import numpy as np

from granulargas import _core, checks, forcing, models
from granulargas.engines import driver, edmd_species
from granulargas.engines import initial as initial_states
from granulargas.engines import species as mixtures
from granulargas.engines import structure as structure_
from granulargas.engines.driver import (
    DEFAULT_BINS,
    DEFAULT_C_MAX,
    LONG_NAMES,
    ensemble_dataset,
    length_unit,
    member_seed,
)
from granulargas.engines.initial import initial_velocities, recorded_initial
from granulargas.engines.snapshots import keep_frames, snapshot_bytes, snapshot_indices
from granulargas.mixture import Mixture
from granulargas.theory import kinetics, sonine
from granulargas.theory.dense import carnahan_starling_z, g2_carnahan_starling

#: What fixes an EDMD trajectory bit for bit (the attribute ``determined_by`` of every result;
#: tested in tests/test_trust.py). Observing is passive: advancing to an observation time
#: moves no particle and schedules no event, so the time grid does not change the run. The
#: cell size changes the order in which rounding happens, and with it the bits.
DETERMINED_BY = (
    "seed, n_particles, packing_fraction, the restitution law, the drive and its "
    "kick_interval, the initial state, tc, cell and equilibration; not the observation times "
    "(observing is passive, and the kicks fall at times of their own)"
)
#: Checkpoint payload tag of :func:`simulate`.
#: The public names (the time grid both engines take: :func:`granulargas.engines.dsmc.log_times`).
__all__ = [
    "DEFAULT_CELL",
    "DEFAULT_EQUILIBRATION",
    "DETERMINED_BY",
    "MAX_DRIVE_PER_KICK",
    "Observation",
    "Simulation",
    "check_kick_interval",
    "simulate",
    "snapshot_bytes",
    "snapshot_indices",
]

log = logging.getLogger("granulargas")

SIMULATE_FORMAT = "granulargas.edmd.simulate/1"
#: Defaults of the algorithmic parameters (results do not depend on them: the cell size only
#: changes the speed; the equilibration only the initial configuration's history).
DEFAULT_CELL = 1.0
DEFAULT_EQUILIBRATION = 20.0
#: The largest change of u, relative, that the drive alone may make in one kick of a fixed
#: ``kick_interval`` (:func:`check_kick_interval`); the interval chosen at each kick keeps it
#: at 1/32 or less.
MAX_DRIVE_PER_KICK = 0.5

#: The engine's sums kept from the previous record (the interval quantities need them).
_LAST_KEYS = (
    "t", "u", "collisions", "energy_time", "sqrt_u_time", "virial", "epsilon_sum", "tc_elastic",
)  # fmt: skip

#: The reduced units of the observables (:data:`granulargas.engines.driver.UNITS`).
_UNITS = {
    **driver.UNITS,
    "msd_sigma2": "sigma^2",
    "vacf": "1",
    "collision_frequency": "Enskog value sqrt(u)/tau_c(0), Carnahan-Starling g2",
    "compressibility": "1",
    "pressure": "T0/sigma^3",
    "density_variance": "1",
    "s_k_min": "1",
    "tc_elastic_fraction": "1",
}


_LONG_NAMES = {
    **LONG_NAMES,
    "msd_sigma2": "mean-square displacement <dr^2> in sigma^2",
    "vacf": "velocity autocorrelation <v(t).v(t0)>/<v(t0)^2>, t0 the first time",
    "collision_frequency": "collisions per particle and time over the interval, in Enskog units",
    "compressibility": "compressibility factor Z = PV/(N<T>) from the collisional virial",
    "pressure": "pressure n<T>Z over the interval",
    "density_variance": "variance/mean of the particle counts on a coarse grid of ~4 sigma",
    "s_k_min": "static structure factor S(k) at k = 2 pi/L",
    "tc_elastic_fraction": "fraction of the collisions made elastic by the TC model",
}


@dataclass(kw_only=True)
class Observation(driver.Observation):
    """The observables of one instant (see the module docstring for units): the shared ones
    and EDMD's own."""

    msd_sigma2: float
    vacf: float
    collision_frequency: float
    compressibility: float
    pressure: float
    density_variance: float
    s_k_min: float
    tc_elastic_fraction: float
    events: int
    #: the collective fields (:mod:`granulargas.engines.structure`), if observed
    structure: dict | None = None
    #: a mixture's per-species fields (:func:`granulargas.engines.species.observed`)
    u_species: tuple | None = None
    a2_species: tuple | None = None
    histogram_species: np.ndarray | None = None
    pair_collisions_per_particle: tuple | None = None

    def to_json(self) -> dict:
        return mixtures.to_json(super().to_json())

    @classmethod
    def from_json(cls, d):
        return super().from_json(mixtures.from_json(d))


def _rows(name, a, n):
    if a is None:
        return None
    a = np.ascontiguousarray(checks.array(name, a, min_value=None), dtype=np.float64)
    if a.shape != (n, 3):
        raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
    return a


class Simulation(driver.EngineRun):
    """One EDMD run.

    Parameters
    ----------
    n_particles : int >= 2
        At least 162 φ/π, so that the box edge is 3 σ or more.
    packing_fraction : float in (0, 0.5)
        φ = N π σ³/(6 L³).
    restitution : granulargas.models.RestitutionLaw
        Any restitution law; the engine evaluates ``restitution.core()`` (the built-in
        constant and viscoelastic laws natively, every other law through the core's table
        law).
    seed : int in [0, 2^64)
        Determines the initial state and so the whole run.
    tc : float >= 0, τ_c(0)
        The TC model (Luding & McNamara): a collision within ``tc`` of either partner's
        previous collision is elastic; 0 switches it off. Prevents inelastic collapse for
        a law with ε < 1 at vanishing impact speed (constant ε; a table that holds a low-end
        value below 1); viscoelastic spheres and laws elastic below a speed (a power law,
        Thornton's) need none (ε → 1 as the impact velocity → 0).
    cell : float >= 1, σ
        Target cell edge (speed only).
    equilibration : float >= 0
        Elastic collisions per particle that melt the initial lattice.
    positions, velocities : arrays (n_particles, 3) or None
        An initial state instead (σ and (T0/m)^{1/2}); velocities are shifted to zero
        momentum and scaled to T0 unless ``normalise=False``. See :meth:`from_gsd`. Not with
        ``initial``.
    initial : granulargas.engines.initial.InitialState or None
        The initial state (None, ``Maxwellian()``: the engine's own equilibrated state at T0,
        bit for bit). Any other gives the velocities, ``initial.velocities(n_particles,
        seed)``, taken as they are (zero momentum, temperature ``initial.temperature`` in
        T0): u(0) = that temperature, and the time stays in τ_c(0) of T0, as in
        ``kinetics.solve(u0=initial.temperature)``. The positions are the engine's own (the
        lattice melted by ``equilibration`` elastic collisions per particle, as without
        ``initial``), except for a state that carries positions of a box of the same
        n_particles and box length (:meth:`FinalState.of
        <granulargas.engines.initial.FinalState.of>` an EDMD run of the same N and φ): its
        own, with no equilibration. A state of another box, or one without positions (from
        DSMC), gives only its velocities.
    bins, c_max : histogram of c on [0, c_max) in ``bins`` bins.
    structure : bool, :class:`granulargas.engines.structure.Structure`, dict or None
        Observe the collective fields (S(k), flow energies, coarse grids, clusters) at every
        record; True: the defaults. Passive, like every observation.
    drive : granulargas.forcing.Drive or None
        The forcing (None: free cooling), in kicks of every particle (see the module
        docstring); the engine takes its friction γ and noise ξ0² only.
    kick_interval : float > 0 or None, τ_c(0)
        The interval of the drive's kicks; None: chosen at each kick from the temperature
        (see the module docstring). Only with a drive; one over which the drive alone would
        change u by more than :data:`MAX_DRIVE_PER_KICK` (at the initial or the theory's
        steady temperature) is refused, naming the longest allowed (:func:`check_kick_interval`).
    mixture : granulargas.mixture.Mixture or None
        The species and their pair laws (module docstring, :mod:`.edmd_species`);
        ``restitution`` must then be None, and no drive, ``initial``, ``positions`` or
        ``velocities`` be given.

    ``observers`` (callables ``f(simulation, observation)``) are called at every
    :meth:`record`.
    """

    ENGINE_NAME = "EDMD"
    RECORD_FORMAT = "granulargas.edmd.Simulation/1"
    Observation = Observation

    def __init__(
        self,
        n_particles,
        packing_fraction,
        restitution,
        seed=0,
        *,
        tc=0.0,
        cell=DEFAULT_CELL,
        equilibration=DEFAULT_EQUILIBRATION,
        positions=None,
        velocities=None,
        normalise=True,
        bins=DEFAULT_BINS,
        c_max=DEFAULT_C_MAX,
        structure=None,
        drive=None,
        kick_interval=None,
        initial=None,
        mixture=None,
        _engine=None,
    ):
        self.drive = forcing.as_drive(drive)
        self.initial = initial_states.as_initial(initial)
        self.mixture = mixture
        if mixture is not None:
            self.mixture = edmd_species.check_run(
                mixture, restitution, self.drive, self.initial, positions, velocities
            )
        self._start_observing(bins, c_max)
        self.structure = structure_.Structure.of(structure)
        self._last = None  # raw sums at the previous record
        self._v_ref = None  # velocities at the first record, for the VACF
        if _engine is not None:
            # a loaded engine: the law is the one its checkpoint's records name
            self._engine = _engine
            self.restitution = None
            if mixture is None:
                self.restitution = models.check_law("restitution", restitution)
            self._cache_config()
            if (self._cfg["friction"], self._cfg["noise"]) != (
                self.drive.friction,
                self.drive.noise,
            ):
                raise ValueError("the engine's drive is not the one its records name")
            return
        n = checks.integer("n_particles", n_particles, low=2, high=2**31 - 1)
        phi = checks.scalar(
            "packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True,
            high_open=True,
        )  # fmt: skip
        # the box edge L = (N π v/(6 φ))^{1/3} >= 3 (σ_max), v = Σ x_i σ_i³/σ_max³ (1: one species)
        v = 1.0 if self.mixture is None else edmd_species.volume_fraction_factor(self.mixture)
        min_n = math.ceil(162.0 * phi / (math.pi * v))
        if n < min_n:
            rule = "162 φ/π" if self.mixture is None else f"162 φ/(π Σ x_i σ_i³) with Σ = {v:.4g}"
            raise ValueError(
                f"n_particles = {n} is out of range; allowed: >= {rule} = {min_n} at "
                f"packing_fraction = {phi} (a box edge of at least 3 σ"
                f"{'' if self.mixture is None else '_max'})"
            )
        seed = checks.integer("seed", seed, low=0, high=2**64 - 1)
        tc = checks.scalar("tc", tc, low=0.0)
        cell = checks.scalar("cell", cell, low=1.0, high=1e6)
        equilibration = checks.scalar("equilibration", equilibration, low=0.0, high=1e6)
        kick = _kick_interval(kick_interval, self.drive)
        peak = _core.Edmd.peak_bytes_per_particle(n, phi, tc, cell)
        checks.memory("n_particles", n, peak, "EDMD")
        if self.mixture is not None:
            self.restitution = None
            self._engine = edmd_species.engine(self.mixture, n, phi, seed, tc, cell, equilibration)
            return self._cache_config()
        self.restitution = models.check_law("restitution", restitution)
        law = self.restitution.core()
        pos = _rows("positions", positions, n)
        vel = _rows("velocities", velocities, n)
        u0 = self.initial.temperature
        if vel is not None and not normalise:
            u0 = float(np.mean(np.square(vel)))  # T/T0 = <v_x^2> (m = 1)
        check_kick_interval(kick, self.drive, self.restitution, u0)
        if (pos is None) != (vel is None):
            raise ValueError("positions and velocities must be given together")
        args = (n, phi, law, seed, tc, cell, equilibration)
        core = {"friction": self.drive.friction, "noise": self.drive.noise, "kick_interval": kick}
        if not self.initial.is_native:
            if pos is not None:
                raise ValueError(
                    "initial and positions/velocities: give one (initial=Velocities(array), "
                    "or initial=FinalState(velocities, positions, box_length))"
                )
            vel, normalise = initial_velocities(self.initial, n, seed), False
            pos = _own_positions(self.initial, n, phi)
            if pos is None:  # the engine's own melted lattice
                pos = _core.Edmd(*args, **core).positions()
        self._engine = _core.Edmd(
            *args, positions=pos, velocities=vel, normalise=bool(normalise), **core
        )
        self._cache_config()

    def _cache_config(self):
        cfg = self._engine.config()
        self._cfg = cfg
        self.n_particles, self.seed = cfg["n"], cfg["seed"]
        self.packing_fraction = cfg["packing_fraction"]

    @classmethod
    def from_gsd(cls, path, restitution, *, frame=-1, normalise=True, **options):
        """A simulation starting from frame ``frame`` of a GSD file (HOOMD schema: a cubic
        box, positions in [−L/2, L/2), velocities; diameters, if stored, must all be 1). The
        packing fraction follows from the box."""
        import gsd.hoomd

        with gsd.hoomd.open(os.fspath(path), "r") as f:
            snap = f[frame]
        box = np.asarray(snap.configuration.box, dtype=float)
        if not (box[0] == box[1] == box[2] and np.all(box[3:] == 0)):
            raise ValueError(f"{path}: the box must be cubic and not tilted, got {box}")
        n = int(snap.particles.N)
        d = snap.particles.diameter
        if d is not None and len(d) and not np.allclose(d, 1.0, rtol=0, atol=1e-6):
            raise ValueError(f"{path}: every diameter must be 1 (σ), got {np.unique(d)[:5]}")
        if snap.particles.velocity is None:
            raise ValueError(f"{path}: frame {frame} has no velocities")
        # the full-precision copies granulargas logs (float32 positions of a dense gas can
        # overlap by ~1e-7 σ after rounding); the HOOMD fields otherwise
        log = getattr(snap, "log", {}) or {}
        phi = n * math.pi / (6.0 * box[0] ** 3)
        names = ("position", "velocity", "packing_fraction")
        if all(f"granulargas/{k}" in log for k in names):
            pos = np.asarray(log["granulargas/position"], dtype=float).reshape(n, 3)
            vel = np.asarray(log["granulargas/velocity"], dtype=float).reshape(n, 3)
            phi = float(np.ravel(log["granulargas/packing_fraction"])[0])
        else:
            pos = np.asarray(snap.particles.position, dtype=float) + 0.5 * box[0]
            vel = np.asarray(snap.particles.velocity, dtype=float)
        return cls(
            n, phi, restitution, positions=pos, velocities=vel, normalise=normalise, **options
        )

    # -- state --------------------------------------------------------------------------
    @property
    def box_length(self) -> float:
        """Box edge L, σ."""
        return self._cfg["box_length"]

    def parameters(self) -> dict:
        """The run's parameters (for attributes and checkpoints)."""
        c = self._cfg
        return {
            "n_particles": c["n"],
            "packing_fraction": c["packing_fraction"],
            "seed": c["seed"],
            "tc": c["tc"],
            "cell": c["cell"],
            "equilibration": c["equilibration"],
            **mixtures.law_params(self.restitution, self.mixture),
            "drive": self.drive.to_dict(),
            "kick_interval": c["kick_interval"],
            "initial": self.initial.key(),
            "bins": self.bins,
            "c_max": self.c_max,
            "structure": None if self.structure is None else self.structure.to_dict(),
        }

    @property
    def kicks(self) -> int:
        """The drive's kicks since t = 0."""
        return self._engine.kicks

    @property
    def next_kick(self) -> float:
        """The time of the drive's next kick, τ_c(0) (+inf without a drive)."""
        return self._engine.next_kick

    def kick_interval_at(self, u) -> float:
        """The interval of a kick chosen at the temperature ``u`` (τ_c(0))."""
        return self._engine.kick_interval_at(checks.scalar("u", u, low=0.0, low_open=True))

    def positions(self) -> np.ndarray:
        """Positions now, σ, in the box [0, L)³: float64 array (n_particles, 3)."""
        return self._engine.positions()

    def images(self) -> np.ndarray:
        """Periodic images crossed since t = 0: int32 array (n_particles, 3)."""
        return self._engine.images()

    def unwrapped_positions(self) -> np.ndarray:
        """Positions + images · L, σ: float64 array (n_particles, 3)."""
        return self.positions() + self.images() * self.box_length

    def min_distance(self) -> float:
        """The smallest centre distance of any pair now, σ (>= 1 up to rounding); for a
        mixture the smallest distance over the pair's contact distance σ_ij."""
        return self._engine.min_distance()

    # -- dynamics -----------------------------------------------------------------------
    def advance(self, t, *, max_seconds=math.inf) -> bool:
        """Advance to time ``t`` (τ_c(0), >= the current time); return early (False) after
        ``max_seconds`` (>= 0; 0: one slice of at most 0.2 s) of wall time. Ctrl-C interrupts
        between events, leaving a consistent state."""
        return self._advance(t, max_seconds)

    def _observe(self):
        o = self._engine.observe(self.bins, self.c_max)
        c = o["c_moments"]
        a = sonine.coefficients_from_moments(np.array(c[:3]))
        # a4 from ⟨c⁸⟩ apart, so that a2 and a3 keep the bits of the 3 × 3 solve
        a4 = float(sonine.coefficients_from_moments(np.array(c[:4]))[3])
        n = self.n_particles
        omega0 = self._cfg["omega0"]
        v = self._engine.velocities()
        v_ref = self._v_ref if self._v_ref is not None else v
        vacf = float(np.einsum("ij,ij->", v, v_ref) / np.einsum("ij,ij->", v_ref, v_ref))
        nan = math.nan
        freq = z = p = me = tcf = nan
        last = self._last
        if last is not None and o["t"] > last["t"]:
            dt = o["t"] - last["t"]
            dc = o["collisions"] - last["collisions"]
            # the Enskog frequency is √u/τ_c(0): its integral over the interval is Δ∫√u dt
            freq = 2.0 * dc / (n * (o["sqrt_u_time"] - last["sqrt_u_time"]))
            de_t = o["energy_time"] - last["energy_time"]
            if de_t > 0:
                z = 1.0 + (o["virial"] - last["virial"]) / (2.0 * de_t)
                # n ⟨T⟩ Z with ⟨T⟩ = (2/3) ∫E dt / (N Δt), Δt in natural units
                t_mean = (2.0 / 3.0) * de_t / (n * dt / omega0)
                p = self._cfg["density"] * t_mean * z
            if dc > 0:
                me = (o["epsilon_sum"] - last["epsilon_sum"]) / dc
                tcf = (o["tc_elastic"] - last["tc_elastic"]) / dc
        # D0 τ_c(0) = 1.5 (T0/m) τ_c(0)² = 1.5 σ²/ω0²
        msd = o["msd"] * omega0**2 / 1.5
        fields = None
        if self.structure is not None:
            fields = structure_.observe(
                self._engine, self.structure, self.positions(), self.box_length, n
            )
        return (
            Observation(
                t=o["t"],
                u=o["u"],
                a2=float(a[1]),
                a3=float(a[2]),
                a4=a4,
                collisions_per_particle=2.0 * o["collisions"] / n,
                mean_epsilon=me,
                msd=msd,
                msd_sigma2=o["msd"],
                vacf=vacf,
                collision_frequency=freq,
                compressibility=z,
                pressure=p,
                density_variance=o["density_variance"],
                s_k_min=o["s_k_min"],
                tc_elastic_fraction=tcf,
                momentum=tuple(o["momentum"]),
                energy=o["energy"],
                energy_lost=o["energy_lost"],
                events=int(o["events"]),
                histogram=np.asarray(o["histogram"], dtype=np.int64),
                histogram_overflow=int(o["overflow"]),
                structure=fields,
                **edmd_species.observed(self._engine, self.bins, self.c_max, n),
            ),
            o,
            v,
        )

    def _remember(self, o, v) -> None:
        self._last = {k: o[k] for k in _LAST_KEYS}
        if self._v_ref is None:
            self._v_ref = v

    # -- snapshots ----------------------------------------------------------------------
    def write_snapshot(self, path, *, mode="a") -> None:
        """Append the configuration now as a frame of the GSD file ``path`` (HOOMD schema,
        readable by OVITO and freud: box, positions in [−L/2, L/2), velocities, images,
        diameters; the time in τ_c(0) is logged as ``log/granulargas/t``, and float64 copies of
        positions in [0, L) and velocities as ``log/granulargas/position`` and ``…/velocity``,
        with the exact packing fraction, from which :meth:`from_gsd` restarts exactly).
        ``mode='w'`` starts a new file."""
        import gsd.hoomd

        mode = checks.choice("mode", mode, ("a", "w"))
        if mode == "a" and not os.path.exists(path):
            mode = "w"
        L = self.box_length
        frame = gsd.hoomd.Frame()
        frame.configuration.step = int(self._engine.events)
        frame.configuration.box = [L, L, L, 0.0, 0.0, 0.0]
        frame.particles.N = self.n_particles
        frame.particles.types = ["A"]
        frame.particles.position = (self.positions() - 0.5 * L).astype(np.float32)
        frame.particles.velocity = self.velocities().astype(np.float32)
        frame.particles.image = self.images()
        frame.particles.diameter = np.ones(self.n_particles, dtype=np.float32)
        if self.mixture is not None:  # types, typeid, diameters (σ_max) and masses (m̄)
            edmd_species.snapshot_particles(frame, self.mixture, self._engine.species())
        frame.log["granulargas/t"] = np.array([self.t])
        # float64 copies, from which from_gsd restarts exactly
        frame.log["granulargas/position"] = self.positions()
        frame.log["granulargas/velocity"] = self.velocities()
        frame.log["granulargas/packing_fraction"] = np.array([self.packing_fraction])
        with gsd.hoomd.open(os.fspath(path), mode) as f:
            f.append(frame)

    # -- checkpoints --------------------------------------------------------------------
    def _state_json(self) -> dict:
        v_ref = None
        if self._v_ref is not None:
            v_ref = base64.b64encode(np.ascontiguousarray(self._v_ref).tobytes()).decode()
        spec = None if self.structure is None else self.structure.to_dict()
        # the drive only where there is one: a free run's records are those of a granulargas
        # without drives
        own = {} if self.drive.is_free else {"drive": self.drive.to_dict()}
        if not self.initial.is_native:  # likewise the initial state
            own["initial"] = self.initial.key()
        if self.mixture is not None:
            own["mixture"] = self.mixture.to_dict()
        return {"last": self._last, "v_ref": v_ref, "structure": spec, **own}

    def _restore_state(self, d) -> None:
        last = d["last"]
        if last is not None:
            if not isinstance(last, dict) or set(last) != set(_LAST_KEYS):
                raise ValueError("malformed last observation")
            last = {k: float(last[k]) for k in _LAST_KEYS}
        self._last = last
        self.structure = structure_.Structure.of(d.get("structure"))
        if d["v_ref"] is not None:
            raw = base64.b64decode(d["v_ref"])
            self._v_ref = np.frombuffer(raw, dtype=np.float64).reshape(-1, 3).copy()
            if self._v_ref.shape != (self.n_particles, 3):
                raise ValueError("reference velocities of the wrong shape")

    @classmethod
    def load_checkpoint(cls, path, *, with_payload=False):
        """A simulation from a checkpoint written by
        :meth:`~granulargas.engines.driver.EngineRun.save_checkpoint`; a foreign,
        truncated or corrupted file raises ``ValueError`` and nothing is loaded."""
        engine, extra = _core.Edmd.load(os.fspath(path))

        def make(d):
            mix = Mixture.from_dict(d["mixture"]) if d.get("mixture") else None
            law = None if mix is not None else models.from_dict(d["law"])
            drive = forcing.from_dict(d.get("drive", {"drive": "free"}))
            return cls(
                None, None, law, _engine=engine, bins=d["bins"], c_max=d["c_max"], drive=drive,
                initial=recorded_initial(d.get("initial")), mixture=mix,
            )  # fmt: skip

        return cls._from_extra(path, extra, make, with_payload)

    @staticmethod
    def _dataset(members, params, bins, c_max):
        return _records_dataset(members, params, bins, c_max)


def _records_dataset(members, params, bins, c_max, extra_attrs=None):
    ds = ensemble_dataset(members, _UNITS, _LONG_NAMES, params["n_particles"], bins, c_max)
    phi = params["packing_fraction"]
    attrs = driver.result_attrs(
        "granulargas: event-driven molecular dynamics of viscoelastic hard spheres",
        "granulargas EDMD",
        params,
        len(members),
        DETERMINED_BY,
        packing_fraction=phi,
        tc=params["tc"],
        cell=params["cell"],
        equilibration=params["equilibration"],
        g2=g2_carnahan_starling(phi),
        z_carnahan_starling=carnahan_starling_z(phi),
        length_unit_sigma=length_unit(phi),
    )
    attrs["initial"] = json.dumps(params.get("initial", initial_states.Maxwellian().key()))
    attrs.update(extra_attrs or {})
    ds.attrs.update(attrs)
    ds = edmd_species.dataset(ds, members, params)
    spec = structure_.Structure.of(params.get("structure"))
    if spec is not None and members[0] and members[0][0].structure is not None:
        import xarray as xr

        data, coords = structure_.dataset_variables(
            [[r.structure for r in m] for m in members], spec, length_of(params),
            params["n_particles"],
        )  # fmt: skip
        ds = ds.assign_coords(xr.Dataset(coords=coords).coords).assign(data)
        ds.attrs["structure"] = json.dumps(spec.to_dict())
    return ds


def _own_positions(state, n: int, packing_fraction: float):
    """The positions (σ, float64 (n, 3)) of an initial state that carries those of a box of
    ``n`` particles at ``packing_fraction`` (an EDMD final state of the same N and box
    length), or None: the engine places the particles."""
    pos, box = state.positions, state.box_length
    if pos is None or pos.shape != (n, 3):
        return None
    own = length_of({"n_particles": n, "packing_fraction": packing_fraction})
    return np.ascontiguousarray(pos) if math.isclose(box, own, rel_tol=1e-12) else None


def length_of(params) -> float:
    """Box edge L (σ) of a run's parameters: (π N/(6 φ))^{1/3}."""
    return (math.pi * params["n_particles"] / (6.0 * params["packing_fraction"])) ** (1.0 / 3.0)


def _kick_interval(kick_interval, drive) -> float:
    """``kick_interval`` for the core: None → 0 (chosen from the temperature), else a float in
    (0, 1e6] τ_c(0), and only with a drive."""
    if kick_interval is None:
        return 0.0
    if drive.is_free:
        raise ValueError("kick_interval needs a drive (a free gas has no kicks)")
    return checks.scalar("kick_interval", kick_interval, low=0.0, high=1e6, low_open=True)


def check_kick_interval(kick_interval: float, drive, law, u0: float = 1.0) -> None:
    """Refuse a fixed ``kick_interval`` (τ_c(0); 0, the interval chosen at each kick, passes)
    too long for ``drive``: one over which the drive alone would change u by more than
    :data:`MAX_DRIVE_PER_KICK` at the initial temperature ``u0`` or at the steady temperature
    of the kinetic theory (order 2, where ``law`` under ``drive`` has one). The drive's gross
    relative rate is ξ0²/u + 2γ; the splitting of kicks and collisions is accurate to
    O((rate × interval)²) (``tests/test_drive_edmd.py``), so an interval near the bound is a
    different dynamics, not a coarse one."""
    if kick_interval == 0.0 or drive.is_free:
        return
    temperatures = [u0]
    try:
        temperatures.append(kinetics.steady_state(law, drive, order=2).u)
    except ValueError:  # no steady state (a gas that does not cool heats without bound)
        pass
    rate = max(drive.noise / u + 2.0 * drive.friction for u in temperatures)
    if rate * kick_interval > MAX_DRIVE_PER_KICK:
        raise ValueError(
            f"kick_interval = {kick_interval:g} is out of range for {drive.label()}: the drive "
            f"alone would change u by {rate * kick_interval:.3g} of itself per kick; allowed: "
            f"(0, {MAX_DRIVE_PER_KICK / rate:.3g}] τ_c(0) (a change of at most "
            f"{MAX_DRIVE_PER_KICK:g}), or None (chosen at each kick)"
        )


def simulate(
    n_particles,
    packing_fraction,
    restitution,
    times,
    seed=0,
    ensemble=1,
    *,
    checkpoint=None,
    resume=False,
    checkpoint_every=60.0,
    snapshots=None,
    snapshot_every=1,
    progress=None,
    observers=(),
    drive=None,
    initial=None,
    mixture=None,
    **options,
):
    """Run EDMD on the time grid ``times`` and return an ``xarray.Dataset``.

    Parameters
    ----------
    n_particles : int
    packing_fraction : float in (0, 0.5)
    restitution : granulargas.models.RestitutionLaw
        Any restitution law (see :class:`Simulation`).
    times : 1-D array, τ_c(0)
        Observation times, >= 0 and strictly increasing (see
        :func:`granulargas.engines.driver.log_times`).
    seed : int
        Member m of the ensemble uses a seed derived from (seed, m); member 0 uses ``seed``.
    ensemble : int >= 1
        Independent runs; variables are ensemble means with ``<name>_stderr`` and
        ``<name>_member``; histograms are summed.
    checkpoint : path or None
        Write the state there every ``checkpoint_every`` seconds, after each member, and on
        Ctrl-C. With ``resume=True`` an existing checkpoint of the same run is continued; the
        result is bit-identical to an uninterrupted run.
    snapshots : path or None
        A GSD file receiving a frame at times of ``times`` (member 0 only); a frame of N
        particles takes up to :func:`snapshot_bytes` (88 N bytes: 8.8 MB at N = 10⁵), and
        the size of the file is logged when the run starts.
    snapshot_every : int >= 1
        A frame at every ``snapshot_every``-th time of ``times`` (the first, t = times[0],
        included) and at the last time: the frames fall on the output times, so a user picks
        them with the grid (``log_times``: log-spaced) and thins them with this.
    structure : see :class:`Simulation` (passed in ``options``): the collective fields as
        variables on (``t``, ``shell``), (``t``, ``grid``) and (``t``, ``cluster_size``).
    progress : bool or None
        A progress bar in collisions per particle (None: only on a terminal).
    observers : callables ``f(simulation, observation)`` called at each time.
    drive : granulargas.forcing.Drive or None
        The forcing (None: free cooling); its dict is the attribute ``drive`` (JSON) and part
        of the checkpoint and of the run's identity.
    initial : granulargas.engines.initial.InitialState or None
        The initial state (None: the engine's equilibrated Maxwellian at T0; see
        :class:`Simulation` for the positions). Member m samples it with its own seed,
        ``initial.velocities(n_particles, member_seed(seed, m))``, so the seed alone
        determines the run; a velocity array
        (:class:`~granulargas.engines.initial.Velocities`) starts every member from the same
        velocities. Its :meth:`~granulargas.engines.initial.InitialState.key` is the attribute
        ``initial`` (JSON) and, where it is not the native Maxwellian, part of the run's
        identity. u(0) is its temperature, in T0; t stays in τ_c(0) of T0.
    mixture : granulargas.mixture.Mixture or None
        A mixture (:class:`Simulation`); ``restitution`` must then be None. Its dict is the
        attribute ``mixture`` (JSON) and part of the run's identity; the result adds the
        per-species variables (:mod:`granulargas.engines.species`).
    **options : passed to :class:`Simulation` (tc, cell, equilibration, kick_interval, bins,
        c_max; not ``positions``, ``velocities``).

    Returns
    -------
    xarray.Dataset with ``u``, ``a2``, ``a3``, ``msd``, ``collisions_per_particle``,
    ``pressure``, ``compressibility``, ``collision_frequency``, ``vacf``, the clustering
    indicators, ... on ``t``, ``histogram`` and ``f_tilde`` on (``t``, ``c``); attributes hold
    the parameters, seeds, version, git revision and wall time.
    """
    own, law = {}, restitution
    if mixture is not None:
        as_initial = initial_states.as_initial(initial)
        mixture = edmd_species.check_run(
            mixture, restitution, forcing.as_drive(drive), as_initial, None, None
        )
        for pair_law in list(mixture.laws.values())[1:]:  # every pair's horizon
            driver.check_horizon(pair_law, checks.array("times", times, ndim=1)[-1])
        restitution, own = mixture.law(0, 0), {"mixture": mixture.to_dict()}
    req = driver.check_run(
        restitution, times, seed, ensemble, checkpoint=checkpoint, resume=resume,
        checkpoint_every=checkpoint_every, progress=progress, observers=observers,
        drive=drive, initial=initial,
    )  # fmt: skip
    kick = _kick_interval(options.get("kick_interval"), req.drive)
    for k in ("positions", "velocities"):
        if k in options:
            raise ValueError(
                f"simulate builds its initial states: pass initial= (Velocities, FinalState), "
                f"not {k}"
            )
    own_n = getattr(req.initial, "n_particles", None)
    if own_n is not None and own_n != n_particles:  # refused before any run
        raise ValueError(
            f"initial: velocities has {own_n} rows but the run has n_particles = {n_particles}"
        )
    every = checks.integer("snapshot_every", snapshot_every, low=1, high=2**31 - 1)
    frames = snapshot_indices(len(req.times), every)
    if snapshots is not None:
        snapshots = checks.output_path("snapshots", snapshots)
        n = checks.integer("n_particles", n_particles, low=2, high=2**32 - 1)
        size = frames.size * snapshot_bytes(n)
        log.info(
            "snapshots %s: %d frames of %d particles, up to %.3g MB", snapshots, frames.size,
            n, size / 1e6,
        )  # fmt: skip
    spec = structure_.Structure.of(options.get("structure"))
    options = {k: v for k, v in options.items() if k != "structure"}
    # the key of a run without structure stays what it was before the option existed
    key_options = dict(options) if spec is None else {**options, "structure": spec.to_dict()}
    if snapshots is not None and every != 1:
        key_options["snapshot_every"] = every  # a resume continues the same frames
    if spec is not None:
        options["structure"] = spec

    def new(member):
        return Simulation(
            n_particles, packing_fraction, law, member_seed(req.seed, member),
            drive=req.drive, initial=req.initial, mixture=mixture, **options,
        )  # fmt: skip

    def setup(sim, member):
        if snapshots is not None and member == 0:
            # a resumed member 0 continues the trajectory file from its checkpoint: frames
            # written after the checkpoint (a kill between the two) are dropped, not repeated
            keep_frames(snapshots, int(np.count_nonzero(frames < len(sim.records))))
            chosen = set(frames.tolist())

            def snap(s, _obs):
                if len(s.records) - 1 in chosen:
                    s.write_snapshot(snapshots, mode="w" if len(s.records) == 1 else "a")

            sim.observers.append(snap)

    done, wall = driver.run_members(
        Simulation,
        req,
        new=new,
        load=lambda p: Simulation.load_checkpoint(p, with_payload=True),
        run_key=req.key(
            SIMULATE_FORMAT,
            key_options,
            n_particles=int(n_particles),
            packing_fraction=float(packing_fraction),
            **own,
        ),
        setup=setup,
    )
    params = {
        "n_particles": int(n_particles),
        "packing_fraction": float(packing_fraction),
        "seed": req.seed,
        "tc": float(options.get("tc", 0.0)),
        "cell": float(options.get("cell", DEFAULT_CELL)),
        "equilibration": float(options.get("equilibration", DEFAULT_EQUILIBRATION)),
        **mixtures.law_params(law, mixture),
        "drive": req.drive.to_dict(),
        "kick_interval": kick,
        "initial": req.initial.key(),
        "bins": options.get("bins", DEFAULT_BINS),
        "c_max": options.get("c_max", DEFAULT_C_MAX),
        "structure": None if spec is None else spec.to_dict(),
    }
    attrs = {
        "member_seeds": json.dumps([member_seed(req.seed, m) for m in range(req.ensemble)]),
        "wall_seconds": wall,
    }
    if not req.drive.is_free:
        attrs["kick_interval"] = kick  # τ_c(0); 0: chosen at each kick from the temperature
    return _records_dataset(done, params, params["bins"], params["c_max"], attrs)
