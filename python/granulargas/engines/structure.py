"""Observables of the inhomogeneous cooling state in EDMD: what clustering and vortices look
like in the collective fields of the gas (definitions in ``docs/clustering.md``).

Pass ``structure=True`` (or a :class:`Structure`) to :func:`granulargas.engines.edmd.simulate`
or :class:`granulargas.engines.edmd.Simulation`; every recorded time then adds

* on the shells of wave vectors k = 2π n/L with |n|² = 1, 2, 3, … (dimension ``shell``,
  coordinates ``n2`` and ``k`` in 1/σ): ``s_k`` (S(k) = ⟨|ρ_k|²⟩/N), ``e_transverse`` and
  ``e_longitudinal`` (the transverse and longitudinal energy of the momentum density
  j_k = Σ v_i e^{−ik·r_i} relative to equipartition: 1 for velocities independent of the
  positions);
* on coarse grids of m³ cells (dimension ``grid``, coordinates ``cells_per_axis`` and
  ``cell_edge`` in σ): ``density_variance_grid`` (var/mean of the counts),
  ``flow_energy_fraction`` (the kinetic energy of the coarse-grained flow over the whole) and
  ``flow_energy_baseline`` (its mean for velocities independent of the positions at zero
  total momentum: (occupied cells − 1)/N);
* clusters, pairs closer than ``cluster_cutoff`` (σ) being bonded (freud's
  ``freud.cluster.Cluster``): ``largest_cluster_fraction``, ``mean_cluster_size`` (the
  particle-weighted mean Σ s²/N) and ``cluster_size_distribution`` (fraction of the particles
  in clusters of size in [2^j, 2^{j+1}), dimension ``cluster_size``).

The fields are summed in the Rust core (``granulargas_core::edmd::structure``, serially in
storage order: a function of the state alone); :mod:`granulargas.analysis.clustering`
recomputes them with numpy from positions and velocities.

Layer 3 (engines): imports the foundation and numpy; freud is imported when clusters are
counted.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from granulargas import checks, io

#: The smallest cell edge of the default grids, σ.
MIN_CELL_EDGE = 2.0
#: The most cells per axis (the core's limit).
MAX_GRID = 128
#: The largest |n|² (the core's limit).
MAX_N2 = 64

#: Variables on (t, shell), (t, grid), (t, cluster_size) and (t,): name → (dimension, reduced
#: unit (:func:`granulargas.io.reduced_units`), long name).
VARIABLES = {
    "s_k": ("shell", "1", "static structure factor S(k) = <|rho_k|^2>/N, shell mean"),
    "e_transverse": (
        "shell", "1",
        "transverse energy of the momentum density |j_perp(k)|^2/(2 N T), shell mean",
    ),
    "e_longitudinal": (
        "shell", "1",
        "longitudinal energy of the momentum density |k.j(k)|^2/(k^2 N T), shell mean",
    ),
    "density_variance_grid": ("grid", "1", "variance/mean of the particle counts per cell"),
    "flow_energy_fraction": (
        "grid", "1", "kinetic energy of the coarse-grained flow / total kinetic energy",
    ),
    "flow_energy_baseline": (
        "grid", "1",
        "flow_energy_fraction of velocities independent of positions: (occupied cells - 1)/N",
    ),
    "largest_cluster_fraction": (None, "1", "fraction of the particles in the largest cluster"),
    "mean_cluster_size": (None, "1", "particle-weighted mean cluster size sum s^2 / N"),
    "cluster_size_distribution": (
        "cluster_size", "1", "fraction of the particles in clusters of size [2^j, 2^(j+1))",
    ),
}  # fmt: skip


@dataclass(frozen=True)
class Structure:
    """What an EDMD run observes of its collective fields at each recorded time.

    Parameters
    ----------
    n2_max : int in [1, 64]
        Wave vectors with 0 < |n|² <= n2_max (9: 61 vectors in 8 shells).
    grids : tuple of int in [1, 128], or None
        Cells per axis of the coarse grids; None: 2, 4, 8, … while the cell edge is at least
        :data:`MIN_CELL_EDGE` σ (and at most 128).
    cluster_cutoff : float in [1, 2] or None, σ
        Two particles closer than this are bonded; clusters are the connected sets. None: no
        cluster statistics (freud is then not needed).
    """

    n2_max: int = 9
    grids: tuple | None = None
    cluster_cutoff: float | None = 1.1

    def __post_init__(self):
        object.__setattr__(self, "n2_max", checks.integer("n2_max", self.n2_max, low=1,
                                                          high=MAX_N2))  # fmt: skip
        if self.grids is not None:
            g = tuple(
                checks.integer("grids", m, low=1, high=MAX_GRID) for m in np.ravel(self.grids)
            )
            if not g or len(set(g)) != len(g):
                raise ValueError(f"grids must be distinct cells per axis, got {self.grids}")
            object.__setattr__(self, "grids", g)
        if self.cluster_cutoff is not None:
            object.__setattr__(
                self,
                "cluster_cutoff",
                checks.scalar("cluster_cutoff", self.cluster_cutoff, low=1.0, high=2.0),
            )

    @classmethod
    def of(cls, value) -> Structure | None:
        """The options from what a user passes: None or False (off), True (the defaults), a
        :class:`Structure` or a dict of its fields."""
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            return cls(**value)
        raise ValueError(
            f"structure must be None, a bool, a Structure or a dict of its fields, got {value!r}"
        )

    def grids_for(self, box_length: float) -> tuple:
        """The grids of a box of edge ``box_length`` (σ)."""
        if self.grids is not None:
            return self.grids
        out, m = [], 2
        while box_length / m >= MIN_CELL_EDGE and m <= MAX_GRID:
            out.append(m)
            m *= 2
        return tuple(out)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["grids"] = None if self.grids is None else list(self.grids)
        return d


def size_bins(n_particles: int) -> np.ndarray:
    """Lower edges 2^j of the bins of cluster sizes, j = 0 … ⌊log2 N⌋ (int64)."""
    return 2 ** np.arange(math.floor(math.log2(n_particles)) + 1, dtype=np.int64)


def cluster_sizes(positions, box_length, cutoff) -> np.ndarray:
    """Sizes of the clusters of particles at ``positions`` (σ, array (N, 3), any periodic
    image) in a periodic cube of edge ``box_length`` (σ): the connected sets of pairs closer
    than ``cutoff`` (σ), found by ``freud.cluster.Cluster``. int64 array, one entry per cluster
    (singletons included), largest first."""
    import freud

    pos = checks.array("positions", positions, min_value=None)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
        raise ValueError(f"positions must have shape (N, 3) with N >= 1, got {pos.shape}")
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    cut = checks.scalar("cutoff", cutoff, low=0.0, low_open=True, high=box / 2.0,
                        high_open=True)  # fmt: skip
    fbox = freud.box.Box.cube(box)
    # freud wants float32 coordinates in [−L/2, L/2)
    wrapped = (np.mod(pos, box) - 0.5 * box).astype(np.float32)
    cl = freud.cluster.Cluster()
    cl.compute((fbox, wrapped), neighbors={"r_max": cut})
    sizes = np.bincount(np.asarray(cl.cluster_idx, dtype=np.int64))
    return np.sort(sizes)[::-1].astype(np.int64)


def cluster_statistics(sizes, n_particles: int) -> dict:
    """The cluster observables of :data:`VARIABLES` from cluster ``sizes``."""
    s = np.asarray(sizes, dtype=np.int64)
    n = int(n_particles)
    if s.sum() != n:
        raise ValueError(f"cluster sizes sum to {s.sum()}, not n_particles = {n}")
    edges = size_bins(n)
    which = np.searchsorted(edges, s, side="right") - 1
    dist = np.bincount(which, weights=s, minlength=edges.size) / n
    return {
        "largest_cluster_fraction": float(s.max()) / n,
        "mean_cluster_size": float(np.sum(s.astype(float) ** 2)) / n,
        "cluster_size_distribution": dist,
    }


def observe(engine, spec: Structure, positions, box_length: float, n_particles: int) -> dict:
    """The observables of :data:`VARIABLES` now (plain lists and floats, for the records):
    the core's fields of ``engine`` and the clusters of ``positions``."""
    grids = spec.grids_for(box_length)
    raw = engine.structure(spec.n2_max, list(grids))
    out = {
        "n2": raw["n2"].tolist(),
        "vectors": raw["vectors"].tolist(),
        "s_k": raw["s_k"].tolist(),
        "e_transverse": raw["e_transverse"].tolist(),
        "e_longitudinal": raw["e_longitudinal"].tolist(),
        "grids": raw["grids"].tolist(),
        "density_variance_grid": raw["density_variance"].tolist(),
        "flow_energy_fraction": raw["flow_fraction"].tolist(),
        # independent velocities of zero sum: Var P_c = n_c T (1 − n_c/N) per component, so
        # Σ_c |P_c|²/(2 n_c) has the mean (3T/2)(occupied − 1)
        "flow_energy_baseline": ((raw["occupied"] - 1.0) / n_particles).tolist(),
    }
    if spec.cluster_cutoff is not None:
        st = cluster_statistics(
            cluster_sizes(positions, box_length, spec.cluster_cutoff), n_particles
        )
        st["cluster_size_distribution"] = st["cluster_size_distribution"].tolist()
        out.update(st)
    return out


def dataset_variables(members, spec: Structure, box_length: float, n_particles: int):
    """Data variables and coordinates of the structure observables of ensemble ``members``
    (lists of the records' ``structure`` dicts, one list per member): means over the members,
    and with more than one ``<name>_stderr`` and ``<name>_member``, as the engines' scalar
    observables. Returns (variables, coordinates) for ``xarray.Dataset``."""
    first = members[0][0]
    ens = len(members)
    data, coords = {}, {}
    n2 = np.asarray(first["n2"], dtype=np.int64)
    coords["n2"] = ("shell", n2, {"units": "1", "long_name": "|n|^2 of the wave vectors"})
    coords["k"] = (
        "shell",
        2.0 * math.pi * np.sqrt(n2) / box_length,
        {**io.reduced_units("1/sigma"), "long_name": "wave number 2 pi |n|/L"},
    )
    coords["shell_vectors"] = (
        "shell",
        np.asarray(first["vectors"], dtype=np.int64),
        {"units": "1", "long_name": "wave vectors in the shell (one of each pair +-n)"},
    )
    grids = np.asarray(first["grids"], dtype=np.int64)
    coords["cells_per_axis"] = ("grid", grids, {"units": "1", "long_name": "cells per axis"})
    coords["cell_edge"] = (
        "grid", box_length / grids, {**io.reduced_units("sigma"), "long_name": "cell edge L/m"},
    )  # fmt: skip
    names = [k for k in VARIABLES if k in first]
    if "cluster_size_distribution" in first:
        edges = size_bins(n_particles)
        coords["cluster_size"] = (
            "cluster_size",
            edges,
            {"units": "1", "long_name": "lower edge 2^j of the bin of cluster sizes"},
        )
        data["cluster_cutoff"] = ((), float(spec.cluster_cutoff), {**io.reduced_units("sigma"),
                                  "long_name": "bond length of the clusters"})  # fmt: skip
    for name in names:
        dim, unit, long_name = VARIABLES[name]
        units = io.reduced_units(unit)
        arr = np.array([[np.asarray(r[name], dtype=float) for r in m] for m in members])
        dims = ("t",) if dim is None else ("t", dim)
        mean = arr.mean(axis=0)
        label = f"{long_name}, mean over {ens} ensemble members" if ens > 1 else long_name
        data[name] = (dims, mean, {**units, "long_name": label})
        if ens > 1:
            err = arr.std(axis=0, ddof=1) / math.sqrt(ens)
            stderr_name = f"standard error of the mean of: {long_name}"
            data[f"{name}_stderr"] = (
                dims, err, {**units, "ensemble": ens, "long_name": stderr_name},
            )  # fmt: skip
            data[f"{name}_member"] = (
                ("member", *dims), arr,
                {**units, "long_name": f"{long_name}, each ensemble member"},
            )  # fmt: skip
    return data, coords
