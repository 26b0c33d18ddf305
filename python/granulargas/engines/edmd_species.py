"""EDMD of a mixture (:class:`granulargas.mixture.Mixture`): the checks of a mixture's run, its
engine, its per-species observables, its GSD particle fields and the attributes of its result
(the EDMD side of :mod:`granulargas.engines.species`, which DSMC shares).

Units (the engine's, ``granulargas-core::edmd::species``): lengths in the largest diameter
σ_max (the cells are sized by it), masses in the mean mass m̄ = Σ x_i m_i, velocities in
(T0/m̄)^{1/2} with T0 the initial temperature of the mixture (T = Σ x_i T_i,
T_i = m_i⟨v_i²⟩/3), the packing fraction φ = (π/6) n Σ x_i σ_i³, and time in τ_c(0) = 1/ν0
with the Enskog frequency of the mixture at T0, ν0 = n Σ_ij x_i x_j χ_ij σ_ij²
(8π T0/μ_ij)^{1/2} (:func:`enskog_frequency`), χ_ij the BMCSL contact value
(:meth:`granulargas.mixture.Mixture.contact_values`). One species: the monodisperse units
(the Carnahan–Starling g2), and the run is the monodisperse one bit for bit.

Limits: a diameter ratio σ_max/σ_min of at most :data:`MAX_DIAMETER_RATIO`, φ below the close
packing of spheres of σ_max, :func:`lattice_limit` (the initial lattice holds spheres of the
largest diameter), and the engine's own initial state only (no drive, ``initial``,
``positions`` or ``velocities``). The structure observables
(:mod:`granulargas.engines.structure`) are those of the mixture as a whole, every particle
counted alike, lengths in σ_max.

Layer 3 (engines): imports the foundation, the mechanics (:mod:`granulargas.mixture`), the
theory (:mod:`granulargas.theory.dense`) and :mod:`granulargas.engines.species`.
"""

from __future__ import annotations

import math

import numpy as np

from granulargas import _core
from granulargas.engines import species as mixtures
from granulargas.mixture import Mixture

#: The largest diameter ratio σ_max/σ_min (the engine's ``MAX_DIAMETER_RATIO``: the cells
#: are sized by σ_max, so a cell holds up to (σ_max/σ_min)³ times as many small spheres as a
#: monodisperse gas of the same φ; at 4 and φ = 1/2 some 61 per cell).
MAX_DIAMETER_RATIO = 4.0


def reduced_diameters(mixture: Mixture) -> np.ndarray:
    """σ_i/σ_max (float64, shape (n_species,))."""
    d = np.asarray(mixture.diameters, dtype=float)
    return d / d.max()


def volume_fraction_factor(mixture: Mixture) -> float:
    """Σ x_i σ_i³/σ_max³, the mean volume of a sphere over that of the largest (1 for one
    species): φ = (π/6) n σ_max³ times it."""
    return float(np.dot(mixture.fractions, reduced_diameters(mixture) ** 3))


def lattice_limit(mixture: Mixture) -> float:
    """The highest φ at which the initial lattice can hold spheres of σ_max: their close
    packing, (π √2/6) Σ x_i σ_i³/σ_max³ (the lattices of a few particles reach less)."""
    s = reduced_diameters(mixture)
    return math.pi * math.sqrt(2.0) / 6.0 * float(np.dot(mixture.fractions, s**3))


def enskog_frequency(mixture: Mixture, packing_fraction: float) -> float:
    """ν0 = 1/τ_c(0) in (T0/m̄)^{1/2}/σ_max: n Σ_ij x_i x_j χ_ij σ_ij² (8π/μ_ij)^{1/2} with
    n σ_max³ = 6 φ/(π Σ x_i σ_i³)."""
    s = reduced_diameters(mixture)
    x, m = mixture.fractions, mixture.masses
    n = 6.0 * packing_fraction / (math.pi * float(np.dot(x, s**3)))
    sij = 0.5 * np.add.outer(s, s)
    mu = np.outer(m, m) / np.add.outer(m, m)
    chi = mixture.contact_values(packing_fraction)
    return n * float(np.sum(np.outer(x, x) * chi * sij**2 * np.sqrt(8.0 * math.pi / mu)))


def check_run(mixture, restitution, drive, initial, positions, velocities) -> Mixture:
    """The mixture of a run, refusing what a mixture's EDMD run does not take (``ValueError``
    naming the parameter and what is allowed)."""
    mixture = mixtures.check_mixture(mixture)
    if restitution is not None:
        raise ValueError(
            "restitution must be None with a mixture: the mixture holds the law of each pair "
            "(Mixture(species, restitution=...))"
        )
    ratio = float(np.max(mixture.diameters) / np.min(mixture.diameters))
    if ratio > MAX_DIAMETER_RATIO:
        raise ValueError(
            f"mixture: a diameter ratio σ_max/σ_min = {ratio:g} is out of range for EDMD; "
            f"allowed: at most {MAX_DIAMETER_RATIO:g} (the cells are sized by the largest "
            "diameter, and smaller spheres crowd them)"
        )
    if not drive.is_free:
        raise ValueError("drive: a driven mixture is not supported (free cooling only)")
    if positions is not None or velocities is not None or not initial.is_native:
        raise ValueError(
            "initial, positions and velocities: a mixture starts from the engine's melted "
            "lattice and a Maxwellian of each species at T0 only"
        )
    return mixture


def check_packing_fraction(mixture: Mixture, packing_fraction: float) -> None:
    """Refuse a φ at or above :func:`lattice_limit` (``ValueError`` naming the limit)."""
    limit = lattice_limit(mixture)
    if packing_fraction >= limit:
        raise ValueError(
            f"packing_fraction = {packing_fraction:g} is out of range for this mixture; "
            f"allowed: below {limit:.4g} = (π √2/6) Σ x_i σ_i³/σ_max³ (the initial lattice "
            "holds spheres of the largest diameter)"
        )


def engine(mixture: Mixture, n: int, phi: float, seed: int, tc: float, cell: float,
           equilibration: float):  # fmt: skip
    """The core engine of a mixture's run (species by
    :func:`granulargas.engines.species.assign_species`)."""
    check_packing_fraction(mixture, phi)
    return _core.Edmd.mixture(
        mixtures.assign_species(mixture, n), mixture.masses.tolist(),
        mixture.diameters.tolist(), mixture.fractions.tolist(), mixtures.core_laws(mixture),
        phi, seed, tc, cell, equilibration,
    )  # fmt: skip


def observed(engine_, bins: int, c_max: float, n_particles: int) -> dict:
    """The per-species fields of an observation now ({} for one species' monodisperse
    run)."""
    raw = engine_.observe_species(bins, c_max)
    return {} if raw is None else mixtures.observed(raw, n_particles)


def snapshot_particles(frame, mixture: Mixture, species: np.ndarray) -> None:
    """Set a GSD frame's ``particles/types`` (the species' names, or their indices),
    ``typeid`` (the species of each particle), ``diameter`` (σ_max) and ``mass`` (m̄)."""
    names = [s.name or str(k) for k, s in enumerate(mixture.species)]
    sp = np.asarray(species, dtype=np.uint32)
    frame.particles.types = names
    frame.particles.typeid = sp
    frame.particles.diameter = reduced_diameters(mixture)[sp].astype(np.float32)
    frame.particles.mass = np.asarray(mixture.masses, dtype=float)[sp].astype(np.float32)


def dataset(ds, members, params):
    """The result ``ds`` with a mixture's per-species variables, its ``mixture`` attribute and
    its own ``g2`` (χ of the largest pair), ``length_unit_sigma`` (1/ν0: (T0/m̄)^{1/2}
    τ_c(0) in σ_max) and ``z_bmcsl`` (:func:`bmcsl_z`; ``z_carnahan_starling`` stays that of
    one species at φ); ``ds`` itself without a mixture."""
    import json

    if params.get("mixture") is None:
        return ds
    mix = Mixture.from_dict(params["mixture"])
    variables, coords = mixtures.species_variables(members, mix)
    ds = ds.assign_coords(coords).assign(variables)
    phi = params["packing_fraction"]
    big = int(np.argmax(mix.diameters))
    ds.attrs["mixture"] = json.dumps(params["mixture"])
    ds.attrs["g2"] = float(mix.contact_values(phi)[big, big])
    ds.attrs["length_unit_sigma"] = 1.0 / enskog_frequency(mix, phi)
    ds.attrs["z_bmcsl"] = bmcsl_z(mix, phi)
    return ds


def bmcsl_z(mixture: Mixture, packing_fraction: float) -> float:
    """The compressibility factor Z = p/(n T) of the hard-sphere fluid mixture at φ by the
    virial route, 1 + (2π/3) n Σ_ij x_i x_j σ_ij³ χ_ij with the BMCSL contact values
    (:meth:`granulargas.mixture.Mixture.contact_values`): the BMCSL equation of state, and for
    one species Carnahan–Starling's; the elastic reference of a mixture's ``pressure``."""
    s = reduced_diameters(mixture)
    x = mixture.fractions
    n = 6.0 * packing_fraction / (math.pi * float(np.dot(x, s**3)))
    sij = 0.5 * np.add.outer(s, s)
    chi = mixture.contact_values(packing_fraction)
    return 1.0 + 2.0 * math.pi / 3.0 * n * float(np.sum(np.outer(x, x) * sij**3 * chi))


__all__ = [
    "MAX_DIAMETER_RATIO",
    "bmcsl_z",
    "check_packing_fraction",
    "check_run",
    "dataset",
    "engine",
    "enskog_frequency",
    "lattice_limit",
    "observed",
    "reduced_diameters",
    "snapshot_particles",
    "volume_fraction_factor",
]
