"""Independent numpy recomputations of the EDMD engine's collective fields
(:mod:`granulargas.engines.structure`) from positions and velocities (a snapshot, a GSD
frame), for the tests that check the engine against them: :func:`structure_factor` by
direct summation of e^{−ik·r}, :func:`flow_fields` with numpy's histograms. Written apart
from the core's code on purpose (every integer vector of the ball, then one of each ±n)."""

import math

import numpy as np

from granulargas import checks
from granulargas.engines.structure import MAX_GRID, MAX_N2


def wave_vectors(n2_max: int) -> np.ndarray:
    """The integer vectors n with 0 < |n|² <= ``n2_max``, one of each pair ±n (the first
    non-zero component positive): int array (K, 3)."""
    m = math.isqrt(n2_max) + 1
    r = np.arange(-m, m + 1)
    n = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    n2 = (n * n).sum(axis=1)
    first = np.where(n[:, 0] != 0, n[:, 0], np.where(n[:, 1] != 0, n[:, 1], n[:, 2]))
    return n[(n2 >= 1) & (n2 <= n2_max) & (first > 0)]


def configuration(positions, velocities, box_length):
    """``positions`` and ``velocities`` as float arrays (N, 3) and ``box_length`` as a float,
    checked (ValueError naming the parameter)."""
    r = checks.array("positions", positions, min_value=None)
    v = checks.array("velocities", velocities, min_value=None)
    if r.ndim != 2 or r.shape[1] != 3 or r.shape != v.shape or r.shape[0] < 1:
        raise ValueError(
            f"positions and velocities must both have shape (N, 3), N >= 1; got {r.shape} "
            f"and {v.shape}"
        )
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    return r, v, box


def structure_factor(positions, velocities, box_length, n2_max: int = 9) -> dict:
    """S(k), E_⊥ and E_∥ on the shells of wave vectors 2π n/L with 0 < |n|² <= ``n2_max``
    (the definitions of :mod:`granulargas.engines.structure`), by direct summation of
    e^{−ik·r} in numpy.

    positions : array (N, 3), σ; velocities : array (N, 3), any unit; box_length : L, σ.
    Returns a dict of arrays over the shells: ``n2``, ``vectors``, ``s_k``, ``e_transverse``,
    ``e_longitudinal``."""
    r, v, box = configuration(positions, velocities, box_length)
    n2_max = checks.integer("n2_max", n2_max, low=1, high=MAX_N2)
    ns = wave_vectors(n2_max)
    k = 2.0 * math.pi * ns / box
    phase = np.exp(-1j * (r @ k.T))  # (N, K)
    rho = phase.sum(axis=0)
    j = v.T @ phase  # (3, K)
    khat = (ns / np.linalg.norm(ns, axis=1)[:, None]).T  # (3, K)
    jl = (khat * j).sum(axis=0)
    n = r.shape[0]
    temp = float((v * v).sum()) / (3.0 * n)
    s = np.abs(rho) ** 2 / n
    el = np.abs(jl) ** 2 / (n * temp)
    et = ((np.abs(j) ** 2).sum(axis=0) - np.abs(jl) ** 2) / (2.0 * n * temp)
    n2 = (ns * ns).sum(axis=1)
    shells = np.unique(n2)
    out = {"n2": shells, "vectors": np.array([(n2 == s_).sum() for s_ in shells])}
    for name, x in (("s_k", s), ("e_transverse", et), ("e_longitudinal", el)):
        out[name] = np.array([x[n2 == s_].mean() for s_ in shells])
    return out


def flow_fields(positions, velocities, box_length, grids) -> dict:
    """On grids of m³ cells for each m of ``grids``: the density variance var/mean of the
    counts, the fraction of the kinetic energy in the coarse-grained flow and the occupied
    cells (the definitions of :mod:`granulargas.engines.structure`), with numpy's
    histograms. Returns a dict of arrays over the grids."""
    r, v, box = configuration(positions, velocities, box_length)
    grids = [checks.integer("grids", m, low=1, high=MAX_GRID) for m in np.ravel(grids)]
    w = np.mod(r, box)
    e_total = float((v * v).sum())
    out = {"grids": np.array(grids), "density_variance": [], "flow_fraction": [],
           "occupied": []}  # fmt: skip
    for m in grids:
        idx = np.minimum((w / box * m).astype(np.int64), m - 1)
        flat = (idx[:, 2] * m + idx[:, 1]) * m + idx[:, 0]
        count = np.bincount(flat, minlength=m**3).astype(float)
        p = np.stack([np.bincount(flat, weights=v[:, a], minlength=m**3) for a in range(3)])
        occ = count > 0
        out["density_variance"].append(count.var() / count.mean())
        out["flow_fraction"].append(((p[:, occ] ** 2).sum(axis=0) / count[occ]).sum() / e_total)
        out["occupied"].append(int(occ.sum()))
    return {k: np.asarray(x) for k, x in out.items()}
