"""The sweep config: its JSON Schema (:data:`SCHEMA`), :func:`validate` with one message per
problem naming the key path and the allowed range, :func:`load_config` for a TOML file, and
the law a config describes (:func:`law_axes`, :func:`law_fixed`) and its drive
(:func:`drive_axes`, :func:`drive_fixed`).

The format is described in the package's docstring (:mod:`granulargas.sweep`) and in
``docs/sweep.md``; a config that passes :func:`validate` is one the engines accept.
"""

from __future__ import annotations

import copy
import itertools
import math
import tomllib
from pathlib import Path

from granulargas import forcing, models
from granulargas.engines import driver

from . import species

#: Part files and merged datasets carry this tag (``sweep_format`` attribute).
FORMAT = "granulargas.sweep/1"
#: The engines a sweep runs (``engine`` of the config).
ENGINES = ("dsmc", "edmd")
#: The largest seed of ``[grid] seed`` (TOML integers are signed 64-bit).
SEED_MAX = 2**63 - 1
#: The largest ``times.t_max``, τ_c(0): finite, and a run to it ends (a run to ``t_max =
#: 1e300`` would not); a viscoelastic gas reaches it in about 10^4 collisions per particle.
T_MAX = 1e12
#: The DSMC engine's limit collisions_per_step <= block_size/200 (``MAX_COLLISIONS_PER_BLOCK_
#: PARTICLE`` in the Rust engine, against finite-block correlations), with its expression.
MAX_COLLISIONS_PER_BLOCK_PARTICLE = 0.005
#: The keys of ``[grid]`` that are not a law's parameters.
GRID_KEYS = ("n", "phi", "seed")


def _list(item: dict, what: str) -> dict:
    return {
        "type": "array",
        "minItems": 1,
        "uniqueItems": True,
        "items": item,
        "description": f"a non-empty list of distinct values; {what}",
    }


def _number(desc: str, **bounds) -> dict:
    # "finite": the sweep's own keyword (NaN and infinities pass JSON Schema's bounds, and JSON
    # itself has none; TOML and Python do)
    return {"type": "number", "finite": True, "description": desc, **bounds}


def _integer(desc: str, **bounds) -> dict:
    return {"type": "integer", "description": desc, **bounds}


def _string(desc: str, **kw) -> dict:
    return {"type": "string", "description": desc, **kw}


_ENGINE = _string("engine must be one of: dsmc, edmd", enum=list(ENGINES))
_DELTA = _number("delta must be a real number >= 0", minimum=0)
_EPSILON = _number("epsilon must be a real number in (0, 1]", exclusiveMinimum=0, maximum=1)
_N = _integer("n must be an integer in [2, 2^31)", minimum=2, maximum=2**31 - 1)
_PHI = _number("phi must be a real number in (0, 0.5)", exclusiveMinimum=0, exclusiveMaximum=0.5)
_SEED = _integer("seed must be an integer in [0, 2^63)", minimum=0, maximum=SEED_MAX)

_GRID_PROPERTIES = {
    "delta": _list(_DELTA, _DELTA["description"]),
    "epsilon": _list(_EPSILON, _EPSILON["description"]),
    "n": _list(_N, _N["description"]),
    "phi": _list(_PHI, _PHI["description"]),
    "seed": _list(_SEED, _SEED["description"]),
}

_DRIVE_VALUE = _number("a drive parameter must be a real number")
#: A ``[drive]`` table: its kind, and per parameter a number (fixed) or a list (an axis).
_DRIVE = {
    "type": "object",
    "description": "drive must be a table with drive (a kind of forcing) and its parameters",
    "required": ["drive"],
    "properties": {"drive": _string("drive.drive must be a kind of drive (a string)")},
    "additionalProperties": {
        "type": ["number", "array"],
        "description": "a drive parameter must be a real number or a list of them (an axis)",
        "if": {"type": "array"},
        "then": _list(_DRIVE_VALUE, "a grid axis of the drive must be a list of real numbers"),
        "else": _DRIVE_VALUE,
    },
}

#: The JSON Schema (draft 2020-12) of a sweep config; ``description`` holds the allowed range
#: that error messages quote.
SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "description": "a sweep config table",
    "additionalProperties": False,
    "required": ["engine", "grid", "times"],
    # without a [law] table the grid's law axes are delta or epsilon; with one, any list of
    # numbers is an axis of the law's (checked against the law by validate)
    "if": {"required": ["law"]},
    "then": {
        "properties": {
            "grid": {
                "additionalProperties": _list(
                    _number("a law parameter must be a real number"),
                    "a grid axis of the law must be a list of real numbers",
                )
            }
        }
    },
    "else": {
        "properties": {"grid": {"properties": _GRID_PROPERTIES, "additionalProperties": False}}
    },
    "properties": {
        "engine": {
            "type": ["string", "array"],
            "description": "engine must be dsmc, edmd, or a non-empty list of them",
            "if": {"type": "string"},
            "then": _ENGINE,
            "else": _list(_ENGINE, _ENGINE["description"]),
        },
        "method": _string(
            "method must be one of: exact, pade, series", enum=["exact", "pade", "series"]
        ),
        "end": _string("end must be one of: force, overlap", enum=["force", "overlap"]),
        "out": _string("out must be a path (string)"),
        "law": {
            "type": "object",
            "description": "law must be a table with kind (a restitution law) and its fixed "
            "parameters, or file (a CSV of v, epsilon) for kind table",
            "required": ["kind"],
            "properties": {"kind": _string("law.kind must be a kind of restitution law")},
        },
        "drive": _DRIVE,
        "mixture": {
            "type": "object",
            "description": "mixture must be a table of species and their pairs' restitution "
            "laws (docs/mixtures.md)",
        },
        "grid": {
            "type": "object",
            "description": "grid must be a table with delta or epsilon (or the [law]'s "
            "parameters), n, and optionally phi, seed",
            "required": ["n"],
            "properties": _GRID_PROPERTIES,
        },
        "times": {
            "type": "object",
            "description": "times must be a table with t_max, and optionally points, t_min",
            "additionalProperties": False,
            "required": ["t_max"],
            "properties": {
                "t_max": _number(
                    "t_max must be a real number in (0, 1e12] (tau_c(0))",
                    exclusiveMinimum=0,
                    maximum=T_MAX,
                ),
                "points": _integer(
                    "points must be an integer in [1, 100000]", minimum=1, maximum=100000
                ),
                "t_min": _number("t_min must be a real number in (0, t_max)", exclusiveMinimum=0),
            },
        },
        "dsmc": {
            "type": "object",
            "description": "dsmc must be a table of collisions_per_step, block_size",
            "additionalProperties": False,
            "properties": {
                "collisions_per_step": _number(
                    "collisions_per_step must be a real number in (0, 10], and <= block_size/200",
                    exclusiveMinimum=0,
                    maximum=10,
                ),
                "block_size": _integer(
                    "block_size must be an integer in [64, 2^32)", minimum=64, maximum=2**32 - 1
                ),
            },
        },
        "edmd": {
            "type": "object",
            "description": "edmd must be a table of tc, cell, equilibration",
            "additionalProperties": False,
            "properties": {
                "tc": _number("tc must be a real number >= 0", minimum=0),
                "cell": _number("cell must be a real number in [1, 1e6]", minimum=1, maximum=1e6),
                "equilibration": _number(
                    "equilibration must be a real number in [0, 1e6]", minimum=0, maximum=1e6
                ),
            },
        },
        "dask": {
            "type": "object",
            "description": "dask must be a table of scheduler, workers, tls_ca_file, tls_cert, "
            "tls_key",
            "additionalProperties": False,
            "properties": {
                "scheduler": _string("scheduler must be an address such as tls://host:8786"),
                "workers": _integer(
                    "workers must be an integer in [1, 4096]", minimum=1, maximum=4096
                ),
                "tls_ca_file": _string("tls_ca_file must be a path (string)"),
                "tls_cert": _string("tls_cert must be a path (string)"),
                "tls_key": _string("tls_key must be a path (string)"),
            },
        },
    },
}


class SweepError(RuntimeError):
    """Members of a sweep failed (after one retry). ``failures``: a list of
    ``{"index", "member", "error"}``; ``dataset``: the merged result (NaN where they failed),
    already written to ``out``."""

    def __init__(self, message, failures, dataset=None, out=None):
        super().__init__(message)
        self.failures = failures
        self.dataset = dataset
        self.out = out


def _path(parts) -> str:
    s = ""
    for p in parts:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else str(p))
    return s


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _describe(err) -> str:
    """One schema violation as a sentence naming the key path and the allowed values."""
    path = _path(err.absolute_path)
    desc = err.schema.get("description", "")
    value = err.instance
    kind = err.validator
    if kind == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        extra = sorted(set(value) - set(allowed))
        keys = ", ".join(_join(path, k) for k in extra)
        return f"unknown key {keys}; allowed in {path or 'the top level'}: {', '.join(allowed)}"
    if kind == "required":
        missing = [k for k in err.validator_value if k not in value]
        return f"missing key {', '.join(_join(path, k) for k in missing)} ({desc})"
    if kind == "type":
        hint = ""
        if err.validator_value == "integer" and isinstance(value, float) and value.is_integer():
            hint = f" ({value!r} is a float: write {int(value)})"
        return f"{path} = {value!r} has the wrong type: {desc}{hint}"
    if kind == "finite":
        return f"{path} = {value!r} is out of range: {desc} (not NaN or infinite)"
    if kind == "minItems":
        return f"{path} is empty: {desc}"
    if kind == "uniqueItems":
        return f"{path} = {value!r} repeats a value: {desc}"
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "enum"):
        return f"{path} = {value!r} is out of range: {desc}"
    return f"{path or 'config'}: {err.message} ({desc})"


def _fail(messages) -> None:
    if isinstance(messages, str):
        messages = [messages]
    raise ValueError("sweep config: " + "\nsweep config: ".join(messages))


def _validator():
    """The schema's validator: draft 2020-12 with integers that are ints (draft 2020-12 calls
    20000.0 an integer; the engines refuse it, and TOML's ``2e4`` is one) and the keyword
    ``finite``."""
    import jsonschema

    base = jsonschema.Draft202012Validator

    def is_integer(checker, instance):
        return isinstance(instance, int) and not isinstance(instance, bool)

    def finite(validator, value, instance, schema):
        if value and validator.is_type(instance, "number") and not math.isfinite(instance):
            yield jsonschema.ValidationError(f"{instance!r} is not finite")

    return jsonschema.validators.extend(
        base,
        validators={"finite": finite},
        type_checker=base.TYPE_CHECKER.redefine("integer", is_integer),
    )(SCHEMA)


def _messages(errors) -> list[str]:
    """One line per problem: a non-finite value already out of range is said once, and a
    message repeated (jsonschema reports each missing key on its own) only once."""
    errors = sorted(errors, key=lambda e: _path(e.absolute_path))
    bounded = {_path(e.absolute_path) for e in errors if e.validator != "finite"}
    lines = [
        _describe(e)
        for e in errors
        if not (e.validator == "finite" and _path(e.absolute_path) in bounded)
    ]
    return list(dict.fromkeys(lines))


def validate(config: dict) -> dict:
    """Check ``config`` (the TOML structure, see :mod:`granulargas.sweep`) and return a normalised
    copy with the defaults filled in (``engine`` a list; ``grid.phi`` [0.1] and ``grid.seed``
    [0] when absent; ``times.points`` 60, ``times.t_min`` min(0.1, t_max/10); ``method`` exact,
    ``end`` force; empty ``dsmc``/``edmd``/``dask`` tables).

    Raises ``ValueError`` starting ``sweep config:`` with one line per problem, each naming
    the key path (``grid.delta[1]``) and the allowed range. The schema (:data:`SCHEMA`,
    checked with jsonschema) covers keys, types and ranges, with integers that are ints (not
    20000.0) and numbers that are finite; the rules between keys are checked here by hand, as
    a schema would only say "does not match oneOf": exactly one of ``grid.delta``/
    ``grid.epsilon``, the ``[drive]`` table against its kind (:func:`check_drive_table`),
    ``grid.phi`` given when an engine is edmd, t_min < t_max, the DSMC
    engine's collisions_per_step <= block_size/200, and EDMD's box of at least 3 σ
    (n >= 162 φ/π). A config that passes is one the engines accept."""
    if not isinstance(config, dict):
        _fail(f"the config must be a table (dict), got {type(config).__name__}")
    errors = _messages(_validator().iter_errors(config))
    if errors:
        _fail(errors)
    cfg = copy.deepcopy(config)
    if "mixture" in cfg:
        _normalise_times(cfg["times"])
        problems = species.check(cfg, cfg["times"]["t_max"])
        if problems:
            _fail(problems)
    _normalise_grid(cfg)
    if "drive" in cfg:
        check_drive_table(cfg)
    _normalise_times(cfg["times"])
    if "mixture" not in cfg:
        cfg.setdefault("method", "exact")
        cfg.setdefault("end", "force")
    for k in ("dsmc", "edmd", "dask"):
        cfg.setdefault(k, {})
    _check_dsmc_options(cfg["dsmc"])
    if "edmd" in cfg["engine"]:
        _check_edmd_box(cfg["grid"])
    _check_horizons(cfg)
    return cfg


def _normalise_grid(cfg) -> None:
    """The law's axes (a ``[law]`` table, or exactly one of delta/epsilon), ``engine`` as a
    list, ``grid.phi`` (required for edmd) and ``grid.seed`` defaulted, and the law's axes and
    phi as floats, in place."""
    grid = cfg["grid"]
    if "law" in cfg:
        _check_law_table(cfg)
    elif "mixture" in cfg:
        pass  # the mixture holds the laws (checked by species.check)
    elif ("delta" in grid) == ("epsilon" in grid):
        _fail(
            "grid must have exactly one of grid.delta (viscoelastic, delta >= 0) or "
            "grid.epsilon (constant restitution, epsilon in (0, 1])"
            + (", not both" if "delta" in grid else " (or a [law] table)")
        )
    if isinstance(cfg["engine"], str):
        cfg["engine"] = [cfg["engine"]]
    if "edmd" in cfg["engine"] and "phi" not in grid:
        _fail("grid.phi is required for engine edmd (the packing fraction, in (0, 0.5))")
    grid.setdefault("phi", [0.1])
    grid.setdefault("seed", [0])
    for k in (*law_axes(cfg), "phi"):
        grid[k] = [float(x) for x in grid[k]]


def _normalise_times(t) -> None:
    """The ``[times]`` table with its defaults (``points`` 60, ``t_min`` min(0.1, t_max/10)),
    t_max and t_min as floats, in place; t_min < t_max unless a single point."""
    t["t_max"] = float(t["t_max"])
    t.setdefault("points", 60)
    t["t_min"] = float(t.get("t_min", min(0.1, t["t_max"] / 10.0)))
    # a log grid of more than one point needs t_min < t_max (else its times repeat)
    if t["t_min"] > t["t_max"] or (t["points"] > 1 and t["t_min"] >= t["t_max"]):
        _fail(
            f"times.t_min = {t['t_min']!r} is out of range: t_min must be in (0, t_max) "
            "(t_min = t_max only with points = 1)"
        )


def _check_dsmc_options(opts) -> None:
    """The DSMC engine's limit collisions_per_step <= block_size/200 (``[dsmc]``)."""
    if "collisions_per_step" in opts:
        from granulargas.engines.dsmc import DEFAULT_BLOCK_SIZE

        cps = opts["collisions_per_step"]
        block = opts.get("block_size", DEFAULT_BLOCK_SIZE)
        if cps > MAX_COLLISIONS_PER_BLOCK_PARTICLE * block:  # the engine's test, as written
            default = "" if "block_size" in opts else " (the default)"
            _fail(
                f"dsmc.collisions_per_step = {cps!r} is out of range for dsmc.block_size = "
                f"{block}{default}: collisions_per_step must be <= block_size/200 = "
                f"{block / 200:g} (the DSMC engine's limit: blocks are closed systems during a "
                "step)"
            )


def _check_edmd_box(grid) -> None:
    """EDMD's box of at least 3 σ at every n and phi of the grid: n >= 162 φ/π."""
    bad = []
    for i, n in enumerate(grid["n"]):
        for phi in grid["phi"]:
            min_n = 162.0 * phi / math.pi
            if n < min_n:
                bad.append(
                    f"grid.n[{i}] = {n} is out of range for engine edmd at phi = {phi}: "
                    f"n must be >= 162 phi/pi = {min_n:.4g} (a box edge of at least 3 sigma)"
                )
    if bad:
        _fail(bad)


def _check_horizons(cfg) -> None:
    """A last time no member can reach (too many collisions, a gas cooled past the rounding
    floor of u) is refused here, at every point of the law's axes, not in every member at run
    time (:func:`granulargas.engines.driver.check_horizon`)."""
    if "mixture" in cfg:
        return  # every pair's law at every point of the mixture's axes: species.check
    t_max = cfg["times"]["t_max"]
    # (table, axis, its values) of the law's and the drive's axes
    axes = [("grid", a, cfg["grid"][a]) for a in law_axes(cfg)]
    axes += [("drive", a, v) for a, v in drive_axes(cfg).items()]
    bad = []
    for index in itertools.product(*(range(len(v)) for _, _, v in axes)):
        point = {a: v[i] for (_, a, v), i in zip(axes, index, strict=True)}
        at = list(zip(axes, index, strict=True))
        where = ", ".join(f"{t}.{a}[{i}] = {v[i]!r}" for (t, a, v), i in at)
        law = {a: v[i] for (t, a, v), i in at if t == "grid"}
        try:
            model = models.from_dict({**law_fixed(cfg), **law})
            drive = member_drive(cfg, point)
            driver.check_horizon(model, t_max, None if drive is None else forcing.from_dict(drive))
        except ValueError as exc:
            bad.append(f"{where} with times.t_max = {t_max!r}: {exc}")
    if bad:
        _fail(bad)


def _check_law_table(cfg) -> None:
    """The ``[law]`` table against its kind: a known kind, parameters it takes (fixed here or
    an axis of ``[grid]``, not both), all it needs, and for a table law its ``file`` read into
    the points (``v``, ``epsilon``)."""
    law = cfg["law"]
    grid = cfg["grid"]
    try:
        params = dict(models.law_parameters(law["kind"]))
    except ValueError as exc:
        _fail(f"law.kind: {exc}")
    if "file" in law:
        if "v" in law or "epsilon" in law:
            _fail("law.file gives the points: not also law.v, law.epsilon")
        try:
            table = models.Tabulated.from_csv(law["file"], law.get("outside", "hold"))
        except ValueError as exc:
            _fail(f"law.file: {exc}")
        if not {"v", "epsilon"} <= set(params):
            _fail(f"law.file is for law.kind = a table law; {law['kind']!r} takes no points")
        law.update(v=list(table.v), epsilon=list(table.epsilon))
        del law["file"]
    problems = [f"law.{k} is no parameter of law.kind = {law['kind']!r}; allowed: "
                f"{', '.join(params)}" for k in law if k != "kind" and k not in params]  # fmt: skip
    axes = [k for k in grid if k not in GRID_KEYS]
    problems += [f"grid.{k} is no parameter of law.kind = {law['kind']!r}; allowed: "
                 f"{', '.join(params)}" for k in axes if k not in params]  # fmt: skip
    problems += [f"law.{k} and grid.{k}: give a parameter once" for k in axes if k in law]
    missing = [k for k, required in params.items() if required and k not in law and
               k not in grid]  # fmt: skip
    problems += [f"law.kind = {law['kind']!r} needs {k} (in [law] or as an axis of [grid])"
                 for k in missing]  # fmt: skip
    if problems:
        _fail(problems)


def check_drive_table(cfg) -> None:
    """The ``[drive]`` table against its kind (:mod:`granulargas.forcing`): a kind that drives
    the gas (free cooling is no table), the parameters it takes and all it needs, named apart
    from the grid's axes, and each value one the drive accepts (``drive.strength[1] = -0.1``
    is refused naming it). A list is an axis of the sweep: it stays a list of floats, a
    single number a float, in place."""
    table = cfg["drive"]
    kind = table["drive"]
    allowed = forcing.kinds(free=False)
    if kind not in allowed:
        _fail(
            f"drive.drive = {kind!r} is no kind of drive; allowed: {', '.join(allowed)} "
            "(leave out the [drive] table for free cooling)"
        )
    params = forcing.parameters(kind)
    given = [k for k in table if k != "drive"]
    problems = [f"drive.{k} is no parameter of drive.drive = {kind!r}; allowed: "
                f"{', '.join(params)}" for k in given if k not in params]  # fmt: skip
    problems += [f"drive.drive = {kind!r} needs drive.{k} (a number, or a list of them: an "
                 "axis)" for k in params if k not in table]  # fmt: skip
    taken = {"engine", *GRID_KEYS, *law_axes(cfg)}
    problems += [f"drive.{k}: an axis of that name is in [grid]; give it once"
                 for k in given if k in taken and isinstance(table[k], list)]  # fmt: skip
    if problems:
        _fail(problems)
    for k in given:
        table[k] = [float(x) for x in table[k]] if isinstance(table[k], list) else float(table[k])
    # every point of the drive's grid is built; a refusal names the parameter at fault (the
    # constructor's checks start with its name), and is said once per value
    values = {k: list(enumerate(v)) if isinstance(v, list) else [(None, v)]
              for k, v in table.items() if k != "drive"}  # fmt: skip
    for point in itertools.product(*values.values()):
        at = dict(zip(values, point, strict=True))
        try:
            forcing.build(kind, {k: v for k, (_, v) in at.items()})
        except ValueError as exc:
            culprit = next((k for k in at if str(exc).startswith(f"{k} ")), None)
            if culprit is None:  # a rule between the parameters: the whole point
                where = ", ".join(_drive_key(k, i) + f" = {v!r}" for k, (i, v) in at.items())
                problems.append(f"{where}: {exc}")
            else:
                i, v = at[culprit]
                problems.append(f"{_drive_key(culprit, i)} = {v!r} is out of range: {exc}")
    if problems:
        _fail(list(dict.fromkeys(problems)))


def _drive_key(name: str, index) -> str:
    """The TOML key of a drive parameter's value: ``drive.strength`` or ``drive.strength[1]``."""
    return f"drive.{name}" if index is None else f"drive.{name}[{index}]"


def drive_axes(cfg) -> dict[str, list[float]]:
    """The axes of the ``[drive]`` table (its lists), in the config's order; none without a
    drive."""
    table = cfg.get("drive", {})
    return {k: v for k, v in table.items() if k != "drive" and isinstance(v, list)}


def drive_fixed(cfg) -> dict | None:
    """The ``[drive]`` table without its axes: ``{"drive": kind, **fixed parameters}``, or
    None for free cooling (no table)."""
    if "drive" not in cfg:
        return None
    return {k: v for k, v in cfg["drive"].items() if not isinstance(v, list)}


def member_drive(cfg, point: dict) -> dict | None:
    """The drive of one grid point (``point``: at least the drive's axes and their values) as
    :meth:`granulargas.forcing.Drive.to_dict` writes it, ``{"drive": kind, **params}`` in the
    kind's order of parameters; None for free cooling."""
    fixed = drive_fixed(cfg)
    if fixed is None:
        return None
    values = {**fixed, **{a: point[a] for a in drive_axes(cfg)}}
    return {"drive": fixed["drive"], **{k: values[k] for k in forcing.parameters(fixed["drive"])}}


def law_axes(cfg) -> list[str]:
    """The axes of ``[grid]`` that are parameters of the law, in the config's order (none
    for a ``[mixture]``: it holds the laws)."""
    if "mixture" in cfg:
        return []
    if "law" not in cfg:
        return ["delta" if "delta" in cfg["grid"] else "epsilon"]
    return [k for k in cfg["grid"] if k not in GRID_KEYS]


def law_fixed(cfg) -> dict:
    """What a member's law takes besides its axes: the ``[law]`` table (kind and fixed
    parameters), or for the short forms the viscoelastic ``method`` and ``end``; nothing for a
    ``[mixture]`` (a member carries its mixture instead)."""
    if "mixture" in cfg:
        return {}
    if "law" not in cfg:
        return {"method": cfg["method"], "end": cfg["end"]}
    law = dict(cfg["law"])
    return {"restitution": law.pop("kind"), **law}


def load_config(path) -> dict:
    """Read and :func:`validate` a TOML sweep config; ``out`` and the ``[dask]`` TLS paths,
    when relative, are taken relative to the config file's folder (and returned absolute)."""
    path = Path(path)
    with open(path, "rb") as f:
        try:
            raw = tomllib.load(f)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"sweep config {path}: not valid TOML: {exc}") from exc
    base = path.resolve().parent
    law = raw.get("law")
    if isinstance(law, dict) and isinstance(law.get("file"), str):
        law["file"] = str(base / law["file"])  # read into the config by validate
    species.resolve_files(raw, base)  # the mixture's law files, likewise
    cfg = validate(raw)
    if "out" in cfg:
        cfg["out"] = str(base / cfg["out"])
    for k in ("tls_ca_file", "tls_cert", "tls_key"):
        if k in cfg["dask"]:
            cfg["dask"][k] = str(base / cfg["dask"][k])
    return cfg


def as_config(config_or_path) -> dict:
    """A validated config from ``config_or_path``: a dict (:func:`validate`) or the path of a
    TOML file (:func:`load_config`)."""
    if isinstance(config_or_path, dict):
        return validate(config_or_path)
    return load_config(config_or_path)
