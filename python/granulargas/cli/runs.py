"""The simulation commands ``dsmc`` and ``edmd``: their options (:func:`run_arguments`,
:func:`add_dsmc`, :func:`add_edmd`), the time grid and output paths checked before any work
(:func:`times_and_checkpoint`), the drive and the initial state of the command line, the run
and its netCDF file (:func:`write_run`); a mixture (``--mixture``) goes to
:mod:`granulargas.cli.mixtures`."""

from __future__ import annotations

import math
import shlex

from granulargas import checks
from granulargas.cli import mixtures
from granulargas.cli.options import count, law_arguments, model_from_args, progress_argument

#: The first log-spaced time of a run (τ_c(0)) where ``--t-min`` is not given.
DEFAULT_T_MIN = 0.01


def times_and_checkpoint(args):
    """The time grid and the output paths of a run, every path checked before any work:
    ``--out`` and ``--snapshots`` are not replaced without ``--overwrite`` (a resumed run
    continues its own snapshots file), and a checkpoint is continued only with ``--resume``
    and never replaced. ``--t-min`` must lie below
    ``--t-max``; left out, it is 0.01 or t_max/10, whichever is smaller."""
    from granulargas.engines import dsmc

    if not (math.isfinite(args.t_max) and args.t_max > 0):
        raise ValueError(f"--t-max = {args.t_max} is out of range; allowed: (0, inf)")
    t_min = args.t_min
    if t_min is None:
        t_min = min(DEFAULT_T_MIN, args.t_max / 10)
    elif args.n_times > 1 and not (math.isfinite(t_min) and 0 < t_min < args.t_max):
        raise ValueError(
            f"--t-min = {t_min} is out of range; allowed: (0, --t-max = {args.t_max}), "
            "the first of the log-spaced times after t = 0"
        )
    times = dsmc.log_times(args.t_max, args.n_times, t_min=t_min)
    out = checks.output_path("--out", args.out, overwrite=args.overwrite)
    ckpt = out.with_name(out.name + ".ckpt") if not args.checkpoint else args.checkpoint
    ckpt = checks.output_path("--checkpoint", ckpt)
    if ckpt.exists() and not args.resume:
        # a checkpoint may hold hours of a run: --overwrite replaces results, never it
        raise ValueError(
            f"checkpoint {ckpt} exists: pass --resume to continue it, or remove it "
            "(--overwrite replaces --out and --snapshots, not a checkpoint)"
        )
    if getattr(args, "snapshots", None):
        resuming = args.resume and ckpt.exists()
        checks.output_path("--snapshots", args.snapshots, overwrite=args.overwrite or resuming)
    args.checkpoint_path = ckpt  # for the message on Ctrl-C
    return times, out, ckpt


def write_run(ds, out, ckpt, argv) -> None:
    """Write a run's Dataset ``ds`` to ``out`` (netCDF) with the command line ``argv`` as its
    CF ``history``, remove its checkpoint ``ckpt``, and say what the last time holds (the
    species' temperatures too, for a mixture)."""
    import datetime

    from granulargas import io

    # CF history: when, and the command line that made the file
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    ds.attrs["history"] = f"{now}: granulargas {shlex.join(argv)}"
    io.write_netcdf(ds, out)
    ckpt.unlink(missing_ok=True)
    last = ds.isel(t=-1)
    print(
        f"wrote {out}: t = {float(last.t):.6g}, u = {float(last.u):.6g}, "
        f"a2 = {float(last.a2):.5g}, collisions/particle = "
        f"{float(last.collisions_per_particle):.6g}{mixtures.summary(ds)}, "
        f"{ds.attrs['wall_seconds']:.1f} s"
    )


def simulate_run(simulate, *positional, **options):
    """``simulate(*positional, **options)``, a checkpoint of another run refused in the
    command line's words (the API's names ``resume=False``)."""
    from granulargas.engines import driver

    try:
        return simulate(*positional, **options)
    except driver.CheckpointMismatch as exc:
        remedy = (
            "--resume continues only the run that wrote it: remove it, or give this run "
            "another --checkpoint (--overwrite replaces results, not a checkpoint)"
        )
        raise driver.CheckpointMismatch(exc.path, remedy) from None


#: The options of each drive (``--drive``): option → the drive's parameter.
DRIVE_OPTIONS = {"--strength": "strength", "--friction": "friction",
                  "--bath-temperature": "bath_temperature"}  # fmt: skip


def drive_arguments(p) -> None:
    """The options that choose a forcing (``dsmc``, ``edmd``)."""
    from granulargas import forcing

    p.add_argument(
        "--drive",
        choices=forcing.kinds(free=False),
        help="a forcing that keeps the gas hot (default: none, free cooling): white-noise "
        "with --strength, or langevin with --friction and --bath-temperature",
    )
    p.add_argument("--strength", type=float, help="white-noise: xi0^2, (T0/m)/tau_c(0)")
    p.add_argument("--friction", type=float, help="langevin: gamma, 1/tau_c(0)")
    p.add_argument("--bath-temperature", type=float, help="langevin: T_b/T0")


def drive_from_args(args):
    """The drive of the command line (None: free cooling); an option the drive does not take,
    or one it needs and lacks, is refused naming it."""
    from granulargas import forcing

    given = {k: getattr(args, k) for k in DRIVE_OPTIONS.values() if getattr(args, k) is not None}
    option = {k: o for o, k in DRIVE_OPTIONS.items()}.__getitem__
    if args.drive is None:
        if given:
            raise ValueError(f"{', '.join(map(option, given))} needs --drive")
        return None
    return forcing.build(args.drive, given, name=option, what=f"--drive {args.drive}")


def run_options(args, ckpt) -> dict:
    """The options of ``simulate`` that the ``dsmc`` and ``edmd`` commands share."""
    from granulargas.engines import driver

    drive = drive_from_args(args)
    state = driver.initial_state(args.initial, a2=args.a2, a3=args.a3, u=args.u0,
                                 path=args.initial_file, names=INITIAL_NAMES)  # fmt: skip
    return {
        **({} if drive is None else {"drive": drive}),
        **({} if state is None else {"initial": state}),
        "seed": args.seed,
        "ensemble": args.ensemble,
        "checkpoint": ckpt,
        "resume": args.resume,
        "checkpoint_every": args.checkpoint_every,
        "progress": args.progress,
    }


#: The options of the initial state, by the parameters of ``driver.initial_state``.
INITIAL_NAMES = {"kind": "--initial", "a2": "--a2", "a3": "--a3", "u": "--u0",
                  "path": "--initial-file"}  # fmt: skip


def cmd_dsmc(args) -> int:
    """``granulargas dsmc``: a DSMC run of the law, or of ``--mixture``, written as netCDF."""
    from granulargas.engines import dsmc

    mixture = mixtures.for_run(args)
    model = model_from_args(args) if mixture is None else None
    times, out, ckpt = times_and_checkpoint(args)
    ds = simulate_run(
        dsmc.simulate,
        args.n,
        model,
        times,
        packing_fraction=args.phi,
        threads=args.threads,
        **run_options(args, ckpt),
        **({} if mixture is None else {"mixture": mixture}),
    )
    write_run(ds, out, ckpt, args.argv)
    return 0


def cmd_edmd(args) -> int:
    """``granulargas edmd``: an EDMD run of the law, or of ``--mixture``, written as netCDF."""
    from granulargas.engines import edmd

    mixture = mixtures.for_run(args)
    model = model_from_args(args) if mixture is None else None
    times, out, ckpt = times_and_checkpoint(args)
    ds = simulate_run(
        edmd.simulate,
        args.n,
        args.phi,
        model,
        times,
        snapshots=args.snapshots,
        snapshot_every=args.snapshot_every,
        tc=args.tc,
        **({} if args.kick_interval is None else {"kick_interval": args.kick_interval}),
        **({"structure": True} if args.structure else {}),
        **run_options(args, ckpt),
        **({} if mixture is None else {"mixture": mixture}),
    )
    write_run(ds, out, ckpt, args.argv)
    return 0


def run_arguments(p) -> None:
    """The arguments of a simulation run shared by ``dsmc`` and ``edmd``: the restitution
    law, particles, time grid, seed, ensemble, output, checkpoint, progress and the initial
    state (:data:`INITIAL_NAMES`), or a mixture (``--mixture``) instead of the law."""
    law_arguments(p)
    mixtures.add_argument(p)
    drive_arguments(p)
    p.add_argument("--n", type=count, default=100_000, help="particles (default 1e5)")
    p.add_argument("--t-max", type=float, default=1e4, help="last time, tau_c(0) (default 1e4)")
    p.add_argument(
        "--t-min",
        type=float,
        help=f"first time > 0, below --t-max (default {DEFAULT_T_MIN} or t_max/10 if smaller)",
    )
    p.add_argument("--n-times", type=count, default=60, help="log-spaced times (default 60)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--ensemble", type=count, default=1, help="independent runs (default 1)")
    p.add_argument("--out", required=True, help="output netCDF file")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing --out (and --snapshots); a checkpoint is never replaced",
    )
    p.add_argument("--checkpoint", help="checkpoint path (default OUT.ckpt)")
    p.add_argument(
        "--checkpoint-every", type=float, default=60.0, help="seconds between checkpoints (60)"
    )
    progress_argument(p)
    p.add_argument("--initial", choices=["maxwellian", "sonine"],
                   help="the initial state (default: Maxwellian at T0)")  # fmt: skip
    p.add_argument("--initial-file", help="initial velocities: an (N, 3) .npy, or a checkpoint")
    p.add_argument("--a2", type=float, help="sonine: a2 of the initial state")
    p.add_argument("--a3", type=float, help="sonine: a3 of the initial state (default 0)")
    p.add_argument("--u0", type=float, help="initial T/T0 (default 1, or the file's own)")


def add_dsmc(sub) -> None:
    """The ``dsmc`` subcommand of the parser's subparsers ``sub``."""
    d = sub.add_parser(
        "dsmc",
        help="DSMC of the homogeneous cooling state",
        description="Simulate the cooling gas by DSMC on a log-spaced time grid and write "
        "an xarray Dataset as netCDF. A checkpoint OUT.ckpt is kept while running; rerun "
        "with --resume after an interruption.",
    )
    run_arguments(d)
    d.add_argument("--phi", type=float, default=0.1, help="packing fraction, for units (0.1)")
    d.add_argument("--threads", type=count, default=None, help="threads (default all)")
    d.set_defaults(func=cmd_dsmc)


def add_edmd(sub) -> None:
    """The ``edmd`` subcommand of the parser's subparsers ``sub``."""
    e = sub.add_parser(
        "edmd",
        help="event-driven molecular dynamics of viscoelastic hard spheres",
        description="Simulate N hard spheres in a periodic box by EDMD on a log-spaced time "
        "grid and write an xarray Dataset as netCDF. A checkpoint OUT.ckpt is kept while "
        "running; rerun with --resume after an interruption.",
    )
    run_arguments(e)
    e.add_argument("--phi", type=float, default=0.1, help="packing fraction (default 0.1)")
    e.add_argument("--tc", type=float, default=0.0, help="TC model time, tau_c(0) (default 0)")
    e.add_argument(
        "--kick-interval",
        type=float,
        default=None,
        help="with --drive: the interval of the drive's kicks, tau_c(0) (default: a quarter of "
        "the mean free time at the current temperature, shorter where the drive is strong)",
    )
    e.add_argument(
        "--snapshots",
        help="GSD file with a frame at the output times (member 0); 88 bytes a particle a "
        "frame: 8.8 MB a frame at --n 1e5",
    )
    e.add_argument(
        "--snapshot-every",
        type=count,
        default=1,
        help="a frame at every K-th output time, and the last (default 1: all)",
    )
    e.add_argument(
        "--structure",
        action="store_true",
        help="observe the collective fields at every time: S(k), transverse and longitudinal "
        "flow energies, coarse grids, clusters (docs/clustering.md)",
    )
    e.set_defaults(func=cmd_edmd)
