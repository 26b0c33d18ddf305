"""Parameter sweeps: a grid of independent DSMC/EDMD runs on Dask distributed, merged into one
``xarray.Dataset`` (``docs/sweep.md``).

A sweep is described by a TOML file (or the same structure as a dict)::

    engine = "dsmc"              # or "edmd", or a list of both
    method = "exact"             # viscoelastic ε(β): exact | pade | series (optional)
    end = "force"                # exact ε's collision end: force | overlap (optional)
    out = "sweep.nc"             # optional; relative to the config file's folder (must exist)
    [grid]
    delta = [0.05, 0.1]          # viscoelastic δ >= 0; or epsilon = [...] in (0, 1]
    n = [2000]                   # particles, integers >= 2
    phi = [0.1]                  # packing fraction in (0, 0.5); dsmc: units only
    seed = [1, 2]                # integers in [0, 2^63)
    [times]                      # the grid of dsmc.log_times, τ_c(0)
    t_max = 50.0                 # in (0, 1e12]
    points = 12                  # log-spaced points after t = 0, integer >= 1 (default 60)
    t_min = 0.1                  # in (0, t_max) (default min(0.1, t_max/10))
    [dsmc]                       # optional: collisions_per_step, block_size
    [edmd]                       # optional: tc, cell, equilibration
    [dask]                       # optional: scheduler, workers, tls_ca_file, tls_cert, tls_key

Any other restitution law (``granulargas.models``) comes in a ``[law]`` table: its
``kind`` and its fixed parameters, while ``[grid]`` may list any of its numeric parameters as
axes; a table law's points come from a CSV file (``file``, relative to the config's folder)::

    [law]
    kind = "power"               # a registered kind: constant, viscoelastic, power, table, ...
    exponent = 0.234             # a fixed parameter
    [grid]
    v_c = [0.05, 0.1]            # an axis: one of the law's numeric parameters
    n = [2000]

    [law]
    kind = "table"
    file = "drop_tests.csv"      # v, epsilon (models.Tabulated.from_csv)
    outside = "hold"

Every list of ``[grid]`` (and ``engine``) is one axis of the result, always present, even
with a single value: the merged Dataset has dims (``engine``, ``delta`` or ``epsilon``, ``n``,
``phi``, ``seed``, ``t``; ``c`` for the histograms), coordinates in the config's order, and
every variable of the engines' ``simulate`` with its attributes (a variable one engine does
not produce, such as EDMD's ``pressure`` for a DSMC member, is NaN there); the members' own
attributes are attributes of the result where all share them, else variables on the grid
(``g2``, ``length_unit_sigma``, ``wall_seconds``, ...). A *member* is one point of the grid:
one ``simulate`` run with ``ensemble=1``.

Output: checked before any work (its folder exists and is writable, it is not a folder); an
existing file is replaced only if it is a result of this sweep or of one whose members are
all members of this one (a rerun, a resume, an extended grid), else only with
``overwrite=True`` (``--overwrite``).

Resume: each finished member is written atomically to ``OUT.parts/<key>.nc``, the key a
SHA-256 over the member's parameters, the time grid, the engine options and the package
version; a rerun skips members whose part exists and rebuilds the merged file from the parts.
One sweep at a time writes to an output: a second one started while the first runs is
refused (``OUT.parts/.lock``, released when the first ends, even if it is killed).

Failures: a member that raises is reported (logged) and retried once, on Dask and on the
serial path alike; if it fails again it is logged, its entries in the merged file are NaN,
the file's attribute ``failures`` lists it with the exception, and :func:`run` raises
:class:`SweepError` (after writing the file) carrying the failures and the Dataset. A lost
Dask scheduler is no failure of the members: :func:`run` raises :class:`SchedulerLost` once,
writes no merged file and keeps the parts; a rerun resumes. A scheduler without workers is
warned about after :data:`NO_WORKER_TIMEOUT` seconds.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import json
import logging
import math
import numbers
import os
import threading
import time
import tomllib
from pathlib import Path

from granulargas import checks, io, models
from granulargas.engines import driver

__all__ = [
    "SCHEMA",
    "SchedulerLost",
    "SweepError",
    "compute_member",
    "load_config",
    "member_key",
    "members",
    "run",
    "times",
    "validate",
]

log = logging.getLogger(__name__)

#: Part files and merged datasets carry this tag (``sweep_format`` attribute).
FORMAT = "granulargas.sweep/1"
ENGINES = ("dsmc", "edmd")
SEED_MAX = 2**63 - 1  # TOML integers are signed 64-bit
#: The largest ``times.t_max``, τ_c(0): finite, and a run to it ends (``t_max = 1e300`` ran
#: forever); a viscoelastic gas reaches it in about 10^4 collisions per particle.
T_MAX = 1e12
#: The DSMC engine's limit collisions_per_step <= block_size/200 (``MAX_COLLISIONS_PER_BLOCK_
#: PARTICLE`` in the Rust engine, against finite-block correlations), with its expression.
MAX_COLLISIONS_PER_BLOCK_PARTICLE = 0.005
#: Seconds without a connected Dask worker after which a sweep warns (on stderr, naming the
#: scheduler); it goes on waiting for one.
NO_WORKER_TIMEOUT = 30.0


def _list(item: dict, what: str) -> dict:
    return {
        "type": "array",
        "minItems": 1,
        "uniqueItems": True,
        "items": item,
        "description": f"a non-empty list of distinct values; {what}",
    }


def _number(desc: str, **bounds) -> dict:
    # "finite": this module's keyword (NaN and infinities pass JSON Schema's bounds, and JSON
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


class SchedulerLost(RuntimeError):
    """The Dask scheduler went away during a sweep; the finished members' parts are kept and
    a rerun resumes from them. No merged file is written."""


class SweepError(RuntimeError):
    """Members of a sweep failed (after one retry). ``failures``: a list of
    ``{"index", "member", "error"}``; ``dataset``: the merged result (NaN where they failed),
    already written to ``out``."""

    def __init__(self, message, failures, dataset=None, out=None):
        super().__init__(message)
        self.failures = failures
        self.dataset = dataset
        self.out = out


# -- config ------------------------------------------------------------------------------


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
    """Check ``config`` (the TOML structure, see the module docstring) and return a normalised
    copy with the defaults filled in (``engine`` a list; ``grid.phi`` [0.1] and ``grid.seed``
    [0] when absent; ``times.points`` 60, ``times.t_min`` min(0.1, t_max/10); ``method`` exact,
    ``end`` force; empty ``dsmc``/``edmd``/``dask`` tables).

    Raises ``ValueError`` starting ``sweep config:`` with one line per problem, each naming
    the key path (``grid.delta[1]``) and the allowed range. The schema (:data:`SCHEMA`,
    checked with jsonschema) covers keys, types and ranges, with integers that are ints (not
    20000.0) and numbers that are finite; the rules between keys are checked here by hand, as
    a schema would only say "does not match oneOf": exactly one of ``grid.delta``/
    ``grid.epsilon``, ``grid.phi`` given when an engine is edmd, t_min < t_max, the DSMC
    engine's collisions_per_step <= block_size/200, and EDMD's box of at least 3 σ
    (n >= 162 φ/π). A config that passes is one the engines accept."""
    if not isinstance(config, dict):
        _fail(f"the config must be a table (dict), got {type(config).__name__}")
    errors = _messages(_validator().iter_errors(config))
    if errors:
        _fail(errors)
    cfg = copy.deepcopy(config)
    grid = cfg["grid"]
    if "law" in cfg:
        _check_law_table(cfg)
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
    for k in (*_law_axes(cfg), "phi"):
        grid[k] = [float(x) for x in grid[k]]
    t = cfg["times"]
    t["t_max"] = float(t["t_max"])
    t.setdefault("points", 60)
    t["t_min"] = float(t.get("t_min", min(0.1, t["t_max"] / 10.0)))
    # a log grid of more than one point needs t_min < t_max (else its times repeat)
    if t["t_min"] > t["t_max"] or (t["points"] > 1 and t["t_min"] >= t["t_max"]):
        _fail(
            f"times.t_min = {t['t_min']!r} is out of range: t_min must be in (0, t_max) "
            "(t_min = t_max only with points = 1)"
        )
    cfg.setdefault("method", "exact")
    cfg.setdefault("end", "force")
    for k in ("dsmc", "edmd", "dask"):
        cfg.setdefault(k, {})
    opts = cfg["dsmc"]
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
    if "edmd" in cfg["engine"]:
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
    # a last time no member can reach (too many collisions, a gas cooled past the rounding
    # floor of u) is refused here, not in every member at run time

    law_axes = _law_axes(cfg)
    bad = []
    for index in itertools.product(*(range(len(grid[a])) for a in law_axes)):
        point = {a: grid[a][i] for a, i in zip(law_axes, index, strict=True)}
        where = ", ".join(f"grid.{a}[{i}] = {point[a]!r}" for a, i in zip(law_axes, index,
                                                                        strict=True))  # fmt: skip
        try:
            model = models.from_dict({**_law_fixed(cfg), **point})
            driver.check_horizon(model, t["t_max"])
        except ValueError as exc:
            bad.append(f"{where} with times.t_max = {t['t_max']!r}: {exc}")
    if bad:
        _fail(bad)
    return cfg


#: The keys of ``[grid]`` that are not a law's parameters.
_GRID_KEYS = ("n", "phi", "seed")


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
    axes = [k for k in grid if k not in _GRID_KEYS]
    problems += [f"grid.{k} is no parameter of law.kind = {law['kind']!r}; allowed: "
                 f"{', '.join(params)}" for k in axes if k not in params]  # fmt: skip
    problems += [f"law.{k} and grid.{k}: give a parameter once" for k in axes if k in law]
    missing = [k for k, required in params.items() if required and k not in law and
               k not in grid]  # fmt: skip
    problems += [f"law.kind = {law['kind']!r} needs {k} (in [law] or as an axis of [grid])"
                 for k in missing]  # fmt: skip
    if problems:
        _fail(problems)


def _law_axes(cfg) -> list[str]:
    """The axes of ``[grid]`` that are parameters of the law, in the config's order."""
    if "law" not in cfg:
        return ["delta" if "delta" in cfg["grid"] else "epsilon"]
    return [k for k in cfg["grid"] if k not in _GRID_KEYS]


def _law_fixed(cfg) -> dict:
    """What a member's law takes besides its axes: the ``[law]`` table (kind and fixed
    parameters), or for the short forms the viscoelastic ``method`` and ``end``."""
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
    cfg = validate(raw)
    if "out" in cfg:
        cfg["out"] = str(base / cfg["out"])
    for k in ("tls_ca_file", "tls_cert", "tls_key"):
        if k in cfg["dask"]:
            cfg["dask"][k] = str(base / cfg["dask"][k])
    return cfg


def _config(config_or_path) -> dict:
    if isinstance(config_or_path, dict):
        return validate(config_or_path)
    return load_config(config_or_path)


def times(config) -> list[float]:
    """The time grid of a (validated) config, τ_c(0): t = 0 and ``points`` log-spaced times
    from t_min to t_max (:func:`granulargas.engines.dsmc.log_times`)."""
    from granulargas.engines import dsmc

    t = _config(config)["times"]
    return [float(x) for x in dsmc.log_times(t["t_max"], t["points"], t_min=t["t_min"])]


def _axes(cfg) -> dict[str, list]:
    """The grid axes and their values, in the merged Dataset's dim order."""
    g = cfg["grid"]
    return {"engine": cfg["engine"], **{a: g[a] for a in _law_axes(cfg)}, "n": g["n"],
            "phi": g["phi"], "seed": g["seed"]}  # fmt: skip


def members(config) -> list[dict]:
    """The members of a sweep (``config``: a dict or a TOML path), in grid order (the last
    axis, seed, fastest). Each is a dict ``{"engine", "delta" or "epsilon", "n", "phi",
    "seed", "method", "end", "times", "options"}`` (times in τ_c(0); options: the engine's
    table of the config), the arguments of :func:`compute_member`."""
    cfg = _config(config)
    axes = _axes(cfg)
    t = times(cfg)
    out = []
    fixed = _law_fixed(cfg)
    for values in itertools.product(*axes.values()):
        m = dict(zip(axes, values, strict=True))
        m.update(fixed, times=t)
        m["options"] = dict(cfg[m["engine"]])
        out.append(m)
    return out


def member_key(member: dict) -> str:
    """The content hash naming a member's part file: SHA-256 (hex, 32 digits) over the
    member's parameters, time grid and options, the package version and the code that makes
    a member (:func:`granulargas.io.code_digest`: the compiled engines and the wrappers'
    source; a new version or changed code recomputes)."""
    payload = {
        "format": FORMAT,
        "member": member,
        "version": io.version(),
        "code": io.code_digest((*io.SIMULATION_MODULES, "sweep")),
    }
    blob = json.dumps(payload, sort_keys=True, allow_nan=False).encode()
    return hashlib.sha256(blob).hexdigest()[:32]


def _label(member: dict) -> str:
    skip = ("engine", "n", "phi", "seed", "times", "options")
    law = ", ".join(f"{k}={v!r}" for k, v in member.items() if k not in skip and _is_number(v))
    return (
        f"engine={member['engine']}, {law}, n={member['n']}, "
        f"phi={member['phi']!r}, seed={member['seed']}"
    )


# -- members -----------------------------------------------------------------------------


def compute_member(member: dict, threads=None):
    """Run one member (a dict of :func:`members`) and return its ``xarray.Dataset`` (that of
    :func:`granulargas.engines.dsmc.simulate` or :func:`granulargas.engines.edmd.simulate`,
    ensemble 1, on coordinate ``t`` in τ_c(0)). ``threads``: DSMC worker threads (None: all
    cores; results do not depend on it)."""
    from granulargas.engines import dsmc, edmd

    model = models.from_dict(member)
    opts = dict(member["options"])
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
            _label(member),
            type(exc).__name__,
            exc,
        )
        return compute(member, threads)


def _write_part(ds, path: Path, member: dict, key: str) -> None:
    """Write a member's Dataset to ``path`` atomically (:func:`granulargas.io.write_atomic`),
    tagged with its key and parameters."""
    ds = ds.copy()
    ds.attrs.update(
        sweep_format=FORMAT,
        sweep_key=key,
        sweep_member=json.dumps(member, sort_keys=True),
    )
    io.write_netcdf(ds, path)


def _read_part(path: Path, key: str):
    """A finished member's Dataset from its part, or None when the part is absent, unreadable
    or of another member (then it is recomputed)."""
    import xarray as xr

    if not path.exists():
        return None
    try:
        ds = xr.load_dataset(path)
    except (OSError, ValueError, RuntimeError) as exc:
        log.warning("sweep part %s is unreadable (%s); recomputing it", path, exc)
        return None
    if ds.attrs.get("sweep_key") != key:
        log.warning("sweep part %s belongs to another member; recomputing it", path)
        return None
    return ds


@contextlib.contextmanager
def _exclusive(parts: Path, out: Path):
    """Hold the lock ``OUT.parts/.lock`` for a sweep's whole run: a second sweep to the same
    output would delete the first one's temporary files as stale and compute its members
    again. ``flock`` rather than a lock file's mere existence: the kernel releases it when
    the process ends, however it ends, so that a killed sweep leaves no stale lock behind.
    Where ``fcntl`` does not exist (not POSIX) there is no guard."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - POSIX only
        yield
        return
    lock = parts / ".lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(
                f"out = {out}: another sweep is running to this output (it holds {lock}); "
                "wait for it to finish or choose another out"
            ) from None
        yield
    finally:
        os.close(fd)


def _check_out(out: Path, cfg, overwrite: bool) -> None:
    """Refuse, before any work, an output that cannot be written or must not be replaced:
    its folder missing (it is not made silently), not a folder or not writable; ``out`` a
    folder; ``OUT.parts`` not a folder; or ``out`` an existing file that is not a result of
    this sweep (:func:`_own_result`), unless ``overwrite``."""
    folder = out.parent
    if not folder.exists():
        raise FileNotFoundError(f"out = {out}: the folder {folder} does not exist; create it first")
    if not folder.is_dir():
        raise NotADirectoryError(f"out = {out}: {folder} is not a folder")
    reason = checks.folder_write_error(folder)
    if reason is not None:
        raise PermissionError(f"out = {out}: the folder {folder} is not writable ({reason})")
    if out.is_dir():
        raise IsADirectoryError(f"out = {out} is a folder; out must name the merged netCDF file")
    parts = parts_folder(out)
    if parts.exists() and not parts.is_dir():
        raise NotADirectoryError(
            f"out = {out}: {parts} exists and is not a folder (it holds the finished members)"
        )
    if out.exists() and not overwrite and not _own_result(out, cfg):
        raise FileExistsError(
            f"out = {out} exists and is not a result of this sweep (nor of one it extends); "
            "it is not overwritten: choose another out, or pass --overwrite "
            "(overwrite=True in Python) to replace it"
        )


def _own_result(out: Path, cfg) -> bool:
    """Whether the file ``out`` is a merged result that this sweep may replace: one of the
    same sweep (a rerun, a resume) or of a sweep whose members are all members of this one
    (a grid extended by more values), so that replacing it loses no member."""
    import xarray as xr

    try:
        with xr.open_dataset(out) as old:  # reads the header only
            attrs = dict(old.attrs)
    except Exception:  # not netCDF at all: not ours
        return False
    if attrs.get("sweep_format") != FORMAT:
        return False
    try:
        before = members(json.loads(attrs["sweep_config"]))
    except (KeyError, TypeError, ValueError):
        return False

    def ids(ms):
        return {json.dumps(m, sort_keys=True) for m in ms}

    return ids(before) <= ids(members(cfg))


def parts_folder(out) -> Path:
    """The folder of finished members' parts next to the output: ``OUT.parts``."""
    out = Path(out)
    return out.with_name(out.name + ".parts")


# -- merging -----------------------------------------------------------------------------

#: Member attributes that restate the member's coordinate on the grid (``engine`` as the
#: engine's name): the axis holds them.
_RESTATED = {
    "engine": "engine",
    "n_particles": "n",
    "packing_fraction": "phi",
    "seed": "seed",
    "delta": "delta",
    "epsilon": "epsilon",
}
#: A part's bookkeeping (its key and parameters), not a member's result.
_PART_ATTRS = ("sweep_format", "sweep_key", "sweep_member")
#: The long names of the grid axes; all but ``engine`` (text) are pure numbers (units "1").
_AXIS_NAMES = {
    "engine": "sweep axis engine: the engine of the member (dsmc or edmd)",
    "delta": "sweep axis delta: the viscoelastic dissipation parameter delta",
    "epsilon": "sweep axis epsilon: the coefficient of restitution",
    "n": "sweep axis n: the number of particles",
    "phi": "sweep axis phi: the packing fraction",
    "seed": "sweep axis seed: the seed of the member's first ensemble member",
}
#: Reduced units (:func:`granulargas.io.reduced_units`; "s" is seconds) and names of member
#: attributes that become variables along the grid.
_MEMBER_ATTRS = {
    "g2": ("1", "contact value of the pair correlation g2(sigma), Carnahan-Starling"),
    "length_unit_sigma": ("sigma", "the length unit (T0/m)^(1/2) tau_c(0) in sigma"),
    "z_carnahan_starling": ("1", "compressibility factor Z, Carnahan-Starling"),
    "wall_seconds": ("s", "wall-clock time of the member's run"),
    "collisions_per_step": ("1", "DSMC: mean collisions per particle between regroupings"),
    "block_size": ("1", "DSMC: target particles per block"),
    "tc": ("tau_c(0)", "EDMD: the TC model's time (0: off)"),
    "cell": ("sigma", "EDMD: target cell edge"),
    "equilibration": ("1", "EDMD: elastic collisions per particle that melt the lattice"),
}


def _units(unit: str) -> dict:
    """The CF unit attributes of a member attribute in ``unit``: seconds as they are, a
    reduced unit as :func:`granulargas.io.reduced_units`."""
    return {"units": unit} if unit == "s" else io.reduced_units(unit)


def _restates(name, member, value) -> bool:
    axis = _RESTATED.get(name, name)
    if axis not in member:
        return False
    if name == "engine":
        return isinstance(value, str) and value.lower() == f"granulargas {member['engine']}"
    return _same(value, member[axis])


def _same(a, b) -> bool:
    import numpy as np

    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except (TypeError, ValueError):  # pragma: no cover - attributes are numbers or strings
        return a == b


def _is_number(v) -> bool:
    import numpy as np

    return isinstance(v, numbers.Number | np.number) and not isinstance(v, bool | np.bool_)


def _member_attributes(axes, member_list, datasets):
    """The attributes of the members' Datasets, so that none is lost in the merge:
    ``(attrs, variables)``. An attribute every finished member has with the same value is an
    attribute of the merge; one that differs between members (g2 and the length unit along
    phi, each run's wall time) or that some members lack (one engine's parameters) is a
    variable on the grid axes, NaN ("" for text) where a member has none or failed. Attributes
    that restate the member's coordinate (``n_particles``, ``seed``, ...) are left to the
    axis."""
    import numpy as np

    done = [(m, ds.attrs) for m, ds in zip(member_list, datasets, strict=True) if ds is not None]
    shape = tuple(len(v) for v in axes.values())
    position = {a: {v: i for i, v in enumerate(values)} for a, values in axes.items()}
    names = dict.fromkeys(k for _, attrs in done for k in attrs if k not in _PART_ATTRS)
    constant, variables = {}, {}
    for name in names:
        present = [(m, attrs[name]) for m, attrs in done if name in attrs]
        if (name in _RESTATED or name in axes) and all(_restates(name, m, v) for m, v in present):
            continue
        first = present[0][1]
        if len(present) == len(done) and all(_same(v, first) for _, v in present):
            constant[name] = first
            continue
        numeric = all(_is_number(v) for _, v in present)
        if numeric:
            integral = all(isinstance(v, numbers.Integral) for _, v in present)
            full = len(present) == math.prod(shape)
            arr = np.full(shape, 0 if integral and full else np.nan,
                          dtype=np.int64 if integral and full else np.float64)  # fmt: skip
        else:
            arr = np.full(shape, "", dtype=object)
        for m, v in present:
            if not (numeric or isinstance(v, str)):
                v = json.dumps(np.asarray(v).tolist())
            arr[tuple(position[a][m[a]] for a in axes)] = v
        units, long_name = _MEMBER_ATTRS.get(name, (None, f"the members' attribute {name}"))
        attrs = {"long_name": long_name} | (_units(units) if units else {})
        key = name if name not in axes else f"member_{name}"
        variables[key] = (tuple(axes), arr, attrs)
    return constant, variables


def _merge(cfg, member_list, datasets, failures):
    """One Dataset over the grid: each member's Dataset gets its axis coordinates, they are
    concatenated along a ``member`` dim, unstacked into the grid axes (xarray fills NaN where
    a member is missing) and reindexed onto the full grid in the config's order. Variables
    keep their attributes (units, long_name: those all members agree on); the members'
    Dataset attributes go to :func:`_member_attributes`."""
    import xarray as xr

    axes = _axes(cfg)
    done = [
        ds.expand_dims("member").assign_coords({a: ("member", [m[a]]) for a in axes})
        for m, ds in zip(member_list, datasets, strict=True)
        if ds is not None
    ]
    if done:
        stacked = xr.concat(
            done,
            dim="member",
            data_vars="all",
            coords="different",
            compat="equals",
            join="exact",
            combine_attrs="drop_conflicts",  # the variables' units; Dataset attrs: below
        )
        merged = stacked.set_index(member=list(axes)).unstack("member")
        merged = merged.reindex(axes).transpose(*axes, ...)
    else:
        merged = xr.Dataset(coords=axes)
    # the parts' on-disk encodings (int64 histograms) must not apply to NaN-filled grids
    merged = merged.drop_encoding()
    for a in axes:
        merged[a].attrs["long_name"] = _AXIS_NAMES.get(
            a, f"sweep axis {a}: the restitution law's parameter {a}"
        )
        if a != "engine":
            merged[a].attrs["units"] = "1"
    constant, variables = _member_attributes(axes, member_list, datasets)
    merged = merged.assign(variables)
    merged.attrs = constant
    merged.attrs.update(
        sweep_format=FORMAT,
        sweep_config=json.dumps(cfg, sort_keys=True),
        sweep_axes=json.dumps(list(axes)),
        members=len(member_list),
        members_finished=len(done),
        members_failed=len(failures),
        failures=json.dumps(failures),
        **io.provenance(),
    )
    return merged


# -- running -----------------------------------------------------------------------------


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
    """The client lost its scheduler (internal: :func:`run` reports it)."""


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
        _collect(futures, compute, on_done, on_failed, client)
    finally:
        stop.set()
        watcher.join(timeout=2.0)


def _collect(futures, compute, on_done, on_failed, client):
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
                _label(member),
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
            raise _Lost()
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
        The sweep config (module docstring; validated before any work starts).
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
    cfg = _config(config_or_path)
    compute = compute_member if compute is None else compute
    out = Path(out)
    dask_cfg = cfg["dask"]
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
    member_list = members(cfg)
    keys = [member_key(m) for m in member_list]
    _check_out(out, cfg, overwrite)
    parts = parts_folder(out)
    parts.mkdir(exist_ok=True)
    with _exclusive(parts, out):
        for stale in parts.glob(".*.tmp"):  # a write cut short by a crash or kill
            stale.unlink(missing_ok=True)
        datasets = [_read_part(parts / f"{k}.nc", k) for k in keys]
        pending = [
            (i, m, k)
            for i, (m, k) in enumerate(zip(member_list, keys, strict=True))
            if datasets[i] is None
        ]
        failures: list[dict] = []
        bar = _progress_bar(progress, len(member_list), len(member_list) - len(pending))

        def on_done(index, member, ds):
            _write_part(ds, parts / f"{keys[index]}.nc", member, keys[index])
            datasets[index] = _read_part(parts / f"{keys[index]}.nc", keys[index])
            bar.update(1)

        def on_failed(index, member, exc):
            error = f"{type(exc).__name__}: {exc}"
            log.error("sweep member %d (%s) failed after a retry: %s", index, _label(member), error)
            failures.append({"index": index, "member": _label(member), "error": error})
            bar.update(1)

        address = scheduler
        try:
            if not pending:
                pass
            elif scheduler == "serial":
                _run_serial(pending, compute, on_done, on_failed)
            elif is_client:
                address = _address(scheduler)
                _run_dask(pending, compute, on_done, on_failed, scheduler, address)
            else:
                client, cluster = _client(scheduler, security, n_workers)
                address = scheduler or _address(client)
                lost = False
                try:
                    # the moment its scheduler goes, the client's batched stream logs "Batched
                    # Comm Closed" with a traceback (INFO), before _run_dask sees the loss;
                    # SchedulerLost says it once (seen in CI under load)
                    with _quiet_distributed(("distributed.batched",), logging.WARNING):
                        _run_dask(pending, compute, on_done, on_failed, client, address)
                except _Lost:
                    lost = True
                    raise
                finally:
                    with _quiet_distributed() if lost else contextlib.nullcontext():
                        client.close()
                    if cluster is not None:
                        cluster.close()
        except _Lost:
            finished = sum(ds is not None for ds in datasets)
            raise SchedulerLost(
                f"the Dask scheduler at {address} was lost; {finished} of {len(member_list)} "
                f"members finished, kept in {parts}; rerun to resume"
            ) from None
        finally:
            bar.close()
        failures.sort(key=lambda f: f["index"])
        merged = _merge(cfg, member_list, datasets, failures)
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
