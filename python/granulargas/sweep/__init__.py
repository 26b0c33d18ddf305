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

A gas kept hot by a forcing (:mod:`granulargas.forcing`) comes in a ``[drive]`` table: its
kind and its parameters, each a number (fixed) or a list (an axis of the result, after the
law's); without the table the gas cools freely, and the members and their keys are those of
a sweep without drives::

    [drive]
    drive = "white-noise"        # a kind of granulargas.forcing: white-noise, langevin
    strength = [0.01, 0.1, 1.0]  # an axis: xi0^2 in (T0/m)/tau_c(0)

A granular mixture (DSMC; :mod:`granulargas.mixture`) comes in a ``[mixture]`` table, the
form of ``granulargas dsmc --mixture FILE`` (:func:`granulargas.mixture.from_toml`); it holds
the law of each pair, so that ``[grid]`` has no law axes and there is no ``[law]`` or
``[drive]`` table. A species' ``mass`` or ``diameter`` given as a list is an axis named
``<key>_<species>`` (:mod:`.species`); the merged Dataset keeps the ``species`` and ``pair``
dims of the members::

    [mixture]
    restitution = {kind = "constant", epsilon = 0.9}
    [[mixture.species]]
    name = "big"
    mass = [2.0, 8.0]            # an axis: mass_big
    diameter = 1.0
    fraction = 0.5
    [[mixture.species]]
    name = "small"
    mass = 1.0
    diameter = 1.0
    fraction = 0.5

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
warned about after :data:`.runner.NO_WORKER_TIMEOUT` seconds.

The modules, one job each:

* :mod:`.config`: the config's JSON Schema (:data:`SCHEMA`), :func:`validate` with its
  messages, :func:`load_config` for a TOML file, the constants (:data:`FORMAT`,
  :data:`ENGINES`, :data:`SEED_MAX`, :data:`T_MAX`, ...) and :class:`SweepError`;
* :mod:`.species`: a mixture's sweep: the species' axes, the mixture of each member, the
  checks of the ``[mixture]`` table;
* :mod:`.grid`: the grid of members: :func:`times`, its axes, :func:`members`,
  :func:`member_key` (the name of a member's part) and a member's label;
* :mod:`.store`: the part store ``OUT.parts`` (:func:`parts_folder`, writing and reading a
  part), its lock and the checks of the output before any work;
* :mod:`.merge`: the parts merged into one Dataset, with the members' attributes;
* :mod:`.runner`: running the members, serially or on Dask (:func:`compute_member`,
  :func:`security_from_files`, the watch for workers, :class:`SchedulerLost`) and :func:`run`.

Everything above is importable from ``granulargas.sweep`` itself.
"""

import logging

from .config import (
    ENGINES,
    FORMAT,
    MAX_COLLISIONS_PER_BLOCK_PARTICLE,
    SCHEMA,
    SEED_MAX,
    T_MAX,
    SweepError,
    load_config,
    validate,
)
from .grid import member_key, members, times
from .runner import (
    NO_WORKER_TIMEOUT,
    SchedulerLost,
    compute_member,
    run,
    security_from_files,
)
from .store import parts_folder

__all__ = [
    "ENGINES",
    "FORMAT",
    "MAX_COLLISIONS_PER_BLOCK_PARTICLE",
    "NO_WORKER_TIMEOUT",
    "SCHEMA",
    "SEED_MAX",
    "T_MAX",
    "SchedulerLost",
    "SweepError",
    "compute_member",
    "load_config",
    "member_key",
    "members",
    "parts_folder",
    "run",
    "security_from_files",
    "times",
    "validate",
]

#: The sweep's logger (``granulargas.sweep``): members retried, failed, parts recomputed,
#: no worker connected.
log = logging.getLogger(__name__)
