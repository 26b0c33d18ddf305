"""The species of a DSMC mixture (:class:`granulargas.mixture.Mixture`): which particle is of
which species, the engine's arrays of the mixture, the per-species observables and their
variables on a ``species`` dimension of the result.

Units: those of :mod:`granulargas.mixture` (masses in the mean mass m̄, velocities in
(T0/m̄)^{1/2}, T0 the initial temperature of the mixture, time in τ_c(0) = 1/ν0 of the
mixture). Per species i: ``u_species`` = T_i/T0 with T_i = m_i⟨v_i²⟩/3, ``a2_species`` from
⟨c⁴⟩ of the species in its own thermal speed, c = v/v0_i, v0_i = (2T_i/m_i)^{1/2},
``histogram_species`` the counts of that c in the bins of the result's ``c``;
``pair_collisions_per_particle`` = 2 C_ij/N for each unordered pair (i, j), i <= j (their sum
is ``collisions_per_particle``).

Layer 3 (engines): imports the foundation, the mechanics (:mod:`granulargas.mixture`) and the
theory (:mod:`granulargas.theory.sonine`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from granulargas import io
from granulargas.mixture import Mixture
from granulargas.theory import sonine

#: The most species the engine takes (its species index is one byte; the pairs' laws are
#: evaluated per pair).
MAX_SPECIES = 32

#: Units and CF long names of the per-species variables (on (t, species)).
SPECIES_UNITS = {"u_species": "T/T0", "a2_species": "1"}
SPECIES_LONG_NAMES = {
    "u_species": "reduced temperature of each species u_i = T_i/T0, T_i = m_i <v_i^2>/3",
    "a2_species": "second Sonine coefficient a2 of each species (from <c^4>, c = v/v0_i)",
}


def check_mixture(mixture) -> Mixture:
    """``mixture`` if it is a :class:`~granulargas.mixture.Mixture` the engine takes (at most
    :data:`MAX_SPECIES` species), else ``ValueError`` naming it."""
    if not isinstance(mixture, Mixture):
        raise ValueError(
            f"mixture must be a granulargas.mixture.Mixture, got {type(mixture).__name__}"
        )
    if mixture.n_species > MAX_SPECIES:
        raise ValueError(
            f"mixture: {mixture.n_species} species; allowed: 1 … {MAX_SPECIES} in DSMC"
        )
    return mixture


def species_counts(mixture: Mixture, n_particles: int) -> np.ndarray:
    """n_i = round(x_i N), adjusted by the largest remainders so that Σ n_i = N exactly
    (int64, shape (n_species,)); every species needs at least one particle."""
    x = mixture.fractions
    exact = x * n_particles
    counts = np.floor(exact).astype(np.int64)
    short = n_particles - int(counts.sum())
    # largest remainders first; ties by index (deterministic)
    order = sorted(range(len(x)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[:short]:
        counts[i] += 1
    empty = [i for i, c in enumerate(counts) if c == 0]
    if empty:
        raise ValueError(
            f"n_particles = {n_particles} leaves species {', '.join(map(str, empty))} "
            f"(fraction {', '.join(f'{x[i]:g}' for i in empty)}) without a particle; allowed: "
            f"n_particles >= {math.ceil(0.5 / min(x))} for this mixture"
        )
    return counts


def assign_species(mixture: Mixture, n_particles: int) -> np.ndarray:
    """The species of each particle (uint8, shape (N,)): :func:`species_counts` of each,
    spread evenly over the particle array (particle k of species i at the position
    (k + 1/2)/n_i in the order; deterministic), so that every block of the engine starts with
    the mixture's composition."""
    counts = species_counts(mixture, n_particles)
    keys = np.concatenate([(np.arange(c) + 0.5) / c for c in counts])
    labels = np.concatenate([np.full(c, i, dtype=np.uint8) for i, c in enumerate(counts)])
    return np.ascontiguousarray(labels[np.argsort(keys, kind="stable")])


def core_laws(mixture: Mixture) -> list:
    """The pairs' core laws in the engine's order (0, 0), (0, 1), …, (1, 1), … (that of
    :attr:`Mixture.pairs`)."""
    return [mixture.law(i, j).core() for i, j in mixture.pairs]


def max_law_error(mixture: Mixture) -> float:
    """The largest error bound of the engine's evaluation of the pairs' laws."""
    return max(float(law.max_error) for law in core_laws(mixture))


def law_params(restitution, mixture: Mixture | None) -> dict:
    """A run's parameters' law items, of either engine: the law's dict and error bound, or
    for a mixture no law, the pairs' largest error bound (:func:`max_law_error`) and the
    mixture's dict."""
    if mixture is None:
        return {"law": restitution.to_dict(), "law_max_error": restitution.core().max_error}
    return {"law": {}, "law_max_error": max_law_error(mixture), "mixture": mixture.to_dict()}


def observed(raw: dict, n_particles: int) -> dict:
    """The per-species fields of an observation from the engine's ``observe_species``:
    ``u_species``, ``a2_species`` (tuples), ``histogram_species`` (int64, (S, bins)),
    ``pair_collisions_per_particle`` (tuple, 2 C_ij/N)."""
    a2 = []
    for c in np.asarray(raw["c_moments"]):
        a2.append(float(sonine.coefficients_from_moments(np.array(c[:3]))[1]))
    return {
        "u_species": tuple(float(u) for u in raw["u"]),
        "a2_species": tuple(a2),
        "histogram_species": np.asarray(raw["histograms"], dtype=np.int64),
        "pair_collisions_per_particle": tuple(
            2.0 * float(c) / n_particles for c in raw["pair_collisions"]
        ),
    }


def to_json(d: dict) -> dict:
    """The per-species fields of a record as JSON (the histograms as lists)."""
    out = dict(d)
    if out.get("histogram_species") is not None:
        out["histogram_species"] = np.asarray(out["histogram_species"]).tolist()
    return out


def from_json(d: dict) -> dict:
    """The inverse of :func:`to_json` (tuples and an int64 array)."""
    out = dict(d)
    for k in ("u_species", "a2_species", "pair_collisions_per_particle"):
        if out.get(k) is not None:
            out[k] = tuple(out[k])
    if out.get("histogram_species") is not None:
        out["histogram_species"] = np.asarray(out["histogram_species"], dtype=np.int64)
    return out


def species_variables(members, mixture: Mixture) -> tuple[dict, dict]:
    """The variables (as ``xarray.Dataset`` items) and coordinates on ``species`` and
    ``pair`` of the members' records: ``u_species``, ``a2_species`` (means, and with more
    than one member ``<name>_stderr`` and ``<name>_member``), ``histogram_species`` (summed
    over members), ``pair_collisions_per_particle`` (mean)."""
    ens = len(members)
    out = {}
    for k, unit_name in SPECIES_UNITS.items():
        arr = np.array([[getattr(r, k) for r in m] for m in members])  # (member, t, species)
        name = SPECIES_LONG_NAMES[k]
        unit = io.reduced_units(unit_name)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(arr, axis=0) if ens > 1 else arr[0]
        mean_name = f"{name}, mean over {ens} ensemble members" if ens > 1 else name
        out[k] = (("t", "species"), mean, {**unit, "long_name": mean_name})
        if ens > 1:
            err = np.nanstd(arr, axis=0, ddof=1) / math.sqrt(ens)
            out[f"{k}_stderr"] = (
                ("t", "species"),
                err,
                {**unit, "ensemble": ens, "long_name": f"standard error of the mean of: {name}"},
            )
            out[f"{k}_member"] = (
                ("member", "t", "species"),
                arr,
                {**unit, "long_name": f"{name}, each ensemble member"},
            )
    hist = np.array([[r.histogram_species for r in m] for m in members]).sum(axis=0)
    out["histogram_species"] = (
        ("t", "species", "c"),
        hist,
        {"units": "1", "long_name": "particles of each species per bin of c = v/v0_i, all members"},
    )
    pairs = np.array([[r.pair_collisions_per_particle for r in m] for m in members]).mean(axis=0)
    out["pair_collisions_per_particle"] = (
        ("t", "pair"),
        pairs,
        {"units": "1", "long_name": "collisions of each pair of species per particle, 2 C_ij/N"},
    )
    names = [s.name or str(k) for k, s in enumerate(mixture.species)]
    coords = {
        "species": ("species", np.arange(mixture.n_species), {"long_name": "species index"}),
        "species_name": ("species", np.array(names, dtype=object), {"long_name": "species name"}),
        "pair": (
            "pair",
            np.array([f"{i}-{j}" for i, j in mixture.pairs], dtype=object),
            {"long_name": "unordered pair of species i-j, i <= j"},
        ),
    }
    return out, coords


__all__ = [
    "MAX_SPECIES",
    "SPECIES_LONG_NAMES",
    "SPECIES_UNITS",
    "assign_species",
    "check_mixture",
    "core_laws",
    "from_json",
    "law_params",
    "max_law_error",
    "observed",
    "species_counts",
    "species_variables",
    "to_json",
]
