"""``--mixture FILE``: a granular mixture (:class:`granulargas.mixture.Mixture`) for the
commands ``dsmc``, ``edmd`` and ``kinetics``, read from the ``[mixture]`` table of a TOML file
(:func:`read`; the form is :func:`granulargas.mixture.from_toml`'s, ``docs/mixtures.md``).

The mixture holds the restitution law of each pair of species, so that the options of a law
are refused beside it, naming them (:func:`refuse`), and so are those a mixture's run does not
take (a drive, an initial state other than the engine's Maxwellian of each species). A run
(:func:`for_run`) adds ``mixture=`` to the engine's ``simulate``, whose Dataset then has the
per-species variables (``u_species``, ``a2_species``, ...); ``kinetics`` (:func:`cmd_kinetics`)
prints or writes T_i(t)/T0 and T_i/T of the Maxwellian theory
(:func:`granulargas.theory.mixture.solve`) and, for constant laws, the scaling state's T_i/T
(:func:`granulargas.theory.mixture.temperature_ratios`).
"""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

from granulargas import io
from granulargas.cli.options import LAW_OPTIONS, kinetics_times

#: The help of ``--mixture``.
HELP = (
    "a granular mixture: a TOML file with a [mixture] table of species and their pairs' "
    "restitution laws (docs/mixtures.md); the laws' options are not given with it"
)
#: The options of a law (option → its argument's name), which the mixture replaces.
LAW_FLAGS = {"--law": "law", "--law-file": "law_file", **LAW_OPTIONS}
#: What a mixture's run does not take, with why: option → (its argument's name, reason).
RUN_FLAGS = {
    **{o: (d, "a driven mixture is not supported yet (free cooling only)") for o, d in
       (("--drive", "drive"), ("--strength", "strength"), ("--friction", "friction"),
        ("--bath-temperature", "bath_temperature"))},
    **{o: (d, "a mixture starts from the engine's Maxwellian of each species at T0") for o, d in
       (("--initial", "initial"), ("--initial-file", "initial_file"), ("--a2", "a2"),
        ("--a3", "a3"), ("--u0", "u0"))},
}  # fmt: skip
#: What ``kinetics --mixture`` does not take: the monodisperse theory's model and orders.
KINETICS_FLAGS = {"--model": "model", "--end": "end"}


def add_argument(p) -> None:
    """The ``--mixture`` option of a command."""
    p.add_argument("--mixture", metavar="TOML", help=HELP)


def read(path):
    """The :class:`~granulargas.mixture.Mixture` of the TOML file ``path``: its one top-level
    table ``[mixture]`` (:func:`granulargas.mixture.from_toml`; relative law files are read
    from the file's folder). ``ValueError`` naming the file and the key at fault."""
    from granulargas.mixture import from_toml

    path = Path(path)
    where = f"--mixture {path}"
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{where}: is a folder, not a TOML file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{where}: not valid TOML: {exc}") from None
    other = [k for k in raw if k != "mixture"]
    if other:
        raise ValueError(
            f"{where}: {other[0]} is not allowed at the top of a mixture file; it holds one "
            "[mixture] table"
        )
    if "mixture" not in raw:
        raise ValueError(f"{where}: no [mixture] table")
    try:
        return from_toml(raw["mixture"], base=path.resolve().parent)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def refuse(args, flags: dict, why: str) -> None:
    """Refuse the options of ``flags`` (option → argument name) that were given, naming them."""
    given = [o for o, dest in flags.items() if getattr(args, dest, None) is not None]
    if given:
        raise ValueError(f"--mixture {why}: give it without {', '.join(given)}")


def for_run(args):
    """The mixture of a ``dsmc`` or ``edmd`` command line (None without ``--mixture``), the
    options it does not take refused first."""
    if getattr(args, "mixture", None) is None:
        return None
    refuse(args, LAW_FLAGS, "holds the restitution law of each pair of species")
    for option, (dest, reason) in RUN_FLAGS.items():
        if getattr(args, dest, None) is not None:
            raise ValueError(f"{option}: {reason}; give --mixture without it")
    return read(args.mixture)


def summary(ds) -> str:
    """The species' temperatures at the last time of a run's Dataset, for the line the
    command prints: ``; T_i/T0: big 0.51, small 0.49`` (empty for a monodisperse run)."""
    if "u_species" not in ds:
        return ""
    last = ds.u_species.isel(t=-1).values
    names = _names(ds)
    return "; T_i/T0: " + ", ".join(f"{n} {u:.6g}" for n, u in zip(names, last, strict=True))


def _names(ds) -> list[str]:
    if "species_name" in ds.coords:
        return [str(n) for n in ds.species_name.values]
    return [str(n) for n in ds.species.values]


def species_names(mixture) -> list[str]:
    """The species' names, or their indices where unnamed."""
    return [s.name or str(k) for k, s in enumerate(mixture.species)]


def cmd_kinetics(args) -> int:
    """``granulargas kinetics --mixture FILE``: T_i(t)/T0 and T_i/T of the Maxwellian theory
    (:func:`granulargas.theory.mixture.solve`), T = Σ x_i T_i, on ``--n`` log-spaced times to
    ``--t-max`` (τ_c(0) of the mixture), and for constant laws the scaling state's T_i/T; a
    table, ``--json`` or a figure (``--plot``)."""
    from granulargas.theory import mixture as theory

    refuse(args, LAW_FLAGS, "holds the restitution law of each pair of species")
    refuse(args, KINETICS_FLAGS, "is solved in the Maxwellian approximation")
    if args.order != 2:
        raise ValueError(
            f"--order {args.order}: a mixture is solved in the Maxwellian approximation (its "
            "species' Sonine coefficients are not computed); give --mixture without --order"
        )
    t = kinetics_times(args, theory.T_MAX)
    mix = read(args.mixture)
    sol = theory.solve(mix, t)
    ratios = sol.u_species / sol.u[:, None]
    scaling = theory.temperature_ratios(mix) if mix.constant else None
    names = species_names(mix)
    if args.plot:
        _plot(args.plot, sol, ratios, scaling, names)
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    if args.json:
        out = {
            "species": names,
            "mixture": mix.to_dict(),
            "t": sol.t.tolist(),
            "u": sol.u.tolist(),
            "u_species": sol.u_species.tolist(),
            "temperature_ratios_t": ratios.tolist(),
            "temperature_ratios": None if scaling is None else scaling.tolist(),
            **io.provenance(),
        }
        print(json.dumps(out))
    elif not args.plot:
        _print_table(sol, ratios, scaling, names)
    return 0


def _print_table(sol, ratios, scaling, names) -> None:
    cols = [f"u_{n}" for n in names] + [f"T_{n}/T" for n in names]
    print(f"{'t':>12}  {'u':>14}  " + "  ".join(f"{c:>14}" for c in cols))
    step = max(1, len(sol.t) // 25)
    for i in range(0, len(sol.t), step):
        cells = [*sol.u_species[i], *ratios[i]]
        print(f"{sol.t[i]:12.5g}  {sol.u[i]:14.8g}  " + "  ".join(f"{c:14.8g}" for c in cells))
    if scaling is None:
        print("the pair laws depend on the impact speed: T_i/T evolve as the gas cools")
    else:
        each = ", ".join(f"T_{n}/T = {r:.8g}" for n, r in zip(names, scaling, strict=True))
        print(f"scaling state (constant laws): {each}")


def _plot(path, sol, ratios, scaling, names) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granulargas.analysis import plotting

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    t = sol.t[1:]  # log axes: t > 0
    for k, name in enumerate(names):
        (line,) = axes[0].loglog(t, sol.u_species[1:, k], label=f"T_{name}/T0")
        axes[1].semilogx(t, ratios[1:, k], color=line.get_color(), label=f"T_{name}/T")
        if scaling is not None:
            axes[1].axhline(scaling[k], color=line.get_color(), ls="--", lw=0.8)
    axes[0].loglog(t, sol.u[1:], "k", lw=0.8, label="T/T0")
    for ax in axes:
        ax.set_xlabel("t / τ_c(0)")
    axes[0].set_ylabel("temperature")
    axes[1].set_ylabel("T_i / T")
    plotting.legend(axes[0])
    extra = []
    if scaling is not None:
        extra = [plotting.style_handle("scaling state", color="0.4", ls="--", lw=0.8)]
    plotting.legend(axes[1], *extra)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)


__all__ = [
    "HELP",
    "KINETICS_FLAGS",
    "LAW_FLAGS",
    "RUN_FLAGS",
    "add_argument",
    "cmd_kinetics",
    "for_run",
    "read",
    "refuse",
    "species_names",
    "summary",
]
