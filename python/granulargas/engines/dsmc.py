"""Direct Simulation Monte Carlo of the homogeneous cooling state (the Rust engine
``granulargas-core::dsmc``; its module documentation derives the algorithm).

Units, as in :mod:`granulargas.theory.kinetics`: m = 1, velocities in (T0/m)^{1/2}, time ``t`` in
τ_c(0) (eq. ``tauc0``, τ_c(0)^{-1} = 4 √π g2(σ) σ² n T0^{1/2}), so that u(t), a2(t) and
𝒩(t) lie on top of the kinetic theory's curves. ``msd`` is in units of D0 τ_c(0) with
D0 = T0 τ_E(0) = (3/2) T0 τ_c(0)/m, the unit of :func:`granulargas.theory.diffusion.msd`. The
packing fraction φ enters only the conversion to σ: the length unit (T0/m)^{1/2} τ_c(0) equals
σ √π / (24 φ g2(σ)) with Carnahan–Starling g2(σ) = (2 − φ)/(2 (1 − φ)³) (eq. ``g2``).

* :class:`Simulation`: one run; ``advance``, ``observe``/``record``, observers, checkpoints.
* :func:`simulate`: runs on a time grid, ensembles, checkpoint/resume, an ``xarray.Dataset``.

A drive (``drive=``, :mod:`granulargas.forcing`: white noise, a Langevin bath) heats the gas
between the collisions: the engine splits each step of dt (Strang: collisions dt/2, the exact
Ornstein–Uhlenbeck update of the drive over dt, collisions dt/2), removes the kicks' mean in
every block (the momentum stays zero) and restores their variance (the heating is exactly
ξ0² per τ_c(0)). The step follows the actual temperature and is shortened, not refused, where
the drive is strong: the drive alone changes u by at most ``collisions_per_step``/16
(relative) in a step, and it acts in up to 4 kicks per step, each changing u by at most
``collisions_per_step``/64, with the block's collisions between them (no regrouping of the
blocks, so the finer kicks cost little). The splitting error of the steady temperature falls
as the square of the kick interval: at the default step it is below 0.05 % (ε = 0.7 under
white noise; 0.4 % with one kick per step), and it vanishes as ``collisions_per_step``
shrinks (``tests/test_drive_engines.py``).

An initial state (``initial=``, :mod:`granulargas.engines.initial`: a Sonine shape, a
temperature u ≠ 1, a velocity array, the final state of another run) is sampled with each
member's own seed and given to the engine as it is; the units stay those of T0, so that u(0)
is the state's temperature and t is in τ_c(0) of T0, as in ``kinetics.solve(u0=...)``.
``None`` and ``Maxwellian()`` are the engine's own Maxwellian, bit for bit.

Observables at each time: u = T/T0; a2, a3, a4 from ⟨c⁴⟩, ⟨c⁶⟩, ⟨c⁸⟩
(:func:`~granulargas.theory.sonine.coefficients_from_moments`); ``collisions_per_particle``
𝒩 = 2 C/N;
``mean_epsilon``, the mean ε of the collisions since the previous time; ``msd``; the
histogram of c = v/v0, v0 = (2T/m)^{1/2}.

A mixture (``mixture=``, :class:`granulargas.mixture.Mixture`; the species' part in
:mod:`granulargas.engines.species`) has species of their own mass and diameter and a law per
pair of species, in the mixture's units (masses in the mean mass m̄, velocities in
(T0/m̄)^{1/2}, τ_c(0) = 1/ν0 of the mixture): the species are assigned by the fractions
(n_i = round(x_i N), exactly N in all, spread evenly and deterministically), every species
starts Maxwellian at T0 with zero total momentum and T = T0 exactly, and the result adds
``u_species``, ``a2_species``, ``histogram_species`` on a ``species`` dimension and
``pair_collisions_per_particle`` on ``pair``. The whole-gas u, a2 and histogram are those of
the mixture's temperature (c² = m v²/(2T)). Free cooling only (a drive of a mixture is
refused), from the engine's Maxwellian only. A mixture of one species is the monodisperse run
bit for bit.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from granulargas import _core, checks, forcing, models
from granulargas.engines import driver
from granulargas.engines import initial as initial_states
from granulargas.engines import species as mixtures
from granulargas.engines.driver import (
    DEFAULT_BINS,
    DEFAULT_C_MAX,
    LONG_NAMES,
    UNITS,
    ensemble_dataset,
    length_unit,
    log_times,
    member_seed,
)
from granulargas.engines.initial import initial_velocities, recorded_initial
from granulargas.mixture import Mixture
from granulargas.theory import sonine
from granulargas.theory.dense import g2_carnahan_starling

#: What fixes a DSMC trajectory bit for bit (the attribute ``determined_by`` of every result;
#: tested in tests/test_trust.py). Each step ends on an observation time, so the time grid is
#: part of the run: another grid gives another trajectory of the same statistics.
DETERMINED_BY = (
    "seed, n_particles, the restitution law (or the mixture), the drive, the initial state, "
    "collisions_per_step, block_size and the observation times t (each step ends on one); "
    "not the number of threads"
)
#: The public names; :func:`log_times` (the time grid both engines take) is the driver's.
__all__ = [
    "DEFAULT_BLOCK_SIZE",
    "DEFAULT_COLLISIONS_PER_STEP",
    "DETERMINED_BY",
    "Observation",
    "Simulation",
    "default_collisions_per_step",
    "log_times",
    "simulate",
]

#: Checkpoint payload tag of :func:`simulate` (stored in the engine checkpoint's extra bytes).
SIMULATE_FORMAT = "granulargas.dsmc.simulate/1"
#: Defaults of the algorithmic parameters (results do not depend on them within statistics:
#: ``tests/test_dsmc_validation.py``); chosen for speed on a 2-core machine.
DEFAULT_COLLISIONS_PER_STEP = 4.0
DEFAULT_BLOCK_SIZE = 2048


def default_collisions_per_step(block_size: int) -> float:
    """The default step: 4 collisions per particle, or fewer where ``block_size`` is small
    (at most block_size/200, the engine's limit against finite-block correlations)."""
    return min(DEFAULT_COLLISIONS_PER_STEP, block_size / 200.0)


#: The BLAS controller of :func:`_blas_single_thread` and the number of modules loaded when
#: it was made.
_BLAS: dict = {"controller": None, "modules": -1}


def _blas_single_thread():
    """A context holding the BLAS libraries at one thread. threadpoolctl's
    ``threadpool_limits`` reads the process's loaded libraries at every call (2–3 ms, a fixed
    cost of every advance: half of the 6.6 ms an advance to a nearby output time took at
    N = 5000), so its controller is kept and made anew only when a module has been imported
    since (a new BLAS arrives only with one)."""
    import sys

    from threadpoolctl import ThreadpoolController

    if _BLAS["controller"] is None or _BLAS["modules"] != len(sys.modules):
        _BLAS["controller"] = ThreadpoolController()
        _BLAS["modules"] = len(sys.modules)
    return _BLAS["controller"].limit(limits=1, user_api="blas")


def _threads(threads):
    if threads is None:
        return 0
    return checks.integer("threads", threads, low=1, high=1024)


@dataclass(kw_only=True)
class Observation(driver.Observation):
    """The observables of one instant (see the module docstring for units): the shared ones,
    the acceptance of the collision candidates and, for a mixture, those of each species
    (:func:`granulargas.engines.species.observed`; None for one species)."""

    acceptance: float
    u_species: tuple | None = None
    a2_species: tuple | None = None
    histogram_species: np.ndarray | None = None
    pair_collisions_per_particle: tuple | None = None

    def to_json(self) -> dict:
        return mixtures.to_json(super().to_json())

    @classmethod
    def from_json(cls, d):
        return super().from_json(mixtures.from_json(d))


class Simulation(driver.EngineRun):
    """One DSMC run.

    Parameters
    ----------
    n_particles : int >= 2
    restitution : granulargas.models.RestitutionLaw
        Any restitution law; the engine evaluates ``restitution.core()`` (the built-in
        constant and viscoelastic laws natively, ``Viscoelastic(delta, method="exact")``
        through the fast table of the exact ε, every other law through the core's table law).
    seed : int in [0, 2^64)
        Determines the run completely, whatever ``threads``.
    collisions_per_step : float in (0, min(10, block_size/200)] or None
        Mean collisions per particle between two regroupings of the blocks (the algorithm has
        no time-step error in the velocities; see the engine's documentation). None: 4, or
        block_size/200 where that is smaller.
    block_size : int >= 64
        Target particles per block (default 2048).
    threads : int or None
        Worker threads (None: all cores). Does not change results.
    velocities : array (n_particles, 3) or None
        Initial velocities (T0/m)^{1/2}; None draws a Maxwellian. They are shifted to zero
        momentum and scaled to T = T0 unless ``normalise=False``. Not with ``initial``.
    initial : granulargas.engines.initial.InitialState or None
        The initial state (None, ``Maxwellian()``: the engine's own Maxwellian at T0, bit for
        bit). Any other is sampled by ``initial.velocities(n_particles, seed)`` and taken as
        it is (zero momentum, temperature ``initial.temperature`` in T0): u(0) = that
        temperature, and the time stays in τ_c(0) of T0, as in
        ``kinetics.solve(u0=initial.temperature)`` (module docstring of
        :mod:`granulargas.engines.initial`).
    bins, c_max : histogram of c on [0, c_max) in ``bins`` bins.
    drive : granulargas.forcing.Drive or None
        The forcing (None: free cooling); the engine takes its friction γ and noise ξ0² only.
        A strong drive shortens the step (see the module docstring); it is never refused for
        its strength. Not with a mixture.
    mixture : granulargas.mixture.Mixture or None
        The species and their pair laws (module docstring); ``restitution`` must then be
        None (the mixture holds the laws), and neither ``velocities``, ``initial`` nor
        ``drive`` be given.

    ``observers`` (callables ``f(simulation, observation)``) are called at every
    :meth:`record`.
    """

    ENGINE_NAME = "DSMC"
    RECORD_FORMAT = "granulargas.dsmc.Simulation/1"
    Observation = Observation

    def __init__(
        self,
        n_particles,
        restitution,
        seed=0,
        *,
        collisions_per_step=None,
        block_size=DEFAULT_BLOCK_SIZE,
        threads=None,
        bins=DEFAULT_BINS,
        c_max=DEFAULT_C_MAX,
        velocities=None,
        normalise=True,
        drive=None,
        initial=None,
        mixture=None,
        _engine=None,
    ):
        self._start_observing(bins, c_max)
        self.drive = forcing.as_drive(drive)
        self.initial = initial_states.as_initial(initial)
        self._last = (0, 0.0)  # (collisions, epsilon_sum) at the previous observation
        self.mixture = None
        if mixture is not None:
            self.mixture = _check_mixture_run(mixture, restitution, self.drive, self.initial,
                                              velocities)  # fmt: skip
        if _engine is not None:
            # a loaded engine: the law is the one its checkpoint's records name
            self._engine = _engine
            cfg = _engine.config()
            if self.mixture is None:
                self.restitution = models.check_law("restitution", restitution)
            else:
                self.restitution = None
            self.n_particles, self.seed = cfg["n"], cfg["seed"]
            if (cfg["friction"], cfg["noise"]) != (self.drive.friction, self.drive.noise):
                raise ValueError("the engine's drive is not the one its records name")
            return
        self.n_particles = checks.integer("n_particles", n_particles, low=2, high=2**32 - 1)
        checks.memory("n_particles", self.n_particles, _core.Dsmc.peak_bytes_per_particle(), "DSMC")
        self.seed = checks.integer("seed", seed, low=0, high=2**64 - 1)
        block = checks.integer("block_size", block_size, low=64, high=2**32 - 1)
        if collisions_per_step is None:
            collisions_per_step = default_collisions_per_step(block)
        cps = checks.scalar("collisions_per_step", collisions_per_step, low=0.0, high=10.0,
                             low_open=True)  # fmt: skip
        if self.mixture is not None:
            self.restitution = None
            mix = self.mixture
            self._engine = _core.Dsmc.mixture(
                mixtures.assign_species(mix, self.n_particles), mix.masses.tolist(),
                mix.diameters.tolist(), mix.fractions.tolist(), mixtures.core_laws(mix),
                self.seed, cps, block, threads=_threads(threads),
            )  # fmt: skip
            return
        self.restitution = models.check_law("restitution", restitution)
        law = self.restitution.core()
        vel = None
        if velocities is not None and not self.initial.is_native:
            raise ValueError("initial and velocities: give one (initial=Velocities(array))")
        if not self.initial.is_native:
            vel, normalise = initial_velocities(self.initial, self.n_particles, self.seed), False
        elif velocities is not None:
            vel = np.ascontiguousarray(checks.array("velocities", velocities, min_value=None))
            if vel.shape != (self.n_particles, 3):
                raise ValueError(
                    f"velocities must have shape ({self.n_particles}, 3), got {vel.shape}"
                )
        self._engine = _core.Dsmc(
            self.n_particles, law, self.seed, cps, block, threads=_threads(threads),
            velocities=vel, normalise=bool(normalise), friction=self.drive.friction,
            noise=self.drive.noise,
        )  # fmt: skip

    # -- state --------------------------------------------------------------------------
    def parameters(self) -> dict:
        """The run's parameters (for attributes and checkpoints)."""
        cfg = self._engine.config()
        return {
            "n_particles": cfg["n"],
            "seed": cfg["seed"],
            "collisions_per_step": cfg["collisions_per_step"],
            "block_size": cfg["block_size"],
            **mixtures.law_params(self.restitution, self.mixture),
            "drive": self.drive.to_dict(),
            "initial": self.initial.key(),
            "bins": self.bins,
            "c_max": self.c_max,
        }

    def displacements(self) -> np.ndarray:
        """Displacements since t = 0, (T0/m)^{1/2} τ_c(0): float64 array (n_particles, 3)."""
        return self._engine.displacements()

    # -- dynamics -----------------------------------------------------------------------
    def advance(self, t, *, max_seconds=math.inf) -> bool:
        """Advance to time ``t`` (τ_c(0), >= the current time); return early (False) after
        ``max_seconds`` (>= 0; 0: one slice of at most 0.2 s) of wall time, at a step
        boundary. Ctrl-C interrupts between steps and leaves a consistent state."""
        # numpy's and scipy's OpenBLAS threads spin for a while after any BLAS call and then
        # compete with the engine's threads for the cores (measured: 10-15 % of the
        # throughput); the engine needs no BLAS, so they are held at one thread meanwhile.
        with _blas_single_thread():
            return self._advance(t, max_seconds)

    def _observe(self):
        """(Observation, the engine's raw sums) now."""
        o = self._engine.observe(self.bins, self.c_max)
        c = o["c_moments"]
        # ⟨c²⟩ = 3/2 by construction (v0 from the instantaneous T): a2, a3 from ⟨c⁴⟩, ⟨c⁶⟩
        a = sonine.coefficients_from_moments(np.array(c[:3]))
        # a4 from ⟨c⁸⟩ apart, so that a2 and a3 keep the bits of the 3 × 3 solve
        a4 = float(sonine.coefficients_from_moments(np.array(c[:4]))[3])
        dc = o["collisions"] - self._last[0]
        de = o["epsilon_sum"] - self._last[1]
        own = {}
        if self.mixture is not None:
            raw = self._engine.observe_species(self.bins, self.c_max)
            own = mixtures.observed(raw, self.n_particles)
        return Observation(
            t=o["t"],
            u=o["u"],
            a2=float(a[1]),
            a3=float(a[2]),
            a4=a4,
            collisions_per_particle=2.0 * o["collisions"] / self.n_particles,
            mean_epsilon=de / dc if dc > 0 else math.nan,
            msd=o["msd"] / 1.5,
            momentum=tuple(o["momentum"]),
            energy=o["energy"],
            energy_lost=o["energy_lost"],
            acceptance=o["collisions"] / o["candidates"] if o["candidates"] else math.nan,
            histogram=np.asarray(o["histogram"], dtype=np.int64),
            histogram_overflow=int(o["overflow"]),
            **own,
        ), o

    def _remember(self, o) -> None:
        self._last = (o["collisions"], o["epsilon_sum"])

    # -- checkpoints --------------------------------------------------------------------
    def step_length(self) -> float:
        """The length of the next step at the current temperature, τ_c(0)."""
        return self._engine.step_length()

    def _state_json(self) -> dict:
        own = {} if self.initial.is_native else {"initial": self.initial.key()}
        if self.mixture is not None:
            own["mixture"] = self.mixture.to_dict()
        return {"last": list(self._last), "drive": self.drive.to_dict(), **own}

    def _restore_state(self, d) -> None:
        self._last = (int(d["last"][0]), float(d["last"][1]))

    @classmethod
    def load_checkpoint(cls, path, *, threads=None, with_payload=False):
        """A simulation from a checkpoint written by
        :meth:`~granulargas.engines.driver.EngineRun.save_checkpoint`; a foreign,
        truncated or corrupted file raises ``ValueError`` and nothing is loaded."""
        engine, extra = _core.Dsmc.load(os.fspath(path), threads=_threads(threads))
        return cls._from_extra(
            path,
            extra,
            lambda d: cls(
                None,
                None if d.get("mixture") else models.from_dict(d["law"]),
                mixture=Mixture.from_dict(d["mixture"]) if d.get("mixture") else None,
                _engine=engine,
                bins=d["bins"],
                c_max=d["c_max"],
                drive=forcing.from_dict(d.get("drive", {})),
                initial=recorded_initial(d.get("initial")),
            ),
            with_payload,
        )

    @staticmethod
    def _dataset(members, params, bins, c_max):
        return _records_dataset(members, params, bins, c_max)


def _check_mixture_run(mixture, restitution, drive, initial, velocities) -> Mixture:
    """The mixture of a run, refusing what a mixture's run does not take."""
    mixture = mixtures.check_mixture(mixture)
    if restitution is not None:
        raise ValueError(
            "restitution must be None with a mixture: the mixture holds the law of each pair "
            "(Mixture(species, restitution=...))"
        )
    if not drive.is_free:
        raise ValueError("drive: a driven mixture is not supported yet (free cooling only)")
    if velocities is not None or not initial.is_native:
        raise ValueError(
            "initial and velocities: a mixture starts from the engine's Maxwellian of each "
            "species at T0 only"
        )
    return mixture


def _records_dataset(members, params, bins, c_max, extra_attrs=None):
    ds = ensemble_dataset(members, UNITS, LONG_NAMES, params["n_particles"], bins, c_max)
    if params.get("mixture") is not None:
        mix = Mixture.from_dict(params["mixture"])
        variables, coords = mixtures.species_variables(members, mix)
        ds = ds.assign_coords(coords).assign(variables)
    attrs = driver.result_attrs(
        "granulargas: DSMC of the homogeneous cooling state",
        "granulargas DSMC",
        params,
        len(members),
        DETERMINED_BY,
        collisions_per_step=params["collisions_per_step"],
        block_size=params["block_size"],
    )
    attrs["initial"] = json.dumps(params.get("initial", initial_states.Maxwellian().key()))
    if params.get("mixture") is not None:
        attrs["mixture"] = json.dumps(params["mixture"])
    attrs.update(extra_attrs or {})
    ds.attrs.update(attrs)
    return ds


def simulate(
    n_particles,
    restitution,
    times,
    seed=0,
    ensemble=1,
    *,
    packing_fraction=0.1,
    checkpoint=None,
    resume=False,
    checkpoint_every=60.0,
    progress=None,
    observers=(),
    threads=None,
    drive=None,
    initial=None,
    mixture=None,
    **options,
):
    """Run DSMC on the time grid ``times`` and return an ``xarray.Dataset``.

    Parameters
    ----------
    n_particles : int >= 2
    restitution : granulargas.models.RestitutionLaw
        Any restitution law (see :class:`Simulation`).
    times : 1-D array, τ_c(0)
        Observation times, >= 0 and strictly increasing (see
        :func:`~granulargas.engines.driver.log_times`).
    seed : int
        Member m of the ensemble uses a seed derived from (seed, m); member 0 uses ``seed``.
    ensemble : int >= 1
        Independent runs; variables are ensemble means with ``<name>_stderr`` (standard error
        of the mean) and ``<name>_member``; histograms are summed.
    packing_fraction : float in (0, 0.5)
        Only for the attributes g2 and the length unit (the homogeneous dynamics do not
        depend on it).
    checkpoint : path or None
        Write the state there every ``checkpoint_every`` seconds, after each member, and on
        Ctrl-C. With ``resume=True`` an existing checkpoint of the same run is continued; the
        result is bit-identical to an uninterrupted run.
    progress : bool or None
        A progress bar (None: only on a terminal).
    observers : callables ``f(simulation, observation)`` called at each time.
    drive : granulargas.forcing.Drive or None
        The forcing (None: free cooling); its dict is the attribute ``drive`` (JSON) and part
        of the checkpoint and of the run's identity.
    initial : granulargas.engines.initial.InitialState or None
        The initial state (None: the engine's Maxwellian at T0). Member m samples it with its
        own seed, ``initial.velocities(n_particles, member_seed(seed, m))``, so the seed
        alone determines the run; a velocity array
        (:class:`~granulargas.engines.initial.Velocities`) starts every member from the same
        velocities. Its :meth:`~granulargas.engines.initial.InitialState.key` is the attribute
        ``initial`` (JSON) and, where it is not the native Maxwellian, part of the run's
        identity.
        u(0) is its temperature, in T0; t stays in τ_c(0) of T0.
    mixture : granulargas.mixture.Mixture or None
        A mixture (module docstring); ``restitution`` must then be None. Its dict is the
        attribute ``mixture`` (JSON) and part of the run's identity; the result adds the
        per-species variables (:mod:`granulargas.engines.species`).
    threads, **options : passed to :class:`Simulation` (collisions_per_step, block_size,
        bins, c_max; not ``velocities``).

    Returns
    -------
    xarray.Dataset with ``u``, ``a2``, ``a3``, ``collisions_per_particle``, ``mean_epsilon``,
    ``msd`` on ``t``, ``histogram`` and ``f_tilde`` on (``t``, ``c``); attributes hold the
    parameters, seeds, version, git revision and wall time.
    """
    own = {}
    if mixture is not None:
        mixture = _check_mixture_run(mixture, restitution, forcing.as_drive(drive),
                                     initial_states.as_initial(initial), None)  # fmt: skip
        # the horizon of every pair's law, and the progress bar's of the first pair's
        for law in list(mixture.laws.values())[1:]:
            driver.check_horizon(law, checks.array("times", times, ndim=1)[-1])
        restitution = mixture.law(0, 0)
        own["mixture"] = mixture.to_dict()
    req = driver.check_run(
        restitution, times, seed, ensemble, checkpoint=checkpoint, resume=resume,
        checkpoint_every=checkpoint_every, progress=progress, observers=observers,
        drive=drive, initial=initial,
    )  # fmt: skip
    n_particles = checks.integer("n_particles", n_particles, low=2, high=2**32 - 1)
    phi = checks.scalar(
        "packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True, high_open=True
    )
    if "velocities" in options:
        raise ValueError("simulate takes initial=Velocities(array), not velocities")
    own_n = getattr(req.initial, "n_particles", n_particles)
    if own_n != n_particles:  # refused before any run
        raise ValueError(
            f"initial: velocities has {own_n} rows but the run has n_particles = {n_particles}"
        )
    done, wall_total = driver.run_members(
        Simulation,
        req,
        new=lambda m: Simulation(
            n_particles,
            None if mixture is not None else restitution,
            member_seed(req.seed, m),
            threads=threads,
            drive=req.drive,
            initial=req.initial,
            mixture=mixture,
            **options,
        ),
        load=lambda p: Simulation.load_checkpoint(p, threads=threads, with_payload=True),
        run_key=req.key(SIMULATE_FORMAT, options, n_particles=n_particles, **own),
    )
    params = {
        "n_particles": n_particles,
        "seed": req.seed,
        "collisions_per_step": float(
            options.get("collisions_per_step")
            or default_collisions_per_step(options.get("block_size", DEFAULT_BLOCK_SIZE))
        ),
        "block_size": int(options.get("block_size", DEFAULT_BLOCK_SIZE)),
        **mixtures.law_params(None if mixture is not None else restitution, mixture),
        "drive": req.drive.to_dict(),
        "initial": req.initial.key(),
    }
    bins = options.get("bins", DEFAULT_BINS)
    c_max = options.get("c_max", DEFAULT_C_MAX)
    g2 = g2_carnahan_starling(phi)
    attrs = {
        "member_seeds": json.dumps([member_seed(req.seed, m) for m in range(req.ensemble)]),
        "packing_fraction": phi,
        "g2": g2,
        "length_unit_sigma": length_unit(phi),
        "wall_seconds": wall_total,
    }
    return _records_dataset(done, params, bins, c_max, attrs)
