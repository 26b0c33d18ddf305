"""Granular mixtures: species of different mass, size and material, and the restitution law
of each pair of species.

A :class:`Mixture` holds its :class:`Species` (mass, diameter, number fraction x_i, an
optional :class:`~granulargas.contact.Material`) and one restitution law
(:class:`granulargas.models.RestitutionLaw`) per unordered pair of species: one law for all
pairs, a law given for each pair, or, from the species' materials, the viscoelastic law of
the :class:`~granulargas.contact.Contact` of two different spheres. A mixture of one species
is the monodisperse gas of the rest of the package, in the same units.

Units
-----
* Mass: the species' masses may be given in any one unit; the mixture's unit of mass is the
  mean mass m̄ = Σ_i x_i m_i, and :attr:`Mixture.masses` are m_i/m̄ (one species: m = 1).
* Length: the diameters σ_i are in any one unit of length (the engines' unit; the kinetic
  theory depends only on their ratios). σ_ij = (σ_i + σ_j)/2.
* Temperature: T0, the initial temperature of the mixture, T = Σ_i x_i T_i with
  T_i = m_i⟨v_i²⟩/3; temperatures are T/T0.
* Velocity: (T0/m̄)^{1/2}; a pair's law ε_ij(v) is met at the normal relative speed v of the
  pair in this unit (one species: the monodisperse (T0/m)^{1/2}, so that a law means the same
  in a mixture of one species as in the monodisperse gas).
* Time: τ_c(0) = 1/ν0, ν0 the mean collision frequency per particle at T0 with every
  T_i = T0 (the dilute gas):

      ν0 = Σ_ij x_i ν_ij,  ν_ij = n x_j π σ_ij² ⟨g⟩_ij = n x_j σ_ij² (8π T0/μ_ij)^{1/2},

  ⟨g⟩_ij = (8 T0/(π μ_ij))^{1/2} the mean relative speed of two Maxwellians at T0 and
  μ_ij = m_i m_j/(m_i + m_j) the reduced mass (:meth:`Mixture.collision_time`). One species:
  μ = m/2, ν0 = 4 π^{1/2} n σ² (T0/m)^{1/2}, the monodisperse τ_c(0).

Pair laws from materials
------------------------
``restitution=None`` or ``"materials"``: every species needs a material; ``length`` [m] is
the unit of the diameters and ``T0`` [J] the initial temperature. Species i is a sphere of
radius R_i = σ_i ``length``/2 and mass M_i = (π/6) ρ_i (σ_i ``length``)³ [kg] (the given
masses must be in these proportions: :meth:`Species.of_material`); the pair's contact
(:class:`~granulargas.contact.Contact` ``(material_i, R_i, R_j, material_j)``) has
R_eff = R_i R_j/(R_i + R_j), m_eff = M_i M_j/(M_i + M_j), the effective modulus and the
compliance-weighted dissipative constant A_ij of two materials, κ_ij, and so
β = A_ij κ_ij^{2/5} v^{1/5} at an impact speed v [m/s]. In the mixture's velocity unit
(T0/m̄)^{1/2}, m̄ = Σ x_k M_k [kg], the pair's law is
:class:`~granulargas.models.Viscoelastic` with δ_ij = A_ij κ_ij^{2/5} (T0/m̄)^{1/10} (one
species: :meth:`granulargas.models.Viscoelastic.from_contact`'s δ).

Layer 1 (mechanics): imports :mod:`granulargas.contact`, :mod:`granulargas.models` and the
foundation.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from granulargas import checks, models
from granulargas.contact import Contact, Material

#: How far the fractions' sum may be from 1 (relative), and the given masses from the
#: materials' proportions.
FRACTION_TOLERANCE = 1e-9
MASS_TOLERANCE = 1e-6

#: The ``restitution`` that derives every pair's law from the species' materials.
MATERIALS = "materials"


@dataclass(frozen=True)
class Species:
    """One species of a mixture.

    Parameters
    ----------
    mass : float
        > 0, finite, in any unit common to the mixture's species (module docstring).
    diameter : float
        > 0, finite, in the mixture's unit of length.
    fraction : float
        The number fraction x_i, in (0, 1].
    material : granulargas.contact.Material, optional
        What the species is made of (needed for pair laws from materials).
    name : str, optional
        A label (e.g. ``"glass"``, ``"large"``).
    """

    mass: float
    diameter: float
    fraction: float
    material: Material | None = None
    name: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "mass", checks.scalar("mass", self.mass, low=0.0, low_open=True))
        object.__setattr__(
            self, "diameter", checks.scalar("diameter", self.diameter, low=0.0, low_open=True)
        )
        object.__setattr__(
            self,
            "fraction",
            checks.scalar("fraction", self.fraction, low=0.0, high=1.0, low_open=True),
        )
        if isinstance(self.material, Mapping):
            object.__setattr__(self, "material", Material(**self.material))
        if self.material is not None and not isinstance(self.material, Material):
            raise ValueError(
                "material must be a granulargas.contact.Material or None, got "
                f"{type(self.material).__name__}"
            )
        if self.name is not None and not isinstance(self.name, str):
            raise ValueError(f"name must be a string or None, got {type(self.name).__name__}")

    @classmethod
    def of_material(cls, material: Material, diameter: float, fraction: float, name=None):
        """A sphere of ``material`` and ``diameter`` [m, or the mixture's unit of length]:
        mass (π/6) ρ diameter³ [kg if the diameter is in m; only the ratios matter]."""
        if not isinstance(material, Material):
            raise ValueError("material must be a granulargas.contact.Material")
        d = checks.scalar("diameter", diameter, low=0.0, low_open=True)
        mass = checks.finite("mass", math.pi / 6.0 * material.density * d**3, "diameter")
        return cls(mass, d, fraction, material, name)

    def to_dict(self) -> dict:
        """The species as plain data; :meth:`from_dict` inverts it."""
        out = {"mass": self.mass, "diameter": self.diameter, "fraction": self.fraction}
        if self.material is not None:
            out["material"] = dataclasses.asdict(self.material)
        if self.name is not None:
            out["name"] = self.name
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> Species:
        """The species of :meth:`to_dict`'s form."""
        if not isinstance(d, Mapping):
            raise ValueError(f"a species must be a table (dict), got {type(d).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{', '.join(unknown)} is no parameter of a species")
        return cls(**d)


class Mixture:
    """Species and the restitution law of each pair of them (module docstring for the units).

    Parameters
    ----------
    species : sequence of Species
        At least one; the fractions must sum to 1.
    restitution : RestitutionLaw, mapping, "materials" or None
        One law for every pair; or a mapping ``{(i, j): law}`` with a law for every unordered
        pair of species indices (``(i, j)`` and ``(j, i)`` are one pair; giving both with
        different laws is refused); or ``None``/``"materials"`` (the default): each pair's
        viscoelastic law from the species' materials.
    T0 : float, optional
        The initial temperature [J]; only, and then required, for laws from materials.
    length : float, optional
        The unit of the diameters [m]; only, and then required, for laws from materials.
    """

    def __init__(self, species, restitution=None, *, T0=None, length=None):
        if isinstance(species, Species) or not isinstance(species, Sequence) or not species:
            raise ValueError("species must be a non-empty sequence of granulargas.mixture.Species")
        for k, s in enumerate(species):
            if not isinstance(s, Species):
                raise ValueError(
                    f"species[{k}] must be a granulargas.mixture.Species, got {type(s).__name__}"
                )
        self._species = tuple(species)
        total = math.fsum(s.fraction for s in self._species)
        if abs(total - 1.0) > FRACTION_TOLERANCE:
            raise ValueError(
                f"fraction: the species' fractions must sum to 1, got {total!r} "
                f"({' + '.join(repr(s.fraction) for s in self._species)})"
            )
        self._fractions = np.array([s.fraction for s in self._species])
        self._fractions.setflags(write=False)
        self._given_mass_unit = math.fsum(s.fraction * s.mass for s in self._species)
        masses = np.array([s.mass / self._given_mass_unit for s in self._species])
        masses.setflags(write=False)
        self._masses = masses
        self._T0 = self._length = None
        self._source = "law"
        if restitution is None or (isinstance(restitution, str) and restitution == MATERIALS):
            self._source = MATERIALS
            self._laws = self._laws_from_materials(T0, length)
        else:
            for key, value in (("T0", T0), ("length", length)):
                if value is not None:
                    raise ValueError(
                        f"{key} applies only to pair laws from materials "
                        "(restitution = 'materials')"
                    )
            if isinstance(restitution, Mapping):
                self._source = "pairs"
                self._laws = self._laws_from_mapping(restitution)
            else:
                law = models.check_law("restitution", restitution)
                self._laws = {pair: law for pair in self.pairs}

    # -- the pair laws ----------------------------------------------------------------------

    def _index(self, name: str, i) -> int:
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise ValueError(f"{name} must be a species index (int), got {i!r}")
        if not 0 <= int(i) < self.n_species:
            raise ValueError(f"{name} = {int(i)} is no species; allowed: 0 … {self.n_species - 1}")
        return int(i)

    def _laws_from_mapping(self, mapping: Mapping) -> dict:
        laws: dict = {}
        for key, law in mapping.items():
            if not (isinstance(key, tuple) and len(key) == 2):
                raise ValueError(
                    f"restitution: a pair's key must be a tuple (i, j) of species indices, "
                    f"got {key!r}"
                )
            i = self._index(f"restitution: the pair {key!r}'s index", key[0])
            j = self._index(f"restitution: the pair {key!r}'s index", key[1])
            pair = (min(i, j), max(i, j))
            law = models.check_law(f"restitution[{key!r}]", law)
            if pair in laws and laws[pair] != law:
                raise ValueError(
                    f"restitution: the pair {pair} is given twice with different laws "
                    f"({laws[pair].label()} and {law.label()}); a pair's law is symmetric"
                )
            laws[pair] = law
        missing = [p for p in self.pairs if p not in laws]
        if missing:
            raise ValueError(
                f"restitution: no law for the pair{'s' if len(missing) > 1 else ''} "
                f"{', '.join(map(str, missing))}; give one for every pair (i, j), i <= j"
            )
        return {p: laws[p] for p in self.pairs}

    def _laws_from_materials(self, T0, length) -> dict:
        lacking = [k for k, s in enumerate(self._species) if s.material is None]
        if lacking:
            raise ValueError(
                f"restitution: pair laws from materials need a material for every species; "
                f"species {', '.join(map(str, lacking))} has none (or give restitution = a law, "
                "or a law per pair)"
            )
        if T0 is None or length is None:
            raise ValueError(
                "T0 [J] and length [m] (the unit of the diameters) are required for pair laws "
                "from materials"
            )
        self._T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        self._length = checks.scalar("length", length, low=0.0, low_open=True)
        kg = np.array([self.contact(k, k).mass1 for k in range(self.n_species)])
        mean_kg = float(self._fractions @ kg)
        for k, s in enumerate(self._species):
            want = kg[k] / mean_kg
            if abs(self._masses[k] - want) > MASS_TOLERANCE * want:
                raise ValueError(
                    f"mass of species {k} = {s.mass!r} disagrees with its material: "
                    f"its density and diameter give {want:.9g} mean masses, the given mass "
                    f"{float(self._masses[k]):.9g} (Species.of_material builds it)"
                )
        unit = (self._T0 / mean_kg) ** 0.1
        laws = {}
        for i, j in self.pairs:
            c = self.contact(i, j)
            delta = checks.finite("delta", c.A * c.kappa**0.4 * unit, "T0, length or the materials",
                                  positive=False)  # fmt: skip
            laws[(i, j)] = models.Viscoelastic(delta)
        return laws

    def contact(self, i: int, j: int) -> Contact:
        """The contact of a sphere of species ``i`` with one of species ``j`` (SI units; only
        for a mixture whose laws come from materials)."""
        i, j = self._index("i", i), self._index("j", j)
        if self._length is None:
            raise ValueError(
                "contact: the mixture's pair laws are not from materials (no length, T0)"
            )
        si, sj = self._species[i], self._species[j]
        return Contact(
            si.material, si.diameter * self._length / 2.0, sj.diameter * self._length / 2.0,
            None if sj.material == si.material else sj.material,
        )  # fmt: skip

    def law(self, i: int, j: int) -> models.RestitutionLaw:
        """The restitution law of the pair (i, j) (= that of (j, i))."""
        i, j = self._index("i", i), self._index("j", j)
        return self._laws[(min(i, j), max(i, j))]

    @property
    def laws(self) -> dict:
        """{(i, j): law} for the pairs i <= j."""
        return dict(self._laws)

    @property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        """The unordered pairs (i, j), i <= j."""
        return tuple(itertools.combinations_with_replacement(range(self.n_species), 2))

    @property
    def constant(self) -> bool:
        """Whether every pair's ε is a constant (``law.constant_epsilon`` not None)."""
        return all(law.constant_epsilon is not None for law in self._laws.values())

    # -- the species ------------------------------------------------------------------------

    @property
    def species(self) -> tuple[Species, ...]:
        """The species, in their order (their indices i are the pairs')."""
        return self._species

    @property
    def n_species(self) -> int:
        """How many species."""
        return len(self._species)

    @property
    def fractions(self) -> np.ndarray:
        """x_i (float64, shape (n_species,), read-only)."""
        return self._fractions

    @property
    def masses(self) -> np.ndarray:
        """m_i/m̄, m̄ = Σ x_i m_i (float64, shape (n_species,), read-only)."""
        return self._masses

    @property
    def diameters(self) -> np.ndarray:
        """σ_i in the mixture's unit of length (float64, shape (n_species,))."""
        return np.array([s.diameter for s in self._species])

    @property
    def T0(self) -> float | None:
        """The initial temperature [J] of a mixture whose laws come from materials."""
        return self._T0

    @property
    def length(self) -> float | None:
        """The unit of the diameters [m] of a mixture whose laws come from materials."""
        return self._length

    def mass(self, i: int) -> float:
        """m_i/m̄."""
        return float(self._masses[self._index("i", i)])

    def reduced_mass(self, i: int, j: int) -> float:
        """m_i m_j/(m_i + m_j) in units of m̄ (symmetric; m̄/2 for one species)."""
        mi, mj = self.mass(i), self.mass(j)
        return mi * mj / (mi + mj)

    def mass_ratio(self, i: int, j: int) -> float:
        """μ_ij = m_i/(m_i + m_j) (Garzó & Dufty's notation: μ_ji = m_j/(m_i + m_j) is the
        share of the momentum exchange species i takes in a collision with j)."""
        mi, mj = self.mass(i), self.mass(j)
        return mi / (mi + mj)

    def sigma(self, i: int, j: int) -> float:
        """σ_ij = (σ_i + σ_j)/2, the distance of the centres at contact."""
        return 0.5 * (self._species[self._index("i", i)].diameter
                      + self._species[self._index("j", j)].diameter)  # fmt: skip

    def frequency_factor(self) -> float:
        """Σ_ij x_i x_j σ_ij² (8π/μ_ij)^{1/2} (μ_ij in m̄, σ in the unit of length): ν0 over
        n (T0/m̄)^{1/2} (module docstring; 4 π^{1/2} σ² for one species)."""
        x = self._fractions
        return math.fsum(
            x[i] * x[j] * self.sigma(i, j) ** 2 * math.sqrt(8.0 * math.pi / self.reduced_mass(i, j))
            for i in range(self.n_species)
            for j in range(self.n_species)
        )

    def collision_time(self, density: float) -> float:
        """τ_c(0) = 1/ν0 at number ``density`` n [per unit length cubed] (dilute gas), in
        units of length × (m̄/T0)^{1/2}; for one species 1/(4 π^{1/2} n σ²)."""
        n = checks.scalar("density", density, low=0.0, low_open=True)
        return 1.0 / (n * self.frequency_factor())

    def contact_values(self, packing_fraction: float) -> np.ndarray:
        """χ_ij, the pair correlation at contact of species i and j in a hard-sphere fluid
        mixture of packing fraction φ = (π/6) n Σ x_k σ_k³ (Boublík; Mansoori, Carnahan,
        Starling & Leland, BMCSL):

            χ_ij = 1/(1 − φ) + 3 ξ2 d_ij/(1 − φ)² + 2 ξ2² d_ij²/(1 − φ)³,
            ξ2 = φ Σ x_k σ_k²/Σ x_k σ_k³,  d_ij = σ_i σ_j/(σ_i + σ_j),

        the Enskog factor of the pair's collision rate; for equal diameters the
        Carnahan–Starling (1 − φ/2)/(1 − φ)³ it equals, computed as that (as the EDMD engine
        does, so that a mixture of one species has the monodisperse time unit bit for bit).
        float64, shape (n_species, n_species); φ in [0, 1)."""
        phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=1.0,
                            high_open=True)  # fmt: skip
        x, s = self._fractions, self.diameters
        if np.all(s == s[0]):
            return np.full((s.size, s.size), (1.0 - 0.5 * phi) / (1.0 - phi) ** 3)
        xi2 = phi * float(x @ s**2) / float(x @ s**3)
        d = s[:, None] * s[None, :] / (s[:, None] + s[None, :])
        g = 1.0 - phi
        return 1.0 / g + 3.0 * xi2 * d / g**2 + 2.0 * xi2**2 * d**2 / g**3

    # -- serialised form ----------------------------------------------------------------------

    def to_dict(self) -> dict:
        """The mixture as plain data: ``species`` (a list of :meth:`Species.to_dict`), and
        ``restitution`` (one law's dict, or ``"materials"`` with ``T0`` and ``length``) or
        ``pairs`` (a list of ``[i, j, law dict]``). :meth:`from_dict` inverts it."""
        out: dict = {"species": [s.to_dict() for s in self._species]}
        if self._source == MATERIALS:
            out.update(restitution=MATERIALS, T0=self._T0, length=self._length)
        elif self._source == "pairs":
            out["pairs"] = [[i, j, law.to_dict()] for (i, j), law in self._laws.items()]
        else:
            out["restitution"] = next(iter(self._laws.values())).to_dict()
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> Mixture:
        """The mixture of :meth:`to_dict`'s form."""
        if not isinstance(d, Mapping):
            raise ValueError(f"a mixture must be a table (dict), got {type(d).__name__}")
        unknown = sorted(set(d) - {"species", "restitution", "pairs", "T0", "length"})
        if unknown:
            raise ValueError(f"{', '.join(unknown)} is no key of a mixture")
        if "species" not in d:
            raise ValueError("a mixture needs species")
        raw = d["species"]
        if not isinstance(raw, Sequence) or isinstance(raw, (str, Mapping)):
            raise ValueError("species must be a list of species tables")
        species = [Species.from_dict(s) for s in raw]
        if "pairs" in d and "restitution" in d:
            raise ValueError("a mixture takes restitution or pairs, not both")
        if "pairs" in d:
            pairs = {}
            for entry in d["pairs"]:
                if not (isinstance(entry, Sequence) and len(entry) == 3):
                    raise ValueError(f"pairs: each entry must be [i, j, law], got {entry!r}")
                pairs[(entry[0], entry[1])] = models.from_dict(dict(entry[2]))
            return cls(species, pairs)
        restitution = d.get("restitution", MATERIALS)
        if restitution == MATERIALS:
            return cls(species, MATERIALS, T0=d.get("T0"), length=d.get("length"))
        return cls(species, models.from_dict(dict(restitution)))

    def __eq__(self, other):
        if not isinstance(other, Mixture):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash(repr(self.to_dict()))

    def __repr__(self) -> str:
        parts = ", ".join(
            f"{s.name or k}: m = {self._masses[k]:g}, σ = {s.diameter:g}, x = {s.fraction:g}"
            for k, s in enumerate(self._species)
        )
        return f"Mixture({parts}; {self._source})"


__all__ = ["FRACTION_TOLERANCE", "MASS_TOLERANCE", "MATERIALS", "Mixture", "Species"]


# ---------------------------------------------------------------------------------------------
# the TOML form
# ---------------------------------------------------------------------------------------------

#: The keys of a mixture's TOML table (:func:`from_toml`) and of each of its species' tables.
TOML_KEYS = ("species", "restitution", "pairs", "T0", "length")
TOML_SPECIES_KEYS = ("name", "mass", "diameter", "fraction", "material")
#: A species' name in the TOML form: it names the species in the pair keys (``"big-small"``)
#: and in a sweep's axes (``mass_big``).
TOML_NAME = r"[A-Za-z][A-Za-z0-9_]*"


def _keyed(where: str, exc: Exception, names) -> ValueError:
    """``exc`` as a ``ValueError`` naming its key: ``where.name ...`` when the message starts
    with one of ``names`` (the checks name their parameter first), else ``where: ...``."""
    text = str(exc)
    head = next((n for n in names if text.startswith((f"{n} ", f"{n}:"))), None)
    return ValueError(f"{where}.{text}" if head else f"{where}: {text}")


def law_from_toml(where: str, table, base=None) -> models.RestitutionLaw:
    """The restitution law of a TOML law table at key ``where`` (for messages): ``kind`` (a
    registered kind, :func:`granulargas.models.kinds`) and the kind's parameters, as a sweep's
    ``[law]`` table, or the short forms ``{epsilon = ε}`` (constant) and ``{delta = δ}``
    (viscoelastic, with optional ``method``, ``end``); a table law's points may come from
    ``file``, a CSV of v, epsilon (:meth:`granulargas.models.Tabulated.from_csv`; relative to
    ``base``, a folder). A key the kind does not take, or one it lacks, is refused naming it."""
    if not isinstance(table, Mapping):
        raise ValueError(
            f'{where} must be a law table such as {{kind = "constant", epsilon = 0.9}}, '
            f"got {table!r}"
        )
    d = dict(table)
    kind = d.pop("kind", None)
    if kind is None:
        if ("delta" in d) == ("epsilon" in d):
            raise ValueError(
                f"{where} needs kind (a restitution law: {', '.join(models.kinds())}), or "
                "exactly one of delta (viscoelastic) and epsilon (constant)"
            )
        kind = "viscoelastic" if "delta" in d else "constant"
    try:
        params = dict(models.law_parameters(kind))
    except ValueError as exc:
        raise ValueError(f"{where}.kind: {exc}") from None
    if "file" in d:
        if not {"v", "epsilon"} <= set(params):
            raise ValueError(f"{where}.file is for a table law; kind = {kind!r} takes no points")
        if "v" in d or "epsilon" in d:
            raise ValueError(f"{where}.file gives the points: not also v, epsilon")
        from pathlib import Path

        path = Path(d.pop("file"))
        path = path if base is None or path.is_absolute() else Path(base) / path
        try:
            points = models.Tabulated.from_csv(path, d.get("outside", "hold"))
        except (ValueError, OSError) as exc:
            raise ValueError(f"{where}.file: {exc}") from None
        d.update(v=list(points.v), epsilon=list(points.epsilon))
    extra = [k for k in d if k not in params]
    if extra:
        raise ValueError(
            f"{where}.{extra[0]} is no parameter of kind = {kind!r}; allowed: {', '.join(params)}"
        )
    missing = [k for k, required in params.items() if required and k not in d]
    if missing:
        raise ValueError(f"{where}: kind = {kind!r} needs {', '.join(missing)}")
    try:
        return models.from_dict({"restitution": kind, **d})
    except (ValueError, TypeError) as exc:
        raise _keyed(where, exc, params) from None


def _species_from_toml(where: str, table) -> Species:
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a species table ([[mixture.species]]), got {table!r}")
    extra = [k for k in table if k not in TOML_SPECIES_KEYS]
    if extra:
        raise ValueError(
            f"{where}.{extra[0]} is no key of a species; allowed: {', '.join(TOML_SPECIES_KEYS)}"
        )
    name = table.get("name")
    if name is not None:
        import re

        if not (isinstance(name, str) and re.fullmatch(TOML_NAME, name)):
            raise ValueError(
                f"{where}.name = {name!r} is not allowed: a name is letters, digits and _, "
                "starting with a letter (it names the species in pair keys and sweep axes)"
            )
    for k in ("diameter", "fraction"):
        if k not in table:
            raise ValueError(f"{where} needs {k}")
    material = table.get("material")
    if material is not None:
        fields = [f.name for f in dataclasses.fields(Material)]
        if not isinstance(material, Mapping):
            raise ValueError(
                f"{where}.material must be a table of {', '.join(fields)}, got {material!r}"
            )
        extra = [k for k in material if k not in fields]
        lacking = [k for k in fields if k not in material]
        if extra or lacking:
            raise ValueError(
                f"{where}.material takes {', '.join(fields)}"
                + (f"; {', '.join(extra)} is none of them" if extra else "")
                + (f"; missing {', '.join(lacking)}" if lacking else "")
            )
        try:
            material = Material(**material)
        except ValueError as exc:
            raise _keyed(f"{where}.material", exc, fields) from None
    try:
        if "mass" not in table:
            if material is None:
                raise ValueError(
                    f"{where} needs mass (> 0), or a material (its mass is then "
                    "(pi/6) density diameter^3)"
                )
            return Species.of_material(material, table["diameter"], table["fraction"], name)
        return Species(table["mass"], table["diameter"], table["fraction"], material, name)
    except ValueError as exc:
        if str(exc).startswith(where):
            raise
        raise _keyed(where, exc, ("mass", "diameter", "fraction")) from None


def from_toml(table, *, key: str = "mixture", base=None) -> Mixture:
    """The mixture of its TOML table (a dict as ``tomllib`` reads the ``[mixture]`` table;
    ``key`` names it in messages, ``base`` is the folder of relative law files)::

        [mixture]
        restitution = {kind = "constant", epsilon = 0.9}   # one law for every pair, or
        # restitution = "materials" with T0 [J] and length [m]: the laws from the materials
        [[mixture.species]]
        name = "big"                   # optional: letters, digits, _; unique
        mass = 8.0                     # > 0 (any unit); optional with a material
        diameter = 2.0                 # > 0
        fraction = 0.5                 # the number fraction; the fractions sum to 1
        # material = {young = 6.3e10, poisson = 0.24, eta1 = 1e3, eta2 = 1e3, density = 2500}
        [[mixture.species]]
        name = "small"
        mass = 1.0
        diameter = 1.0
        fraction = 0.5

    or, instead of ``restitution``, a law per unordered pair of species, each key two species'
    names (or indices) joined by ``-``::

        [mixture.pairs]
        big-big = {epsilon = 0.9}
        big-small = {kind = "power", v_c = 0.5, exponent = 0.2}
        small-small = {delta = 0.1}

    A law table is :func:`law_from_toml`'s. Every problem is a ``ValueError`` naming its key
    (``mixture.species[1].mass = -1.0 is out of range; ...``): an unknown key, a mass or
    diameter <= 0, fractions not summing to 1, a pair law missing or given twice, a pair key
    naming no species, a name used twice."""
    if not isinstance(table, Mapping):
        raise ValueError(f"{key} must be a table ([{key}]), got {type(table).__name__}")
    extra = [k for k in table if k not in TOML_KEYS]
    if extra:
        raise ValueError(
            f"{key}.{extra[0]} is no key of a mixture; allowed: {', '.join(TOML_KEYS)}"
        )
    raw = table.get("species")
    if not raw or isinstance(raw, (str, Mapping)) or not isinstance(raw, Sequence):
        raise ValueError(f"{key} needs species: one [[{key}.species]] table per species")
    species = [_species_from_toml(f"{key}.species[{k}]", s) for k, s in enumerate(raw)]
    labels = [s.name or str(k) for k, s in enumerate(species)]
    names = [s.name for s in species if s.name is not None]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{key}.species: the name {twice[0]!r} is given twice; names are unique")
    total = math.fsum(s.fraction for s in species)
    if abs(total - 1.0) > FRACTION_TOLERANCE:
        raise ValueError(
            f"{key}.species[*].fraction: the fractions must sum to 1, got {total!r} "
            f"({' + '.join(repr(s.fraction) for s in species)})"
        )
    if ("restitution" in table) == ("pairs" in table):
        raise ValueError(
            f'{key} needs exactly one of restitution (one law for every pair, or "materials") '
            f"and [{key}.pairs] (a law per pair)"
        )
    if "pairs" in table:
        restitution = _pairs_from_toml(f"{key}.pairs", table["pairs"], labels, base)
    elif isinstance(table["restitution"], str):
        if table["restitution"] != MATERIALS:
            raise ValueError(
                f"{key}.restitution = {table['restitution']!r} is not allowed; allowed: a law "
                f"table, or {MATERIALS!r} (the laws from the species' materials)"
            )
        restitution = MATERIALS
    else:
        restitution = law_from_toml(f"{key}.restitution", table["restitution"], base)
    try:
        return Mixture(species, restitution, T0=table.get("T0"), length=table.get("length"))
    except ValueError as exc:
        raise _keyed(key, exc, ("T0", "length", "restitution")) from None


def _pairs_from_toml(where: str, table, labels, base) -> dict:
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a table of pair = law, got {table!r}")
    import re

    index = {label: k for k, label in enumerate(labels)}
    index.update({str(k): k for k in range(len(labels))})
    laws: dict = {}
    for pair_key, law in table.items():
        at = f"{where}.{pair_key}" if re.fullmatch(r"[\w-]+", pair_key) else f"{where}.{pair_key!r}"
        parts = pair_key.split("-")
        if len(parts) != 2:
            raise ValueError(
                f"{at}: a pair's key is two species joined by '-', such as {labels[0]}-{labels[-1]}"
            )
        unknown = [p for p in parts if p not in index]
        if unknown:
            raise ValueError(f"{at}: no species {unknown[0]!r}; species: {', '.join(labels)}")
        i, j = sorted(index[p] for p in parts)
        if (i, j) in laws:
            raise ValueError(f"{at}: the pair {labels[i]}-{labels[j]} is given twice")
        laws[(i, j)] = law_from_toml(f"{at}", law, base)
    every = itertools.combinations_with_replacement(range(len(labels)), 2)
    missing = [f"{labels[i]}-{labels[j]}" for i, j in every if (i, j) not in laws]
    if missing:
        raise ValueError(
            f"{where}: no law for the pair{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
            "give one for every pair of species (each with itself too)"
        )
    return laws


__all__ += ["TOML_KEYS", "TOML_NAME", "TOML_SPECIES_KEYS", "from_toml", "law_from_toml"]
