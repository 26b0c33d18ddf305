"""What the two engines share: :func:`granulargas.engines.dsmc.simulate` and
:func:`granulargas.engines.edmd.simulate` are this driver around a Rust engine.

* The run: :class:`EngineRun` (advance, observe, record, checkpoint) and :func:`run_members`
  (ensemble members one after another on a time grid, with a progress bar, periodic and
  Ctrl-C checkpoints, and a resume that continues bit-identically); :func:`member_seed`.
* The time grid and its limits: :func:`log_times`, :func:`expected_collisions`,
  :func:`expected_u` and :func:`check_horizon` (a last time that no run can reach is refused);
  for a driven gas (``drive=``) the estimates follow the Maxwellian energy balance of cooling
  and drive, which holds a steady temperature instead of decaying.
* The result: :func:`ensemble_dataset` (means, standard errors, members, the histogram and
  f̃(c) as an ``xarray.Dataset`` with CF attributes: :data:`LONG_NAMES`, :data:`CF_ATTRS`);
  :func:`length_unit` (the unit of length in σ).

Layer 3 (engines): imports the foundation, the models and the theory, nothing above.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import os
import time as _time
from dataclasses import dataclass

import numpy as np

from granulargas import checks, forcing, io, models
from granulargas.engines import initial as initial_states
from granulargas.theory import kinetics, law_moments
from granulargas.theory.dense import g2_carnahan_starling

#: Where the drivers say what a resume found (the CLI prints it on stderr).
log = logging.getLogger("granulargas")


@dataclass(kw_only=True)
class Observation:
    """The observables of one instant that both engines give (units: the engines' module
    docstrings); each engine's ``Observation`` adds its own. :meth:`to_json` and
    :meth:`from_json` are the form of the records in checkpoints (``histogram`` an int64
    array, ``momentum`` a tuple)."""

    t: float
    u: float
    a2: float
    a3: float
    #: a4 from ⟨c⁸⟩ (NaN in records of checkpoints written before it was observed)
    a4: float = math.nan
    collisions_per_particle: float
    mean_epsilon: float
    msd: float
    momentum: tuple
    energy: float
    energy_lost: float
    histogram: np.ndarray
    histogram_overflow: int = 0

    def to_json(self) -> dict:
        d = dict(self.__dict__)
        d["histogram"] = [int(x) for x in self.histogram]
        d["momentum"] = [float(x) for x in self.momentum]
        return d

    @classmethod
    def from_json(cls, d):
        d = dict(d)
        d["histogram"] = np.asarray(d["histogram"], dtype=np.int64)
        d["momentum"] = tuple(d["momentum"])
        return cls(**d)


class EngineRun:
    """What the engines' ``Simulation`` classes share: the state read from the compiled
    engine ``self._engine``, observing, recording, advancing, checkpoints and the Dataset.

    A subclass calls ``_start_observing`` first, sets ``n_particles``, and defines
    ``ENGINE_NAME`` (for messages), ``RECORD_FORMAT`` (the name of its checkpoint records),
    ``Observation``, ``_observe()`` (the observation first, then what ``_remember``
    needs), ``_remember(raw)`` (keep the sums of this record for the next interval),
    ``_state_json()`` / ``_restore_state(d)`` (those sums in a checkpoint), ``parameters()``
    and ``_dataset(members, params, bins, c_max)``."""

    def _start_observing(self, bins, c_max) -> None:
        self.bins = checks.integer("bins", bins, low=1, high=1 << 20)
        self.c_max = checks.scalar("c_max", c_max, low=0.0, low_open=True)
        self.observers: list = []
        self.records: list = []

    @property
    def t(self) -> float:
        """Time, τ_c(0)."""
        return self._engine.t

    @property
    def u(self) -> float:
        """u = T/T0 now."""
        return self._engine.u

    @property
    def collisions(self) -> int:
        """Collisions so far (all particles; in DSMC the accepted ones)."""
        return self._engine.collisions

    @property
    def collisions_per_particle(self) -> float:
        """𝒩 = 2 C/N."""
        return 2.0 * self._engine.collisions / self.n_particles

    @property
    def bytes_per_particle(self) -> float:
        """Heap bytes of the engine's state per particle."""
        return self._engine.bytes_per_particle

    def velocities(self) -> np.ndarray:
        """Velocities, (T0/m)^{1/2}: float64 array (n_particles, 3)."""
        return self._engine.velocities()

    def digest(self) -> int:
        """A CRC-32 of the particle state and time (equal states, equal digests)."""
        return self._engine.state_digest()

    def _advance(self, t, max_seconds) -> bool:
        t = checks.scalar("t", t, low=self.t)
        if isinstance(max_seconds, float) and max_seconds == math.inf:
            m = math.inf  # no limit (the engine takes inf)
        else:
            m = checks.scalar("max_seconds", max_seconds, low=0.0)
        return self._engine.advance(t, m)

    def observe(self):
        """The observables now (nothing is recorded)."""
        return self._observe()[0]

    def record(self):
        """Observe, keep the observation in ``records``, call the observers."""
        obs, *raw = self._observe()
        self._remember(*raw)
        self.records.append(obs)
        for f in self.observers:
            f(self, obs)
        return obs

    def _extra(self, payload=None) -> bytes:
        """The records and the sums of the last one, and the restitution law's dict (the
        engine itself stores the law as it evaluates it), as the checkpoint's extra bytes."""
        d = {
            "format": self.RECORD_FORMAT,
            "law": None if self.restitution is None else self.restitution.to_dict(),
            "bins": self.bins,
            "c_max": self.c_max,
            **self._state_json(),
            "records": [r.to_json() for r in self.records],
            "payload": payload,
        }
        return json.dumps(d, allow_nan=True).encode()

    @classmethod
    def _from_extra(cls, path, extra, make, with_payload: bool):
        """The simulation (with ``with_payload``: ``(simulation, payload)``) from a
        checkpoint's extra bytes; ``make(d)`` builds the simulation around the loaded engine.
        Anything unreadable raises ``ValueError``."""
        try:
            d = json.loads(bytes(extra).decode())
            if not isinstance(d, dict) or d.get("format") != cls.RECORD_FORMAT:
                raise ValueError("unknown record format")
            sim = make(d)
            sim._restore_state(d)
            sim.records = [cls.Observation.from_json(r) for r in d["records"]]
            payload = d["payload"]
        except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
            raise ValueError(f"checkpoint refused: {path}: its records are unreadable") from exc
        return (sim, payload) if with_payload else sim

    def save_checkpoint(self, path, payload=None) -> None:
        """Write the whole state (engine and records) to ``path`` atomically; ``payload`` is
        any JSON-serialisable value stored with it. Format: ``docs/checkpoints.md``."""
        self._engine.save(os.fspath(path), self._extra(payload))

    def to_dataset(self):
        """The records as an ``xarray.Dataset`` on coordinate ``t``."""
        return self._dataset([self.records], self.parameters(), self.bins, self.c_max)


def _show(bar, sim, total, c0, w0):
    """Progress: 𝒩 so far (capped at the estimated total), collisions per second, time."""
    bar.n = min(sim.collisions_per_particle, total)
    rate = (sim.collisions - c0) / max(_time.perf_counter() - w0, 1e-9)
    bar.set_postfix_str(f"t={sim.t:.3g}, {rate:.3g} coll/s")


def progress_bar(enabled, total, desc, initial=0.0):
    """A tqdm bar counting collisions per particle (enabled None: only on a terminal)."""
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=min(initial, total),
        desc=desc,
        unit=" coll/particle",
        unit_scale=False,
        bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} [{elapsed}<{remaining}{postfix}]",
        disable=None if enabled is None else not enabled,
    )


#: :class:`ObservingCost` projects after this much wall time of a run (s), and names a cost
#: of its output times only above this many wall seconds.
OBSERVING_MIN_SECONDS = 1.0
OBSERVING_MIN_WARN_SECONDS = 30.0


#: The relative spread of the collisions per output interval below which
#: :class:`ObservingCost` does not try to tell stepping from collisions.
OBSERVING_MIN_SPREAD = 0.05


class ObservingCost:
    """The wall time a run spends on its output times against the time its collisions take,
    projected over what remains of the run. An output time costs its observation and a fixed
    cost of stepping to it (a DSMC step ends on each output time; each advance has its
    overhead), whatever the collisions in between: ``--n-times 100000`` at N = 2·10⁵ made a
    run of hours. Warns once, naming the cost, when the projected cost of the output times
    exceeds both the projected collisions and ``OBSERVING_MIN_WARN_SECONDS``.

    Per output interval the advance's wall time w is fitted as α + β c (c its collisions per
    particle; least squares over the intervals so far, which a log grid spreads over decades
    of c; the first interval of a member, which also builds its state, is left out): α, with
    the observation's time, is the cost of an output time, β that of a collision per
    particle; the projection starts after 8 intervals. ``records_left``: the observations
    still to make (all members); ``collisions_left``: the collisions per particle still to
    advance (all members, the estimate of the progress bar). A driven run is not fitted: the
    drive shortens its steps by the time they take, not by their collisions, so that its wall
    time per interval follows the interval's length, which the fit would read as the cost of
    the output times."""

    def __init__(self, name: str, records_left: int, collisions_left: float):
        self.name = name
        self.records_left = int(records_left)
        self.collisions_left = float(collisions_left)
        # sums over the intervals: count, c, w, c², c w, and the observations' time
        self.sums = np.zeros(6)
        self.warned = False

    def interval(self, advance_seconds: float, collisions: float, record_seconds: float):
        """One output interval: the wall time of its advance, its collisions per particle,
        and the wall time of its observation."""
        c, w = float(collisions), float(advance_seconds)
        self.sums += (1.0, c, w, c * c, c * w, float(record_seconds))
        if not self.warned:
            self._check()

    def fit(self) -> tuple[float, float, float]:
        """(α, β, the mean observation time): seconds per output time of stepping, seconds
        per collision per particle, seconds per observation."""
        n, sc, sw, scc, scw, sr = self.sums
        mc, mw = sc / n, sw / n
        var = scc / n - mc * mc
        # the fit needs intervals of different collisions: a steady state on an even grid has
        # them equal but for noise (a spread of about 1 %), whose slope is meaningless
        if var > (OBSERVING_MIN_SPREAD * mc) ** 2 and mc > 0:
            beta = max((scw / n - mc * mw) / var, 0.0)
            alpha = max(mw - beta * mc, 0.0)
        else:  # (nearly) equal intervals: stepping and collisions cannot be told apart
            beta, alpha = (sw / sc if sc > 0 else 0.0), 0.0
        return alpha, beta, sr / n

    def _check(self) -> None:
        n = self.sums[0]
        if n < 8 or self.sums[2] + self.sums[5] < OBSERVING_MIN_SECONDS:
            return
        alpha, beta, record = self.fit()
        per_time = alpha + record
        observing = per_time * self.records_left
        advancing = beta * self.collisions_left
        if observing > max(advancing, OBSERVING_MIN_WARN_SECONDS):
            self.warned = True
            log.warning(
                "%s: its output times will dominate this run: each of the %d costs %.3g ms "
                "(observing %.3g ms, stepping to it %.3g ms), %s in all, against %s of "
                "collisions; fewer output times (--n-times, or a shorter times grid) make the "
                "run faster",
                self.name, self.records_left, 1e3 * per_time, 1e3 * record, 1e3 * alpha,
                _duration(observing), _duration(advancing),
            )  # fmt: skip


def _duration(seconds: float) -> str:
    """A wall time for a message: seconds, minutes or hours."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class CheckpointMismatch(ValueError):
    """A checkpoint to resume from belongs to another run: its parameters, times or seed
    differ from the request. ``path`` is the checkpoint; the command line words the remedy in
    its own options."""

    def __init__(self, path, remedy: str = "remove it or pass resume=False"):
        self.path = path
        super().__init__(
            f"checkpoint {path} belongs to a different run (parameters, times or seed "
            f"differ); {remedy}"
        )


def run_members(simulation, request: Request, *, new, load, run_key: dict, setup=None):
    """Run the members of an ensemble of ``simulation`` (an :class:`EngineRun` class) as
    ``request`` says; returns (records per member, wall seconds in all).

    ``new(member)`` builds a member's simulation; ``load(path)`` gives (simulation, payload)
    from a checkpoint; ``run_key`` identifies the run (a resume refuses a checkpoint of
    another); ``setup(sim, member)`` may add observers."""
    name, observation = simulation.ENGINE_NAME, simulation.Observation
    times, ensemble, observers = request.times, request.ensemble, request.observers
    checkpoint, resume, progress = request.checkpoint, request.resume, request.progress
    checkpoint_every = request.checkpoint_every
    # the expected 𝒩 at the end, for the progress bar
    total = expected_collisions(request.restitution, times[-1], request.drive)
    done: list = []
    sim = None
    wall = 0.0
    path = None if checkpoint is None else checks.output_path("checkpoint", checkpoint)
    if resume and path is None:
        raise ValueError("resume=True needs the checkpoint path to continue from")
    if resume and not path.exists():
        log.warning("no checkpoint at %s: %s starts from t = 0", path, name)
    elif resume:
        sim, payload = load(path)
        if not isinstance(payload, dict) or payload.get("run") != run_key:
            raise CheckpointMismatch(path)
        done = [[observation.from_json(r) for r in m] for m in payload["done"]]
        wall = float(payload["wall_seconds"])
        if len(done) == ensemble:
            sim = None
            log.info("checkpoint %s holds the finished %s run", path, name)
        else:
            log.info(
                "resuming %s from checkpoint %s: member %d of %d at t = %.6g (%d of %d times "
                "recorded)",
                name, path, len(done) + 1, ensemble, sim.t, len(sim.records), len(times),
            )  # fmt: skip

    def save(current):
        if path is None:
            return
        payload = {
            "run": run_key,
            "done": [[r.to_json() for r in m] for m in done],
            "wall_seconds": wall + (_time.perf_counter() - t_start),
        }
        current.save_checkpoint(path, payload)

    t_start = _time.perf_counter()
    members_left = ensemble - len(done)
    cost = ObservingCost(
        name,
        members_left * len(times) - (0 if sim is None else len(sim.records)),
        members_left * total - (0.0 if sim is None else sim.collisions_per_particle),
    )
    for member in range(len(done), ensemble):
        if sim is None:
            sim = new(member)
        sim.observers.extend(observers)
        if setup is not None:
            setup(sim, member)
        bar = progress_bar(
            progress, total, f"{name} {member + 1}/{ensemble}", sim.collisions_per_particle
        )
        last_save = _time.perf_counter()
        c0, w0 = sim.collisions, _time.perf_counter()
        _show(bar, sim, total, c0, w0)

        def periodic_save(sim, bar, c0, w0):
            # after every slice and every record: a run whose output intervals are short
            # (each advance returns at once) is checkpointed as often as a long one
            nonlocal last_save
            _show(bar, sim, total, c0, w0)
            if _time.perf_counter() - last_save > checkpoint_every:
                save(sim)
                last_save = _time.perf_counter()

        warm = False
        try:
            for tk in times[len(sim.records) :]:
                advancing, n0 = 0.0, sim.collisions_per_particle
                while True:
                    a = _time.perf_counter()
                    finished = sim.advance(tk, max_seconds=0.5)
                    advancing += _time.perf_counter() - a
                    if finished:
                        break
                    periodic_save(sim, bar, c0, w0)
                a = _time.perf_counter()
                sim.record()
                recording = _time.perf_counter() - a
                # the first interval of a member also builds its state; a driven run's steps
                # follow the drive, not its collisions, so the fit does not hold for it
                drive = getattr(sim, "drive", None)
                if warm and (drive is None or drive.is_free):
                    cost.interval(advancing, sim.collisions_per_particle - n0, recording)
                warm = True
                periodic_save(sim, bar, c0, w0)
        except KeyboardInterrupt:
            save(sim)
            raise
        finally:
            bar.close()
        done.append(sim.records)
        sim = None
        if path is not None and member + 1 < ensemble:
            # the next member's fresh state carries the finished members
            nxt = new(member + 1)
            save(nxt)
            sim = nxt
    return done, wall + (_time.perf_counter() - t_start)


#: The default histogram of c = v/v0 both engines record: ``bins`` bins on [0, ``c_max``).
DEFAULT_BINS = 200
DEFAULT_C_MAX = 10.0


def length_unit(packing_fraction) -> float:
    """(T0/m)^{1/2} τ_c(0) in units of σ: √π / (24 φ g2(σ)) (from n σ³ = 6 φ/π); φ in (0, 0.5)."""
    phi = checks.scalar(
        "packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True, high_open=True
    )
    return math.sqrt(math.pi) / (24.0 * phi * g2_carnahan_starling(phi))


def log_times(t_max, n=60, t_min=0.1, include_zero=True) -> np.ndarray:
    """A log-spaced grid from ``t_min`` to ``t_max`` (τ_c(0)), ``n`` points, with t = 0 first;
    it ends at ``t_max`` (a single point is ``t_max`` itself), and ``t_min < t_max`` where
    there are several points. Returns float64, shape (n + 1,) or (n,)."""
    t_max = checks.scalar("t_max", t_max, low=0.0, low_open=True)
    n = checks.integer("n", n, low=1, high=10**6)
    if n == 1:
        grid = np.array([t_max])
    else:
        t_min = checks.scalar("t_min", t_min, low=0.0, high=t_max, low_open=True, high_open=True)
        grid = np.geomspace(t_min, t_max, n)
    return np.concatenate([[0.0], grid]) if include_zero else grid


#: The reduced units of the observables the engines share (EDMD adds its own): on disk
#: ``units`` is "1" and ``reduced_unit`` this (:func:`granulargas.io.reduced_units`).
UNITS = {
    "u": "T/T0",
    "a2": "1",
    "a3": "1",
    "a4": "1",
    "collisions_per_particle": "1",
    "mean_epsilon": "1",
    "msd": "D0 tau_c(0), D0 = T0 tau_E(0) = 1.5 T0 tau_c(0)/m",
}

#: CF ``long_name`` of the observables the engines share (EDMD adds its own).
LONG_NAMES = {
    "u": "reduced temperature u = T/T0",
    "a2": "second Sonine coefficient a2 (from <c^4>)",
    "a3": "third Sonine coefficient a3 (from <c^6>)",
    "a4": "fourth Sonine coefficient a4 (from <c^8>)",
    "collisions_per_particle": "collisions per particle N(t) = 2 C/N",
    "mean_epsilon": "mean coefficient of restitution of the collisions since the previous time",
    "msd": "mean-square displacement <dr^2>",
}


#: CF global attributes of every simulation result (``history`` is added by the command line).
CF_ATTRS = {
    "Conventions": io.CF_CONVENTIONS,
    "references": "N. V. Brilliantov and T. Pöschel, Granular gases with impact-velocity "
    "dependent restitution coefficient, Lecture Notes in Physics 564, 100 (2000)",
}


def ensemble_dataset(
    members, units: dict, long_names: dict, n_particles: int, bins: int, c_max: float
):
    """An ``xarray.Dataset`` on ``t`` from ensemble members (lists of observations with the
    attributes named in ``units``, plus ``t``, ``histogram`` and ``histogram_overflow``):
    means, and with more than one member ``<name>_stderr`` and ``<name>_member``; the
    histograms summed, and f̃(c). Every variable has a CF ``long_name`` (from ``long_names``)
    and the CF attributes of its reduced unit (``units`` "1", ``reduced_unit`` from ``units``:
    :func:`granulargas.io.reduced_units`); the time ``t`` is in τ_c(0), a plain coordinate
    rather than a CF time axis; the bins of c have their edges as CF bounds ``c_bounds``."""
    import warnings

    import xarray as xr

    names = tuple(units)
    t = np.array([r.t for r in members[0]])
    data = {k: np.array([[getattr(r, k) for r in m] for m in members]) for k in names}
    hist = np.array([[r.histogram for r in m] for m in members]).sum(axis=0)
    overflow = np.array([[r.histogram_overflow for r in m] for m in members]).sum(axis=0)
    edges = np.linspace(0.0, c_max, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    n_total = n_particles * len(members)
    # f̃(c) = counts / (N 4π c² Δc): the isotropic density of eq. `ftilde`, ∫ f̃ d³c = 1
    shell = 4.0 * np.pi / 3.0 * (edges[1:] ** 3 - edges[:-1] ** 3)
    out = {}
    ens = len(members)
    for k in names:
        arr = data[k]
        with warnings.catch_warnings():
            # interval quantities are NaN at the first time (no interval yet)
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(arr, axis=0) if ens > 1 else arr[0]
            err = np.nanstd(arr, axis=0, ddof=1) / math.sqrt(ens) if ens > 1 else None
        name = long_names[k]
        mean_name = f"{name}, mean over {ens} ensemble members" if ens > 1 else name
        unit = io.reduced_units(units[k])
        out[k] = (("t",), mean, {**unit, "long_name": mean_name})
        if ens > 1:
            out[f"{k}_stderr"] = (
                ("t",),
                err,
                {
                    **unit,
                    "ensemble": ens,
                    "long_name": f"standard error of the mean of: {name}",
                },
            )
            out[f"{k}_member"] = (
                ("member", "t"),
                arr,
                {**unit, "long_name": f"{name}, each ensemble member"},
            )
    out["histogram"] = (
        ("t", "c"),
        hist,
        {"units": "1", "long_name": "particles per bin of c = v/v0, all members"},
    )
    out["histogram_overflow"] = (
        ("t",),
        overflow,
        {"units": "1", "long_name": "particles with c >= c_max, all members"},
    )
    out["f_tilde"] = (
        ("t", "c"),
        hist / (n_total * shell),
        {"units": "1", "long_name": "velocity distribution f~(c), integral over d^3c = 1"},
    )
    speed = io.reduced_units("v/v0, v0 = (2T/m)^(1/2)")
    coords = {
        "t": ("t", t, dict(io.TIME_ATTRS)),
        "c": (
            "c",
            centres,
            {**speed, "long_name": "reduced speed c = v/v0, bin centre", "bounds": "c_bounds"},
        ),
        # (CF 7.1: a bounds variable has the units of its coordinate, and no units of its own)
        "c_bounds": (
            ("c", "nv"),
            np.stack([edges[:-1], edges[1:]], axis=1),
            {"long_name": "edges of the bins of c (in the unit of c)"},
        ),
    }
    ds = xr.Dataset(out, coords=coords)
    # no fill value on the bounds (CF 7.1), also where ds.to_netcdf writes it
    ds["c_bounds"].encoding["_FillValue"] = None
    return ds


def member_seed(seed: int, member: int) -> int:
    """The seed of ensemble member ``member``: ``seed`` itself for member 0, else a 64-bit
    word of numpy's SeedSequence of (seed, member) (independent streams)."""
    if member == 0:
        return seed
    return int(np.random.SeedSequence([seed, member]).generate_state(1, dtype=np.uint64)[0])


def expected_collisions(restitution, t, drive=None) -> float:
    """A prior estimate of 𝒩(t) for the progress bar's total (the work is ∝ 𝒩, not ∝ t) and
    the horizon check: the Maxwellian cooling of :func:`granulargas.theory.kinetics.estimate`
    (Haff's law for a constant ε, t for an elastic gas); with a ``drive``
    (:class:`granulargas.forcing.Drive`), the Maxwellian balance of cooling and drive
    (:func:`driven_estimate`)."""
    drive = forcing.as_drive(drive)
    if not drive.is_free:
        return driven_estimate(restitution, drive, float(t))[1]
    return float(_estimate(restitution, float(t))[1])


#: (8π)^{-1/2}: the Maxwellian cooling rate is u̇ = −(2/3) B0 u^{3/2} μ2(u, 0)
#: (:func:`granulargas.theory.kinetics.estimate`).
_B0 = 1.0 / math.sqrt(8.0 * math.pi)


def maxwellian_cooling(restitution, u_max: float = 1.0):
    """The cooling rate −u̇ [1/τ_c(0)] of a Maxwellian gas of ``restitution`` as a function of
    u = T/T0 in (0, ``u_max``]: (2/3)(8π)^{-1/2} u^{3/2} μ2(u, 0)
    (:func:`granulargas.theory.kinetics.estimate`); Haff's (1 − ε²)/3 · u^{3/2} for a constant
    ε. What a drive must supply to hold the gas at u (white noise: ξ0² = this)."""
    law = models.check_law("restitution", restitution)
    eps = law.constant_epsilon
    if eps is not None:
        c = (1.0 - eps * eps) / 3.0
        return lambda u: c * u**1.5
    mu2 = law_moments.maxwell_mu2(law, u_max=checks.scalar("u_max", u_max, low=1.0))
    return lambda u: 2.0 / 3.0 * _B0 * u**1.5 * mu2(u)


def driven_estimate(restitution, drive, t) -> tuple[float, float]:
    """(u, 𝒩) at ``t`` [τ_c(0)] of a gas from u = 1 held Maxwellian under ``drive``:
    u̇ = −(2/3)(8π)^{-1/2} u^{3/2} μ2(u, 0) + ξ0² − 2γu, d𝒩/dt = u^{1/2} (the estimate of
    :func:`granulargas.theory.kinetics.estimate` with the drive's heating
    :meth:`granulargas.forcing.Drive.heating`); it tends to the Maxwellian steady state, a
    few per cent from the true one (the a2 terms). For planning a run only."""
    from scipy.integrate import solve_ivp

    law = models.check_law("restitution", restitution)
    drive = forcing.as_drive(drive)
    t = checks.scalar("t", t, low=0.0)
    if t == 0.0:
        return 1.0, 0.0
    # the cooling's table covers the hottest the gas can get: the bath's temperature, or the
    # noise's heating without cooling
    hot = drive.noise / (2.0 * drive.friction) if drive.friction > 0 else drive.noise * t
    cooling = maxwellian_cooling(law, 1.0 + hot)

    # in ln u and s = ln(1 + t): decades of t and of u in few steps
    def rhs(s, y):
        u = math.exp(y[0])
        dt_ds = math.exp(s)
        return [(drive.heating(u) - cooling(u)) / u * dt_ds, math.sqrt(u) * dt_ds]

    sol = solve_ivp(rhs, (0.0, math.log1p(t)), [0.0, 0.0], method="LSODA", rtol=1e-8,
                    atol=[1e-10, 1e-10])  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the driven Maxwellian balance could not be integrated: {sol.message}")
    return float(math.exp(sol.y[0][-1])), float(sol.y[1][-1])


def _estimate(law, t: float) -> tuple[float, float]:
    """(u, 𝒩) of :func:`granulargas.kinetics.estimate` at ``t``: in closed form for a constant
    ε, else interpolated in ln(1 + t) from the law's estimate on a dense grid, solved once per
    law (the root finders of the analyses call this many times)."""
    models.check_law("restitution", law)
    if law.constant_epsilon is not None:
        e = kinetics.estimate(law, [t])
        return float(e.u[0]), float(e.collisions_per_particle[0])
    s, log_u, coll = _estimate_table(json.dumps(law.to_dict(), sort_keys=True))
    x = math.log1p(t)
    return float(math.exp(np.interp(x, s, log_u))), float(np.interp(x, s, coll))


@functools.lru_cache(maxsize=32)
def _estimate_table(law_json: str):
    t = np.concatenate([[0.0], np.logspace(-4, math.log10(kinetics.T_MAX), 2001)])
    e = kinetics.estimate(models.from_dict(json.loads(law_json)), t)
    return np.log1p(t), np.log(e.u), e.collisions_per_particle


#: The most collisions per particle a run may be asked for (an elastic gas to t = 1e300 would
#: never end; 1e9 is hours for a hundred particles).
MAX_COLLISIONS_PER_PARTICLE = 1e9


#: The lowest u = T/T0 a run may be asked to reach. Rounding leaves a centre-of-mass velocity
#: of about 1e-16 (T0/m)^{1/2}, which collisions conserve while the thermal velocities decay:
#: near u ≈ 1e-32 the gas stops cooling and the run crawls on without end (seen: constant
#: ε = 0.5 stuck at u = 9e-34). 1e-20 keeps the thermal velocities 10⁶ above that floor.
MIN_U = 1e-20


def expected_u(restitution, t, drive=None) -> float:
    """A prior estimate of u(t) = T/T0: the Maxwellian cooling of
    :func:`granulargas.theory.kinetics.estimate` (Haff's law (1 + t/τ)^{-2}, τ = 6/(1 − ε²), for a
    constant ε; 1 for an elastic gas); with a ``drive``, :func:`driven_estimate`."""
    drive = forcing.as_drive(drive)
    if not drive.is_free:
        return driven_estimate(restitution, drive, float(t))[0]
    return float(_estimate(restitution, float(t))[0])


def check_horizon(restitution, t_max, drive=None) -> None:
    """Refuse, before any work, a last time ``t_max`` (τ_c(0)) that a run cannot reach: more
    than :data:`MAX_COLLISIONS_PER_PARTICLE` collisions per particle, or a gas cooled below
    :data:`MIN_U` (the prior estimates :func:`expected_collisions`, :func:`expected_u`, which
    follow the ``drive``: a driven gas holds its steady temperature)."""
    if not t_max <= kinetics.T_MAX:
        raise ValueError(
            f"times: the last time t = {t_max:g} is out of range; allowed: at most "
            f"{kinetics.T_MAX:g}"
        )
    coll = expected_collisions(restitution, t_max, drive)
    if not coll <= MAX_COLLISIONS_PER_PARTICLE:
        raise ValueError(
            f"times: the last time t = {t_max:g} would take about {coll:.3g} collisions per "
            f"particle; allowed: at most {MAX_COLLISIONS_PER_PARTICLE:g}"
        )
    u = expected_u(restitution, t_max, drive)
    if not u >= MIN_U:
        reach = kinetics.cooling_time(restitution, MIN_U)
        raise ValueError(
            f"times: at the last time t = {t_max:g} the gas would have cooled to u ≈ {u:.3g}; "
            f"allowed: u >= {MIN_U:g}, below which rounding stops the cooling, i.e. "
            f"t <= {float(f'{0.999 * reach:.3g}'):g} for this restitution law"
        )


@dataclass(frozen=True)
class Request:
    """What every ``simulate`` is asked, whatever the engine, checked (:func:`check_run`):
    the model, the time grid (float64, τ_c(0)), the seed, the ensemble, and how to checkpoint,
    resume, show progress and observe."""

    restitution: object
    times: np.ndarray
    seed: int
    ensemble: int
    checkpoint: object
    resume: bool
    checkpoint_every: float
    progress: object
    observers: tuple
    #: the forcing (:class:`granulargas.forcing.Drive`; Free for free cooling)
    drive: object = None
    #: the initial state (:class:`granulargas.engines.initial.InitialState`; None or a
    #: native one: the engine's own Maxwellian at T0)
    initial: object = None

    def key(self, fmt: str, options: dict, **engine) -> dict:
        """What identifies the run for its checkpoint (a resume continues only the same run):
        the format ``fmt``, the engine's own parameters ``engine``, the model, the time grid,
        the seed, the ensemble, the options and the version (bit-identical resume is
        promised within one version of the engine); a drive's dict where there is one (a free
        run's key is that of a granulargas without drives), and the initial state's
        :meth:`~granulargas.engines.initial.InitialState.key` where it is not the engine's
        own Maxwellian (so that such a run's key is that of a granulargas without them)."""
        drive = forcing.as_drive(self.drive)
        own = {} if drive.is_free else {"drive": drive.to_dict()}
        state = initial_states.as_initial(self.initial)
        if not state.is_native:
            own["initial"] = state.key()
        return {
            "format": fmt,
            **engine,
            "restitution": self.restitution.to_dict(),
            "times": [float(x) for x in self.times],
            "seed": self.seed,
            "ensemble": self.ensemble,
            "options": {k: options[k] for k in sorted(options)},
            "version": io.version(),
            **own,
        }


def check_run(
    restitution, times, seed, ensemble, *, checkpoint, resume, checkpoint_every, progress,
    observers, drive=None, initial=None,
) -> Request:  # fmt: skip
    """The arguments every ``simulate`` takes, checked, as a :class:`Request`: the times >= 0
    and strictly increasing, the model a restitution law that the core takes (its core law is
    built here, so that a law whose values are no restitution coefficients fails before any
    run), the drive one of :mod:`granulargas.forcing` (or None: free cooling), the initial
    state one of :mod:`granulargas.engines.initial` (or None: the engine's Maxwellian at T0),
    and the last time one that a run can reach (:func:`check_horizon`, under the drive)."""
    times = checks.array("times", times, min_value=0.0, ndim=1)
    if times.size == 0:
        raise ValueError("times must hold at least one time")
    if np.any(np.diff(times) <= 0):
        raise ValueError("times must be strictly increasing")
    ensemble = checks.integer("ensemble", ensemble, low=1, high=10**6)
    seed = checks.integer("seed", seed, low=0, high=2**64 - 1)
    checkpoint_every = checks.scalar("checkpoint_every", checkpoint_every, low=0.0)
    models.check_law("restitution", restitution).core()
    drive = forcing.as_drive(drive)
    state = initial_states.as_initial(initial)
    check_horizon(restitution, times[-1], drive)
    return Request(
        restitution, times, seed, ensemble, checkpoint, bool(resume), checkpoint_every,
        progress, tuple(observers), drive, state,
    )  # fmt: skip


#: How :func:`initial_state` names its parameters in messages by default (the command line
#: passes its options' names instead).
INITIAL_NAMES = {"kind": "kind", "a2": "a2", "a3": "a3", "u": "u", "path": "path"}


def initial_state(kind=None, *, a2=None, a3=None, u=None, path=None, names=None):
    """The initial state of a run from its options, checked together: ``kind`` "maxwellian"
    (``u``), "sonine" (``a2``, optional ``a3``, ``u``), or ``path`` instead of ``kind`` (an
    (N, 3) float64 ``.npy`` array of velocities, (T0/m)^{1/2}, as
    :class:`~granulargas.engines.initial.Velocities`, or a checkpoint of either engine as
    :class:`~granulargas.engines.initial.FinalState`; ``u`` rescales them). ``u`` is T/T0.
    Nothing given: None (the engine's Maxwellian at T0). An option the state does not take,
    or one it needs and lacks, is refused, naming it as ``names`` says (parameter → name;
    :data:`INITIAL_NAMES` by default)."""
    say = {**INITIAL_NAMES, **(names or {})}
    given = [k for k, v in (("a2", a2), ("a3", a3), ("u", u)) if v is not None]
    if u is not None:
        u = checks.scalar(say["u"], u, low=0.0, low_open=True)
    if path is not None:
        if kind is not None:
            raise ValueError(f"{say['path']} is the initial state: give it without {say['kind']}")
        extra = [say[k] for k in given if k != "u"]
        if extra:
            raise ValueError(f"{', '.join(extra)} does not apply to {say['path']}")
        return _initial_file(os.fspath(path), u, say["path"])
    if kind is None:
        if given:
            raise ValueError(f"{', '.join(say[k] for k in given)} needs {say['kind']}")
        return None
    takes = {"maxwellian": ("u",), "sonine": ("a2", "a3", "u")}
    if kind not in takes:
        raise ValueError(f"{say['kind']} must be one of {', '.join(takes)}, got {kind!r}")
    extra = [say[k] for k in given if k not in takes[kind]]
    if extra:
        raise ValueError(f"{', '.join(extra)} does not apply to {say['kind']} {kind}")
    if kind == "sonine" and a2 is None:
        raise ValueError(f"{say['kind']} sonine needs {say['a2']}")
    params = {"a2": a2, "a3": a3, "u": u}
    return initial_states.from_dict({"initial": kind, **{k: params[k] for k in given}})


def _initial_file(path: str, u, name: str):
    """The state held by the file ``path`` (see :func:`initial_state`)."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as exc:
        raise ValueError(f"{name}: {path} cannot be read: {exc}") from exc
    if head == b"GRANGAS\0":
        return initial_states.FinalState.load(path, u=u)
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(
            f"{name}: {path} is neither an .npy array of velocities nor a checkpoint: {exc}"
        ) from exc
    try:
        return initial_states.Velocities(array, u=u)
    except ValueError as exc:
        raise ValueError(f"{name}: {path}: {exc}") from exc


def result_attrs(title: str, engine: str, params: dict, ensemble: int, determined_by: str,
                 **own) -> dict:  # fmt: skip
    """The attributes of a result: CF, the engine, N, the seed, the ensemble, the engine's
    ``own`` parameters, the restitution law (its dict, ``params["law"]``, item by item, and
    ``restitution_max_error``, the largest error of the engines' evaluation of it: 0 for the
    built-in laws, a table law's measured bound), the drive (``params["drive"]``, its dict as
    JSON; free cooling where absent), what determines the run, and the provenance."""
    return {
        **CF_ATTRS,
        "title": title,
        "engine": engine,
        "n_particles": params["n_particles"],
        "seed": params["seed"],
        "ensemble": ensemble,
        **own,
        **params["law"],
        "restitution_max_error": float(params["law_max_error"]),
        "drive": json.dumps(params.get("drive", forcing.Free().to_dict())),
        "determined_by": determined_by,
        **io.provenance(),
    }
