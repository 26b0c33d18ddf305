"""The driver shared by :func:`granulargas.dsmc.simulate` and :func:`granulargas.edmd.simulate`:
ensemble members run one after another on a time grid, with a progress bar, periodic and
Ctrl-C checkpoints, and a resume that continues bit-identically."""

from __future__ import annotations

import logging
import math
import os
import time as _time

import numpy as np

from . import _checks

#: Where the drivers say what a resume found (the CLI prints it on stderr).
log = logging.getLogger("granulargas")


class ObservationJSON:
    """The JSON form (for checkpoints) of an engine's observation dataclass, whose
    ``histogram`` is an int64 array and ``momentum`` a tuple."""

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
    engine ``self._engine``, observing, advancing, checkpoints and the Dataset. A subclass
    has ``n_particles``, ``bins``, ``c_max`` and ``records``, and defines ``_observe()``
    (the observation first), ``_extra(payload)`` (its records as bytes), ``parameters()``
    and ``_dataset(members, params, bins, c_max)``."""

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

    def digest(self) -> int:
        """A CRC-32 of the particle state and time (equal states, equal digests)."""
        return self._engine.state_digest()

    def _advance(self, t, max_seconds) -> bool:
        t = _checks.scalar("t", t, low=self.t)
        if isinstance(max_seconds, float) and max_seconds == math.inf:
            m = math.inf  # no limit (the engine takes inf)
        else:
            m = _checks.scalar("max_seconds", max_seconds, low=0.0)
        return self._engine.advance(t, m)

    def observe(self):
        """The observables now (nothing is recorded)."""
        return self._observe()[0]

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


def run_members(
    *,
    new,
    load,
    observation,
    run_key: dict,
    times,
    ensemble: int,
    checkpoint,
    resume: bool,
    checkpoint_every: float,
    progress,
    observers,
    total: float,
    name: str,
    setup=None,
):
    """Run the members of an ensemble; returns (records per member, wall seconds in all).

    ``new(member)`` builds a member's simulation; ``load(path)`` gives (simulation, payload)
    from a checkpoint; ``observation`` is the record class (``from_json``, ``to_json``);
    ``run_key`` identifies the run (a resume refuses a checkpoint of another);
    ``setup(sim, member)`` may add observers. ``total`` is the expected 𝒩 at the end, for the
    progress bar."""
    done: list = []
    sim = None
    wall = 0.0
    path = None if checkpoint is None else _checks.output_path("checkpoint", checkpoint)
    if resume and path is None:
        raise ValueError("resume=True needs the checkpoint path to continue from")
    if resume and not path.exists():
        log.warning("no checkpoint at %s: %s starts from t = 0", path, name)
    elif resume:
        sim, payload = load(path)
        if not isinstance(payload, dict) or payload.get("run") != run_key:
            raise ValueError(
                f"checkpoint {path} belongs to a different run (parameters, times or seed "
                "differ); remove it or pass resume=False"
            )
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

        try:
            for tk in times[len(sim.records) :]:
                while not sim.advance(tk, max_seconds=0.5):
                    periodic_save(sim, bar, c0, w0)
                sim.record()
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
