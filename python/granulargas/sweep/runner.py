"""Running a sweep (:func:`run`): its members one after another in this process or as Dask
tasks (a ``LocalCluster``, a scheduler's address or a ``distributed.Client``; TLS by
:func:`security_from_files`), each by :func:`compute_member` and retried once, the finished
ones written to the part store (:mod:`.store`) and merged (:mod:`.merge`) into the result.

A scheduler without workers is warned about after :data:`NO_WORKER_TIMEOUT` seconds (read at
each run: set ``granulargas.sweep.runner.NO_WORKER_TIMEOUT`` to change it); a lost scheduler
raises :class:`SchedulerLost`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from pathlib import Path

from granulargas import checks, forcing, io, models
from granulargas.mixture import Mixture

from .config import SweepError, as_config
from .grid import label, member_key, members
from .merge import merge
from .store import check_out, clear_stale, exclusive, parts_folder, read_part, write_part

log = logging.getLogger(__package__)  # the sweep's one logger, granulargas.sweep

#: Seconds without a connected Dask worker after which a sweep warns (on stderr, naming the
#: scheduler); it goes on waiting for one.
NO_WORKER_TIMEOUT = 30.0


class SchedulerLost(RuntimeError):
    """The Dask scheduler went away during a sweep; the finished members' parts are kept and
    a rerun resumes from them. No merged file is written."""


def compute_member(member: dict, threads=None):
    """Run one member (a dict of :func:`members`) and return its ``xarray.Dataset`` (that of
    :func:`granulargas.engines.dsmc.simulate` or :func:`granulargas.engines.edmd.simulate`,
    ensemble 1, on coordinate ``t`` in τ_c(0)), driven by the member's ``"drive"``
    (:func:`granulargas.forcing.from_dict`) when it has one, else cooling freely; a member
    with a ``"mixture"`` (:meth:`granulargas.mixture.Mixture.from_dict`) runs that mixture.
    ``threads``: DSMC worker threads (None: all cores; results do not depend on it)."""
    from granulargas.engines import dsmc, edmd

    opts = dict(member["options"])
    if "mixture" in member:
        model = None  # the mixture holds the laws
        opts["mixture"] = Mixture.from_dict(member["mixture"])
    else:
        model = models.from_dict(member)
    if "drive" in member:
        opts["drive"] = forcing.from_dict(member["drive"])
    if member["engine"] == "dsmc":
        return dsmc.simulate(
            member["n"],
            model,
            member["times"],
            seed=member["seed"],
            packing_fraction=member["phi"],
            progress=False,
            threads=threads,
            **opts,
        )
    return edmd.simulate(
        member["n"],
        member["phi"],
        model,
        member["times"],
        seed=member["seed"],
        progress=False,
        **opts,
    )


def _attempt_twice(compute, member, threads):
    """The serial path's retry: the same one retry as :func:`_run_dask`'s."""
    try:
        return compute(member, threads)
    except Exception as exc:
        log.warning(
            "sweep member %s failed (%s: %s); retrying once",
            label(member),
            type(exc).__name__,
            exc,
        )
        return compute(member, threads)


def security_from_files(ca_file=None, cert=None, key=None):
    """A ``distributed.security.Security`` for a client of a TLS cluster, with encryption
    required, from PEM files (``cert`` may hold the key too, then ``key`` is None); None when
    no file is given, so that Dask's own config ``distributed.comm.tls.*`` applies."""
    if ca_file is None and cert is None and key is None:
        return None
    names = {"tls_ca_file": ca_file, "tls_cert": cert, "tls_key": key}
    for name, p in names.items():
        if p is not None and not Path(p).is_file():
            raise ValueError(f"{name} = {str(p)!r}: no such file")
    if ca_file is None or cert is None:
        raise ValueError("TLS needs tls_ca_file and tls_cert (and tls_key unless the cert has it)")
    from distributed.security import Security

    return Security(
        tls_ca_file=str(ca_file),
        tls_client_cert=str(cert),
        tls_client_key=None if key is None else str(key),
        require_encryption=True,
    )


def _progress_bar(progress, total, initial):
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc="sweep",
        unit=" member",
        disable=None if progress is None else not progress,
    )


def _run_serial(pending, compute, on_done, on_failed):
    for index, member, _key in pending:
        try:
            ds = _attempt_twice(compute, member, None)
        except Exception as exc:
            on_failed(index, member, exc)
        else:
            on_done(index, member, ds)


class _Lost(Exception):
    """The client lost its scheduler at ``address`` (internal: :func:`run` reports it as
    :class:`SchedulerLost`)."""

    def __init__(self, address):
        super().__init__(address)
        self.address = address


def _connection_lost(client, future) -> bool:
    """Whether a cancelled task was cancelled because the client lost its scheduler (Dask
    then cancels every future, each as "cancelled")."""
    reason = getattr(getattr(getattr(future, "_state", None), "exception", None), "reason", None)
    return reason == "scheduler-connection-lost" or client.status != "running"


def _watch_workers(client, address, timeout, stop) -> None:
    """Warn (once each time it happens) when no worker has been connected to the scheduler
    for ``timeout`` seconds: the tasks would wait for one silently."""
    since = time.monotonic()
    warned = False
    while not stop.wait(min(1.0, max(0.05, timeout / 2))):
        try:
            connected = len(client.nthreads())
        except Exception:  # the scheduler went away: the main loop reports that
            return
        now = time.monotonic()
        if connected:
            since, warned = None, False
        elif since is None:
            since = now
        elif not warned and now - since >= timeout:
            log.warning(
                "sweep: no Dask worker is connected to the scheduler at %s after %g s; the "
                "members wait for one (start one with: dask worker %s)",
                address,
                timeout,
                address,
            )
            warned = True


@contextlib.contextmanager
def _quiet_distributed(names=("distributed", "distributed.client"), level=logging.CRITICAL + 1):
    """Raise distributed's loggers ``names`` to ``level`` inside the block: by default silence
    them while a client that lost its scheduler is closed (its reconnection, cut short, logs a
    traceback; :class:`SchedulerLost` says what happened)."""
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(level)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _run_dask(pending, compute, on_done, on_failed, client, address):
    """Members as Dask tasks. The one retry is resubmitted here rather than by Dask's
    ``retries=1``, so that the first failure is reported (logged) as on the serial path; a
    worker lost mid-task is rescheduled by Dask itself (``allowed-failures``). A scheduler
    lost raises :class:`_Lost`; no worker for :data:`NO_WORKER_TIMEOUT` s is warned about."""
    futures = {}
    for index, member, key in pending:
        f = client.submit(compute, member, 1, key=f"sweep-member-{index}-{key}", pure=False)
        futures[f] = (index, member, key, 0)
    stop = threading.Event()
    watcher = threading.Thread(
        target=_watch_workers,
        args=(client, address, float(NO_WORKER_TIMEOUT), stop),
        name="granulargas-sweep-workers",
        daemon=True,
    )
    watcher.start()
    try:
        _collect(futures, compute, on_done, on_failed, client, address)
    finally:
        stop.set()
        watcher.join(timeout=2.0)


def _collect(futures, compute, on_done, on_failed, client, address):
    from distributed import as_completed

    done = as_completed(futures)
    for f in done:
        index, member, key, attempt = futures.pop(f)
        if f.status == "finished":
            on_done(index, member, f.result())
        elif f.status == "error" and attempt == 0:
            exc = f.exception()
            log.warning(
                "sweep member %s failed (%s: %s); retrying once",
                label(member),
                type(exc).__name__,
                exc,
            )
            g = client.submit(
                compute, member, 1, key=f"sweep-member-{index}-{key}-retry", pure=False
            )
            futures[g] = (index, member, key, 1)
            done.add(g)
        elif f.status == "error":
            on_failed(index, member, f.exception())
        elif f.status == "lost" and not _connection_lost(client, f):
            # its worker died after the member had finished, before its result was fetched:
            # the scheduler recomputes it elsewhere, so it is waited for again, not failed
            futures[f] = (index, member, key, attempt)
            done.add(f)
            continue
        elif _connection_lost(client, f):
            raise _Lost(address)
        else:
            on_failed(index, member, RuntimeError(f"the task was {f.status}"))
        f.release()


def _address(client) -> str:
    """The address of a client's scheduler, for messages."""
    return str(getattr(getattr(client, "scheduler", None), "address", None) or client)


def _client(scheduler, security, n_workers):
    """(client, cluster or None) for the given scheduler: a ``LocalCluster`` of processes with
    one thread each when None, else an address (``tls://`` uses ``security``, or Dask's config
    when that is None)."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        workers = n_workers or os.cpu_count() or 1
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        return Client(cluster), cluster
    return Client(scheduler, security=security, timeout="30s"), None


def run(
    config_or_path,
    out,
    *,
    scheduler=None,
    security=None,
    n_workers=None,
    progress=None,
    compute=None,
    overwrite=False,
):
    """Run a sweep and return the merged ``xarray.Dataset`` (also written to ``out``).

    Parameters
    ----------
    config_or_path : dict or path
        The sweep config (:mod:`granulargas.sweep`; validated before any work starts).
    out : path
        The merged netCDF file, written atomically; finished members go to ``OUT.parts/``
        and are not recomputed by a rerun. Its folder must exist. An existing file is
        replaced only when it is a result of this sweep or of one whose members are all
        members of this one (a rerun, a resume, an extended grid), or with ``overwrite``.
    scheduler : None, "serial", an address or a ``distributed.Client``
        None: the config's ``dask.scheduler`` if any, else a ``LocalCluster`` on this machine
        (``n_workers`` worker processes, default the config's ``dask.workers`` or the number of
        cores, one thread each). "serial": in this process, one member after another. An
        address (``tcp://``, ``tls://``) connects to a running scheduler; the workers must be
        able to import granulargas (the parts are written here, by this process).
    security : distributed.security.Security or None
        For a ``tls://`` address. None: from the config's ``dask.tls_*`` files when given
        (:func:`security_from_files`), else Dask's config ``distributed.comm.tls.*``.
    progress : bool or None
        A progress bar over members (None: only on a terminal).
    compute : callable ``(member, threads) -> xarray.Dataset`` or None
        What runs a member (default :func:`compute_member`); it must be importable on the
        workers. For tests and other engines.
    overwrite : bool
        Replace an existing ``out`` that is not a result of this sweep.

    Returns
    -------
    xarray.Dataset with dims (engine, delta or epsilon, n, phi, seed, t[, c]) and the
    attributes ``sweep_config`` (JSON), ``members``, ``members_finished``, ``members_failed``,
    ``failures`` (JSON list), version and git revision; the variables keep their units, and
    the members' attributes are attributes (when all members share them) or variables on the
    grid axes (``g2``, ``length_unit_sigma``, ``wall_seconds``, ... where they differ).

    Raises
    ------
    SweepError
        When members failed twice; the merged file is written first (NaN for them).
    ValueError
        An invalid config or scheduler, before any work.
    OSError
        ``out`` cannot be written or is not to be replaced (see ``out``), before any work:
        ``FileNotFoundError`` (its folder is missing), ``FileExistsError``,
        ``IsADirectoryError``, ``NotADirectoryError``, ``PermissionError``.
    SchedulerLost
        The Dask scheduler went away; the finished members are kept in ``OUT.parts``, no
        merged file is written, and a rerun resumes.
    RuntimeError
        Another sweep is running to the same ``out`` (it holds ``OUT.parts/.lock``).
    """
    cfg = as_config(config_or_path)
    compute = compute_member if compute is None else compute
    out = Path(out)
    scheduler, security, n_workers = _scheduler_options(cfg["dask"], scheduler, security, n_workers)
    member_list = members(cfg)
    keys = [member_key(m) for m in member_list]
    check_out(out, cfg, overwrite)
    parts = parts_folder(out)
    parts.mkdir(exist_ok=True)
    with exclusive(parts, out):
        clear_stale(parts)
        tally = _Tally(parts, member_list, keys)
        _execute(tally, scheduler, security, n_workers, compute, progress)
        return _write_merged(cfg, tally, out)


def _scheduler_options(dask_cfg, scheduler, security, n_workers):
    """``(scheduler, security, n_workers)`` of :func:`run`, each from the config's ``[dask]``
    table where not given, checked before any work."""
    if scheduler is None:
        scheduler = dask_cfg.get("scheduler")
    is_client = hasattr(scheduler, "submit")  # a distributed.Client
    if not (scheduler is None or scheduler == "serial" or is_client):
        if not isinstance(scheduler, str) or "://" not in scheduler:
            raise ValueError(
                f"scheduler = {scheduler!r} is not allowed; allowed: None (a LocalCluster), "
                "'serial', a distributed.Client, or an address such as tls://host:8786"
            )
    if security is None:
        security = security_from_files(
            dask_cfg.get("tls_ca_file"), dask_cfg.get("tls_cert"), dask_cfg.get("tls_key")
        )
    n_workers = n_workers if n_workers is not None else dask_cfg.get("workers")
    if n_workers is not None:
        n_workers = checks.integer("n_workers", n_workers, low=1, high=4096)
    return scheduler, security, n_workers


class _Tally:
    """The members of a run and what became of them: each one's Dataset (read from its part
    in ``parts``; None until it is finished) and the failures. :meth:`done` and
    :meth:`failed` are the callbacks of the serial and the Dask path; ``bar`` the progress
    bar they advance."""

    def __init__(self, parts: Path, member_list, keys):
        self.parts = parts
        self.members = member_list
        self.keys = keys
        self.datasets = [read_part(parts / f"{k}.nc", k) for k in keys]
        self.failures: list[dict] = []
        self.bar = None

    def pending(self) -> list[tuple]:
        """``(index, member, key)`` of every member without a finished part."""
        return [
            (i, m, k)
            for i, (m, k) in enumerate(zip(self.members, self.keys, strict=True))
            if self.datasets[i] is None
        ]

    def done(self, index, member, ds) -> None:
        """Member ``index`` finished: its part is written, and read back as its result."""
        path = self.parts / f"{self.keys[index]}.nc"
        write_part(ds, path, member, self.keys[index])
        self.datasets[index] = read_part(path, self.keys[index])
        self.bar.update(1)

    def failed(self, index, member, exc) -> None:
        """Member ``index`` failed after its retry: logged and recorded."""
        error = f"{type(exc).__name__}: {exc}"
        log.error("sweep member %d (%s) failed after a retry: %s", index, label(member), error)
        self.failures.append({"index": index, "member": label(member), "error": error})
        self.bar.update(1)


def _execute(tally, scheduler, security, n_workers, compute, progress) -> None:
    """Run the members of ``tally`` without a part on ``scheduler`` (see :func:`run`), with a
    progress bar; a lost scheduler raises :class:`SchedulerLost`."""
    pending = tally.pending()
    total = len(tally.members)
    tally.bar = _progress_bar(progress, total, total - len(pending))
    try:
        if not pending:
            pass
        elif scheduler == "serial":
            _run_serial(pending, compute, tally.done, tally.failed)
        elif hasattr(scheduler, "submit"):  # a distributed.Client
            _run_dask(pending, compute, tally.done, tally.failed, scheduler, _address(scheduler))
        else:
            _run_on_own_client(pending, compute, tally, scheduler, security, n_workers)
    except _Lost as lost:
        finished = sum(ds is not None for ds in tally.datasets)
        raise SchedulerLost(
            f"the Dask scheduler at {lost.address} was lost; {finished} of {total} "
            f"members finished, kept in {tally.parts}; rerun to resume"
        ) from None
    finally:
        tally.bar.close()


def _run_on_own_client(pending, compute, tally, scheduler, security, n_workers) -> None:
    """The Dask path on a client of this run's own (:func:`_client`: a ``LocalCluster`` or a
    scheduler's address), closed (with its cluster) when the run ends."""
    client, cluster = _client(scheduler, security, n_workers)
    address = scheduler or _address(client)
    lost = False
    try:
        # the moment its scheduler goes, the client's batched stream logs "Batched Comm
        # Closed" with a traceback (INFO), before _run_dask sees the loss; SchedulerLost
        # says it once
        with _quiet_distributed(("distributed.batched",), logging.WARNING):
            _run_dask(pending, compute, tally.done, tally.failed, client, address)
    except _Lost:
        lost = True
        raise
    finally:
        with _quiet_distributed() if lost else contextlib.nullcontext():
            client.close()
        if cluster is not None:
            cluster.close()


def _write_merged(cfg, tally, out: Path):
    """Merge the members of ``tally`` (:func:`granulargas.sweep.merge.merge`), write the result
    to ``out`` and return it; raise :class:`SweepError` after writing when members failed."""
    failures = tally.failures
    failures.sort(key=lambda f: f["index"])
    member_list = tally.members
    merged = merge(cfg, member_list, tally.datasets, failures)
    io.write_netcdf(merged, out)
    if failures:
        lines = [f"member {f['index']} ({f['member']}): {f['error']}" for f in failures]
        raise SweepError(
            f"{len(failures)} of {len(member_list)} sweep members failed after a retry; "
            f"{out} records them (attribute 'failures', NaN entries):\n  " + "\n  ".join(lines),
            failures,
            merged,
            out,
        )
    return merged
