"""What the subcommands share: the argument types (:func:`floats`, :func:`count`), the
options that choose a restitution law (:func:`law_arguments`, :data:`LAW_OPTIONS`) and the
law they give (:func:`model_from_args`), and the progress switch (:func:`progress_argument`)."""

from __future__ import annotations

import argparse

import numpy as np

from granulargas import models

#: The most output times of ``granulargas kinetics``: the solution varies on the scale of
#: ln t, so that 10^5 log-spaced times resolve it far beyond any figure or table, while each
#: time costs an evaluation of the moments (about 0.3 ms with --model full).
KINETICS_MAX_TIMES = 100_000


def floats(text: str) -> list[float]:
    """An argument of comma-separated numbers (``--beta 0.1,1``) as floats."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one number, got {text!r}")
    return values


def count(text: str) -> int:
    """An argument that counts (``--n 1e5``): an integer in [1, 1e10], written as one or as a
    float without a fractional part."""
    try:
        n = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not (1 <= n <= 1e10 and n == int(n)):
        raise argparse.ArgumentTypeError(f"expected an integer in [1, 1e10], got {text!r}")
    return int(n)


def kinetics_times(args, t_max: float) -> np.ndarray:
    """The output times of ``granulargas kinetics`` [τ_c(0)]: t = 0 and ``--n`` log-spaced
    times from 0.01 to ``--t-max``, which must lie in (0.01, ``t_max``] (the theory's latest
    time); ``--n`` at most :data:`KINETICS_MAX_TIMES`. Float64, shape (n + 1,)."""
    if not (0.01 < args.t_max <= t_max):
        raise ValueError(f"--t-max = {args.t_max} is out of range; allowed: (0.01, {t_max:g}]")
    if args.n > KINETICS_MAX_TIMES:
        raise ValueError(
            f"--n = {args.n} output times is out of range; allowed: [1, {KINETICS_MAX_TIMES}] "
            "(more resolve nothing the solution has, and each costs a moment evaluation)"
        )
    # (the grid is cheap at this size)
    return np.concatenate([[0.0], np.logspace(-2, np.log10(args.t_max), args.n)])


#: The command-line options of the laws' parameters: option → the parameter it sets.
LAW_OPTIONS = {
    "--delta": "delta",
    "--epsilon": "epsilon",
    "--v-c": "v_c",
    "--exponent": "exponent",
    "--v-y": "v_y",
    "--method": "method",
    "--end": "end",
    "--outside": "outside",
}


def law_arguments(p, *, method_end: bool = True) -> None:
    """The options that choose a restitution law (``dsmc``, ``edmd``, ``kinetics``)."""
    p.add_argument(
        "--law",
        choices=models.kinds(),
        help="the restitution law (default: viscoelastic with --delta, constant with --epsilon)",
    )
    p.add_argument("--delta", type=float, help="viscoelastic: dissipative parameter delta >= 0")
    p.add_argument("--epsilon", type=float, help="constant restitution coefficient in (0, 1]")
    p.add_argument("--v-c", type=float, help="power: elastic below v_c > 0 (units (T0/m)^1/2)")
    p.add_argument("--exponent", type=float, help="power: eps = (v/v_c)^-exponent, exponent >= 0")
    p.add_argument("--v-y", type=float, help="elastic_plastic: yield velocity v_y > 0")
    p.add_argument(
        "--law-file",
        metavar="CSV",
        help="a table of measured points: two columns, v (units (T0/m)^1/2) and epsilon",
    )
    p.add_argument(
        "--outside",
        choices=list(models.OUTSIDE),
        default=None,
        help="a table beyond its points: hold the end values (default) or refuse",
    )
    if method_end:
        p.add_argument("--method", default=None, choices=["exact", "pade", "series"])
        p.add_argument("--end", default=None, choices=["force", "overlap"])


def model_from_args(args):
    """The restitution law of the command line: ``--law`` with its parameters, ``--law-file``
    (a table), or the short forms ``--delta`` (viscoelastic) and ``--epsilon`` (constant).
    An option the law does not take is refused, naming it."""
    given = {
        opt: getattr(args, param, None)
        for opt, param in LAW_OPTIONS.items()
        if getattr(args, param, None) is not None
    }
    if args.law_file is not None:
        if args.law is not None or set(given) - {"--outside"}:
            raise ValueError("--law-file is the law: give it without --law and its parameters")
        return models.Tabulated.from_csv(args.law_file, given.get("--outside", "hold"))
    kind = args.law
    if kind is None:
        if "--delta" in given and "--epsilon" in given:
            raise ValueError("give exactly one of --delta (viscoelastic) or --epsilon, not both")
        if "--delta" not in given and "--epsilon" not in given:
            raise ValueError(
                "give --law with its parameters, --law-file, or exactly one of --delta "
                "(viscoelastic) or --epsilon (constant)"
            )
        kind = "viscoelastic" if "--delta" in given else "constant"
    params = dict(models.law_parameters(kind))
    options = {param: opt for opt, param in LAW_OPTIONS.items()}
    extra = [opt for opt in given if LAW_OPTIONS[opt] not in params]
    if extra:
        raise ValueError(f"{', '.join(extra)} does not apply to --law {kind}")
    missing = [options.get(p, p) for p, required in params.items() if required and
               options.get(p, p) not in given]  # fmt: skip
    if missing:
        raise ValueError(f"--law {kind} needs {', '.join(missing)}")
    return models.from_dict({"restitution": kind, **{LAW_OPTIONS[o]: v for o, v in given.items()}})


def progress_argument(p, text: str = "progress bar (default: on a terminal only)") -> None:
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help=text)
