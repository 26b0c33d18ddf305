"""The ``granulargas`` command. Subcommands: ``restitution``, ``kinetics``, ``dsmc``, ``edmd``,
``sweep``, ``bench``, ``validate``, ``reproduce``.

The parser (:func:`build_parser`), :func:`main` and the commands but the runs are here; the
rest in its modules:

* :mod:`.options`: the argument types and the options of a restitution law, shared;
* :mod:`.runs`: the simulation commands ``dsmc`` and ``edmd``;
* :mod:`.mixtures`: ``--mixture FILE`` (a TOML ``[mixture]`` table) for ``dsmc``, ``edmd`` and
  ``kinetics``.
"""

from __future__ import annotations

import argparse
import json
import logging
import shlex
import sys

import numpy as np

from granulargas import bench, checks, contact, io, restitution
from granulargas.cli import mixtures, runs
from granulargas.cli.options import (
    KINETICS_MAX_TIMES,
    count,
    floats,
    kinetics_times,
    law_arguments,
    model_from_args,
    progress_argument,
)
from granulargas.cli.runs import cmd_dsmc, cmd_edmd

#: The law and the drive of the command line (:func:`granulargas.cli.options.model_from_args`,
#: :func:`granulargas.cli.runs.drive_from_args`) by their former names.
_model_from_args = model_from_args
_drive_from_args = runs.drive_from_args


MATERIAL_FLAGS = ("young", "poisson", "eta1", "eta2", "density", "radius", "radius2")


def _restitution_rows(args) -> tuple[list[dict], dict]:
    given = [n for n in MATERIAL_FLAGS if getattr(args, n) is not None]
    if given and args.young is None:
        raise ValueError(
            "material flags (" + ", ".join("--" + n for n in given) + ") need --young as well"
        )
    if given and args.beta:
        raise ValueError("give either --beta or the material with --v, not both")
    if given:
        missing = [
            n for n in ("poisson", "eta1", "eta2", "density", "radius") if getattr(args, n) is None
        ]
        if missing:
            raise ValueError("with --young also give " + ", ".join("--" + m for m in missing))
        mat = contact.Material(args.young, args.poisson, args.eta1, args.eta2, args.density)
        con = contact.Contact(mat, args.radius, args.radius2)
        v = np.asarray(args.v if args.v else [0.01, 0.1, 1.0, 10.0])
        beta = np.atleast_1d(con.beta(v))
        meta = {
            "A": con.A,
            "kappa": con.kappa,
            "R_eff": con.R_eff,
            "m_eff": con.m_eff,
            "rho": con.rho,
        }
    else:
        if args.v:
            raise ValueError("--v needs the material (--young, --poisson, ...); or give --beta")
        beta = np.asarray(args.beta if args.beta else [1e-3, 0.01, 0.1, 0.3, 1.0, 3.0, 10.0])
        v = None
        meta = {}
    beta = np.atleast_1d(checks.array("beta", beta))
    cols = {
        "series": restitution.epsilon(beta, "series"),
        "pade": restitution.epsilon(beta, "pade"),
        "exact_force": restitution.epsilon(beta, "exact", "force"),
        "exact_overlap": restitution.epsilon(beta, "exact", "overlap"),
    }
    rows = []
    for i, b in enumerate(beta):
        row = {"v_imp": float(v[i])} if v is not None else {}
        row["beta"] = float(b)
        row.update({k: float(c[i]) for k, c in cols.items()})
        rows.append(row)
    return rows, meta


def cmd_restitution(args) -> int:
    rows, meta = _restitution_rows(args)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from granulargas.analysis import plotting

        fig, ax = plt.subplots(figsize=(5.5, 4))
        b = np.array([r["beta"] for r in rows])
        lo, hi = max(min(b.min(), 1e-4), 1e-8), max(b.max(), 1.0)
        plotting.plot_restitution(beta=np.logspace(np.log10(lo), np.log10(hi), 300), ax=ax)
        ax.plot(b, [r["exact_force"] for r in rows], "ko", ms=4, label="the given β (exact)")
        plotting.legend(ax)  # the curves' labels and the markers' entry
        fig.savefig(args.plot, dpi=150, bbox_inches="tight")
        plt.close(fig)
    if args.json:
        print(json.dumps({"rows": rows, **meta, **io.provenance()}, indent=2))
    else:
        for k, val in meta.items():
            print(f"{k} = {val:.6g}")
        keys = list(rows[0])
        print("  ".join(f"{k:>14}" for k in keys))
        for r in rows:
            print("  ".join(f"{r[k]:>14.10g}" for k in keys))
    if args.plot:  # last, after the table; stdout stays JSON with --json
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _kinetics_request(args):
    """The solve that ``granulargas kinetics`` asks for, every argument checked before any
    work: (keyword arguments of :func:`kinetics.solve` without ``t``, the output times)."""
    from granulargas.theory import kinetics

    t = kinetics_times(args, kinetics.T_MAX)
    by_law = (
        args.law is not None
        or args.law_file is not None
        or any(getattr(args, name) is not None for name in ("v_c", "exponent", "v_y", "outside"))
    )
    if by_law or args.epsilon is not None:
        if args.model is not None:
            raise ValueError("--model applies to --delta alone; a --law is solved as it is")
        request = {"law": model_from_args(args), "order": args.order}
    else:
        if args.delta is None:
            raise ValueError(
                "give --delta (viscoelastic), --epsilon (constant), or --law with its "
                "parameters or --law-file"
            )
        if args.order != 2 and (args.model or "paper") == "paper":
            raise ValueError("--order 3 or more needs --model full (or --epsilon, --law)")
        request = {"delta": args.delta, "model": args.model or "paper",
                   "end": args.end or "force", "order": args.order}  # fmt: skip
    # (solve checks the model's parameters before any work)
    return request, t


def cmd_kinetics(args) -> int:
    from granulargas.theory import kinetics

    if args.mixture is not None:
        return mixtures.cmd_kinetics(args)
    request, t = _kinetics_request(args)
    law = request.pop("law", None)
    sol = kinetics.solve(t=t, **request) if law is None else kinetics.solve(law, t, **request)
    feats = kinetics.a2_features(sol.t, sol.a2)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from granulargas.analysis import plotting

        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        if law is not None:
            label = law.label()
        else:
            label = f"δ = {args.delta}, model = {args.model or 'paper'}"
        plotting.plot_u(sol, ax=axes[0], logx=True, label=label)
        plotting.plot_a2(sol, ax=axes[1], logx=True, label=label)
        for te, ae, _ in feats.extrema:
            axes[1].plot([te], [ae], "ko", ms=4)
        plotting.legend(axes[0])
        extremum = plotting.style_handle("extremum of a2", color="k", marker="o", ms=4, ls="")
        plotting.legend(axes[1], *([extremum] if feats.extrema else []))
        fig.savefig(args.plot, dpi=150, bbox_inches="tight")
        plt.close(fig)
        # stdout stays JSON with --json
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    if args.json:
        ds = sol.to_dataset()
        out = {
            "attrs": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in ds.attrs.items()},
            "t": sol.t.tolist(),
            "u": sol.u.tolist(),
            "a2": sol.a2.tolist(),
            **{f"a{k}": sol.coefficient(k).tolist() for k in range(3, sol.order + 1)},
            "collisions_per_particle": sol.collisions_per_particle.tolist(),
            "extrema": [list(e) for e in feats.extrema],
            "sign_changes": list(feats.sign_changes),
        }
        print(json.dumps(out))
    elif not args.plot:
        ks = range(2, sol.order + 1)
        print(f"{'t':>12}  {'u':>14}  " + "  ".join(f"{f'a{k}':>14}" for k in ks) + "  collisions")
        step = max(1, len(sol.t) // 25)
        for i in range(0, len(sol.t), step):
            coeffs = "  ".join(f"{sol.coefficient(k)[i]:14.6e}" for k in ks)
            print(
                f"{sol.t[i]:12.5g}  {sol.u[i]:14.8g}  {coeffs}  "
                f"{sol.collisions_per_particle[i]:12.6g}"
            )
        for te, ae, kind in feats.extrema:
            print(f"a2 {kind} at t = {te:.5g}: {ae:.6g}")
    return 0


def cmd_sweep(args) -> int:
    from pathlib import Path

    from granulargas import sweep

    cfg = sweep.load_config(args.config)
    out = Path(args.out or cfg.get("out") or Path(args.config).with_suffix(".nc"))
    dask_cfg = cfg["dask"]
    security = sweep.security_from_files(
        args.tls_ca_file or dask_cfg.get("tls_ca_file"),
        args.tls_cert or dask_cfg.get("tls_cert"),
        args.tls_key or dask_cfg.get("tls_key"),
    )
    scheduler = args.scheduler or dask_cfg.get("scheduler")
    if args.workers is not None and scheduler not in (None, "serial"):
        raise ValueError("--workers applies to the local cluster, not to --scheduler ADDRESS")
    ds = sweep.run(
        cfg,
        out,
        scheduler=scheduler,
        security=security,
        n_workers=args.workers,
        progress=args.progress,
        overwrite=args.overwrite,
    )
    print(f"wrote {out}: {ds.attrs['members']} members, parts in {sweep.parts_folder(out)}")
    return 0


def cmd_bench(args) -> int:
    if args.what == "edmd":
        cases = args.case or list(bench.EDMD_CASES)
        if args.drive and not args.case:
            cases = [c for c in cases if c != "elastic"]  # an elastic gas needs no drive
        ns = args.scaling if args.scaling else [args.n or bench.EDMD_REFERENCE["n"]]
        for n in ns:
            initial = bench.clustered_state(n) if args.state == "clustered" else None
            for case in cases:
                r = bench.edmd(case=case, n=n, initial=initial, **bench.edmd_options(args))
                if args.json:
                    # one JSON object per case and line
                    print(json.dumps(r), flush=True)
                else:
                    print(
                        f"{case:>12} {args.state} N = {r['n_particles']:>8d}: "
                        f"{r['collisions_per_second']:.3e} collisions/s (1 core), "
                        f"{r['events_per_collision']:.2f} events/collision, "
                        f"{r['bytes_per_particle']:.0f} bytes/particle",
                        flush=True,
                    )
                    for line in bench.summaries(r):
                        print(line, flush=True)
        return 0
    if args.what == "dsmc":
        ns = args.scaling if args.scaling else [args.n or 1_000_000]
        own = {"law": args.law, "drive": args.drive, "mixture": args.mixture}
        results = [bench.dsmc(n=n, threads=args.threads, **own) for n in ns]
        if args.json:
            print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
        else:
            for r in results:
                print(
                    f"N = {r['n_particles']:>9d}: {r['collisions_per_second']:.3e} collisions/s, "
                    f"{r['ns_per_collision_core']:.0f} ns per collision and core, acceptance "
                    f"{r['acceptance']:.3f}, {r['bytes_per_particle']:.0f} bytes/particle"
                )
                for line in bench.summaries(r):
                    print(line)
        return 0
    if args.what == "kinetics":
        result = bench.kinetics()
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            for r in result["runs"]:
                print(f"{r['model']:>6} delta = {r['delta']:<7g} {r['seconds']:.3f} s")
        return 0
    if args.what == "restitution":
        result = bench.restitution(n=args.n or 10_000_000)
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            print(f"fast table : {result['evaluations_per_second']:.3e} evaluations/s (1 core)")
            print(f"model      : {result['model_evaluations_per_second']:.3e} evaluations/s")
            print(f"integrator : {result['integrator_evaluations_per_second']:.3e} evaluations/s")
    return 0


def cmd_validate(args) -> int:
    from granulargas.report import validation_clustering, validation_doc, validation_laws

    report = {
        "dsmc": validation_doc.report_dsmc,
        "edmd": validation_doc.report_edmd,
        "clustering": validation_clustering.report_clustering,
        "laws": validation_laws.report_laws,
    }[args.what]
    # only the clustering runs are kept (OUT/cache) and reused
    kwargs = {"fresh": args.fresh} if args.what == "clustering" else {}
    path = report(args.out, args.scale, **kwargs)
    print(path.read_text())
    print(f"wrote {path} and the figures beside it")
    return 0


def cmd_reproduce(args) -> int:
    from granulargas.report import reproduce

    only = None
    if args.only:
        only = [p.strip() for chunk in args.only for p in chunk.split(",") if p.strip()]
    path = reproduce(
        args.out, scale=args.scale, only=only, fresh=args.fresh, progress=args.progress
    )
    print(f"wrote {path} and report.md, figures/, data/ beside it")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="granulargas",
        description="Granular gases of viscoelastic particles (Brilliantov & Pöschel 2000).",
    )
    p.add_argument("--version", action="version", version=f"granulargas {io.version()}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser(
        "restitution",
        help="table of ε(v) or ε(β), all methods side by side",
        description="Coefficient of normal restitution by series, Padé and exact integration. "
        "Give --beta values, or the material (--young ... --radius) and --v velocities.",
    )
    r.add_argument("--beta", type=floats, help="comma-separated β = A κ^{2/5} v^{1/5} values")
    r.add_argument("--v", type=floats, help="comma-separated impact velocities [m/s]")
    r.add_argument("--young", type=float, help="Young's modulus Y [Pa]")
    r.add_argument("--poisson", type=float, help="Poisson ratio ν in (-1, 0.5), not 0")
    r.add_argument("--eta1", type=float, help="viscous constant η1 [Pa s]")
    r.add_argument("--eta2", type=float, help="viscous constant η2 [Pa s]")
    r.add_argument("--density", type=float, help="density [kg/m^3]")
    r.add_argument("--radius", type=float, help="radius of sphere 1 [m]")
    r.add_argument("--radius2", type=float, help="radius of sphere 2 [m] (default: --radius)")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.add_argument("--plot", metavar="FILE", help="write a figure (png, pdf, svg)")
    r.set_defaults(func=cmd_restitution)

    k = sub.add_parser(
        "kinetics",
        help="u(t), a2(t) of the homogeneous cooling state",
        description="Solve the kinetic equations for u(t) = T/T0 and a2(t); time in tau_c(0).",
    )
    law_arguments(k, method_end=False)
    mixtures.add_argument(k)
    k.add_argument("--t-max", type=float, default=1e6, help="last time (default 1e6)")
    k.add_argument("--n", type=count, default=200, help="number of log-spaced times")
    k.add_argument(
        "--model",
        choices=["paper", "full"],
        default=None,
        help="paper: second-order tables; full: exact epsilon (default paper)",
    )
    k.add_argument(
        "--end",
        choices=["force", "overlap"],
        default=None,
        help="collision end condition of the exact epsilon (model full; default force)",
    )
    k.add_argument(
        "--order",
        type=int,
        default=2,
        help="Sonine order: 2 (a2) to 5 (a2 ... a5); above 2 with --model full or --epsilon",
    )
    k.add_argument("--json", action="store_true", help="print JSON")
    k.add_argument("--plot", metavar="FILE", help="write a figure of u(t) and a2(t)")
    k.set_defaults(func=cmd_kinetics)

    b = sub.add_parser("bench", help="benchmarks", description="Throughput benchmarks.")
    b.add_argument(
        "what", choices=["restitution", "kinetics", "dsmc", "edmd"], help="what to benchmark"
    )
    b.add_argument("--json", action="store_true", help="print JSON")
    b.add_argument(
        "--n",
        type=count,
        default=None,
        help="restitution: evaluations (default 1e7); dsmc: particles (default 1e6)",
    )
    b.add_argument(
        "--scaling",
        type=lambda x: [count(v) for v in x.split(",")],
        help="dsmc: comma-separated particle numbers, e.g. 1e4,1e5,1e6,1e7",
    )
    b.add_argument("--threads", type=count, default=None, help="dsmc: threads (default all)")
    b.add_argument(
        "--case",
        action="append",
        choices=[*bench.EDMD_CASES, *bench.EDMD_TABLE_CASES],
        help="edmd: a case (repeatable; default the first three: elastic, eps = 0.9, delta = "
        "0.1; viscoelastic_table, viscoelastic_tabulated: delta = 0.1 through the core's table "
        "law)",
    )
    b.add_argument(
        "--law",
        choices=list(bench.BENCH_LAWS),
        default="viscoelastic",
        help="dsmc: delta = 0.1 built in (default), through the core's table law (table), or "
        "as a Tabulated law sampled from it (tabulated)",
    )
    b.add_argument(
        "--drive",
        action="store_true",
        help="dsmc, edmd: also time the gas under the white noise that holds it at u = 1, "
        "interleaved with the free run (edmd: not the elastic case)",
    )
    b.add_argument("--mixture", action="store_true", help=bench.MIXTURE_HELP)
    b.add_argument(
        "--state",
        choices=list(bench.EDMD_STATES),
        default="homogeneous",
        help="edmd: time an equilibrated gas (default) or a clustered one (constant eps = 0.5 "
        "run for 40 collisions per particle, restarted at T0 with the case's restitution)",
    )
    b.set_defaults(func=cmd_bench)

    runs.add_dsmc(sub)
    runs.add_edmd(sub)

    sw = sub.add_parser(
        "sweep",
        help="a grid of DSMC/EDMD runs on Dask, merged into one netCDF file",
        description="Run the members of the grid in CONFIG.toml (docs/sweep.md) as Dask tasks "
        "(a local cluster of one process per core by default) and merge them into one Dataset. "
        "Finished members are kept in OUT.parts/; a rerun skips them. A member that fails twice "
        "is recorded in the output (NaN) and the command exits with status 2.",
    )
    sw.add_argument("config", help="sweep config (TOML)")
    sw.add_argument("--out", help="output netCDF (default: the config's out, or CONFIG.nc)")
    sw.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing output that is not a result of this sweep (a rerun of the "
        "same sweep, or one with more grid values, replaces its own without it)",
    )
    sw.add_argument(
        "--scheduler", help="'serial', or a Dask scheduler address (tcp://, tls://HOST:PORT)"
    )
    sw.add_argument("--workers", type=count, help="local cluster workers (default: cores)")
    sw.add_argument("--tls-ca-file", help="TLS: CA certificate (PEM)")
    sw.add_argument("--tls-cert", help="TLS: client certificate (PEM)")
    sw.add_argument("--tls-key", help="TLS: client key (PEM; omit when in --tls-cert)")
    progress_argument(sw)
    sw.set_defaults(func=cmd_sweep)

    v = sub.add_parser(
        "validate",
        help="simulation against theory (the runs behind docs/validation.md)",
        description="dsmc: constant ε (Haff's law and a2) and viscoelastic (u, a2, a3 against "
        "both kinetic models), written as figures, dsmc.json and dsmc.md. edmd: the elastic "
        "gas against Enskog and Carnahan-Starling; constant ε and viscoelastic u, a2 and "
        "<dr^2> against DSMC and the kinetic theory in the homogeneous regime; figures, "
        "edmd.json and edmd.md. clustering: the linear stability theory and EDMD in boxes "
        "around the critical size, and constant eps against the matched viscoelastic gas "
        "(the onset of vortices and clusters against N and T0/T); figures, clustering.json "
        "and clustering.md. laws: a power law and a table against the kinetic theory, EDMD "
        "against DSMC, a table sampled from the viscoelastic law; laws.json and laws.md.",
    )
    v.add_argument("what", choices=["dsmc", "edmd", "clustering", "laws"], help="what to validate")
    v.add_argument("--scale", choices=["small", "full"], default="small")
    v.add_argument("--out", default="validation", help="output folder (default validation)")
    v.add_argument(
        "--fresh",
        action="store_true",
        help="clustering: recompute the systems whose finished runs are kept in OUT/cache "
        "(a rerun reuses them otherwise)",
    )
    v.set_defaults(func=cmd_validate)

    rep = sub.add_parser(
        "reproduce",
        help="regenerate the paper's figures and tables, theory against simulation",
        description="Regenerate every figure and table of the paper and test them against "
        "DSMC and EDMD: writes report.html (self-contained), report.md, figures/, data/ "
        "(netCDF) and cache/ into --out. Finished simulations are reused from cache/ "
        "(content-addressed by parameters, version and code) unless --fresh.",
    )
    rep.add_argument("--out", default="reproduction", help="output folder (default reproduction)")
    rep.add_argument(
        "--scale",
        choices=["small", "default", "full"],
        default="default",
        help="simulation sizes: small (seconds), default (<= 10 min on 2 cores), full (hours)",
    )
    rep.add_argument(
        "--only",
        action="append",
        metavar="PARTS",
        help="comma-separated parts: restitution, kinetics, dsmc, edmd, sonine, clustering, laws, "
        "driven (default all)",
    )
    rep.add_argument("--fresh", action="store_true", help="recompute cached simulations")
    progress_argument(rep, "progress lines on stderr (default: on, also into a log)")
    rep.set_defaults(func=cmd_reproduce)
    return p


def _interrupted(args, argv) -> str:
    """What Ctrl-C leaves behind, and how to go on."""
    ckpt = getattr(args, "checkpoint_path", None)
    if ckpt is not None and ckpt.exists():
        again = [a for a in argv if a != "--resume"] + ["--resume"]
        return (
            f"interrupted; checkpoint saved to {ckpt}; resume with: granulargas {shlex.join(again)}"
        )
    if args.command == "sweep":
        return "interrupted; finished members are kept; rerun the same command to continue"
    if args.command == "reproduce":
        return (
            f"interrupted; finished simulations are kept in {args.out}/cache; rerun the same "
            "command to continue"
        )
    return "interrupted; nothing was saved"


def main(argv=None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv
    # what the drivers say (a resume, what it found) goes to stderr
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("granulargas: %(message)s"))
    logger = logging.getLogger("granulargas")
    logger.addHandler(handler)
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.INFO)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"granulargas: {_interrupted(args, argv)}", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError, OSError, MemoryError) as exc:
        print(f"granulargas: error: {exc}", file=sys.stderr)
        return 2
    finally:
        logger.removeHandler(handler)


__all__ = [
    "KINETICS_MAX_TIMES",
    "build_parser",
    "cmd_bench",
    "cmd_dsmc",
    "cmd_edmd",
    "cmd_kinetics",
    "cmd_reproduce",
    "cmd_restitution",
    "cmd_sweep",
    "cmd_validate",
    "main",
]
