"""Restitution laws: ε(v_imp) as the kinetic theory and both engines take it, in the paper's
reduced units (m = 1, T0 = 1: a velocity is measured in units of (T0/m)^{1/2}, T0 the initial
temperature), so that for viscoelastic spheres β = δ v_imp^{1/5}.

One protocol, :class:`RestitutionLaw`. A law

* is called on impact speeds, ``law(v_imp)`` → ε (vectorised, any shape, float64);
* has one serialised form, :meth:`~RestitutionLaw.to_dict` → ``{"restitution": kind,
  **params}``, and :func:`from_dict` rebuilds it through a registry of the kinds (every
  subclass that sets ``kind`` registers itself, a user's own law included);
* says what the layers above need to know of its shape, not of its type:
  :attr:`~RestitutionLaw.breakpoints` (speeds where ε or a derivative jumps),
  :attr:`~RestitutionLaw.constant_epsilon` (ε if it does not depend on v);
* reaches the Rust engines through :meth:`~RestitutionLaw.core`: the two built-in laws
  natively, every other law as the core's table law, built once by sampling the law (the
  engines never call Python per collision) with a measured interpolation error
  (``law.core().max_error``).

The laws: :class:`Constant`, :class:`Viscoelastic` (eq. ``epsilon`` of the paper, by series,
Padé or the exact collision), :class:`PowerLaw` (e.g. ice, Bridges, Hatzes & Lin 1984),
:class:`Tabulated` (measured points, monotone cubic interpolation; :meth:`Tabulated.from_csv`),
:class:`ElasticPlastic` (Thornton 1997), and :func:`from_callable` for any Python function.

Layer 1 (mechanics), above :mod:`granulargas.restitution` and :mod:`granulargas.contact`:
imports only those and the foundation.
"""

from __future__ import annotations

import abc
import csv
import inspect
import math
import pathlib
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from granulargas import _core, checks
from granulargas.contact import Contact
from granulargas.kinds import Registry
from granulargas.restitution import MODEL_METHODS

#: Impact speeds a table law covers unless a law says otherwise (reduced units): from
#: 2^-30 ≈ 9.3e-10 to 2^10 = 1024 thermal speeds of the initial state. Below, the core holds
#: ε of the low end (for a smooth law the difference is below its slope times 1e-9); above, it
#: holds the top end's ε (:attr:`RestitutionLaw.outside` ``"hold"``) or refuses the impact.
TABLE_V_MIN = 2.0**-30
TABLE_V_MAX = 2.0**10

#: The kinds of law :func:`from_dict` knows.
_REGISTRY = Registry("restitution", "law", identifier=True)

OUTSIDE = ("hold", "refuse")


class RestitutionLaw(abc.ABC):
    """The protocol of a restitution law ε(v_imp), and the base class of every law.

    A subclass sets the class attribute ``kind`` (its name in :func:`from_dict`; setting it
    registers the class), implements :meth:`evaluate` on a checked float64 array and
    :meth:`params` (its parameters as plain data, the keyword arguments of its constructor),
    and checks its parameters when it is built, naming the bad one. It may override
    :attr:`breakpoints`, :attr:`constant_epsilon`, :attr:`table_range`, :meth:`label` and
    :meth:`core`.

    A user's own law, e.g.::

        @dataclass(frozen=True)
        class Linear(models.RestitutionLaw):
            kind = "linear"
            slope: float
            def evaluate(self, v):
                return np.maximum(0.1, 1.0 - self.slope * v)
            def params(self):
                return {"slope": self.slope}

    runs in the theory and both engines (through the core's table law) and comes back from
    ``models.from_dict(law.to_dict())``.
    """

    #: Name of the law in its serialised form (``to_dict()["restitution"]``).
    kind: ClassVar[str]

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _REGISTRY.register(cls)

    # -- what a law implements ----------------------------------------------------------------

    @abc.abstractmethod
    def evaluate(self, v: np.ndarray) -> np.ndarray:
        """ε at impact speeds ``v`` (float64 array, finite, >= 0, reduced units), as an array
        of the same shape with values in (0, 1]. (Not named ``epsilon``: that is the
        parameter of :class:`Constant` and :class:`Tabulated`.)"""

    @abc.abstractmethod
    def params(self) -> dict:
        """The law's parameters as plain data (floats, strings, lists): its constructor's
        keyword arguments."""

    # -- what it may override -----------------------------------------------------------------

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Impact speeds (reduced units, > 0, increasing) where ε or one of its derivatives is
        not continuous: the table law and the quadratures of the theory split there."""
        return ()

    @property
    def constant_epsilon(self) -> float | None:
        """ε if it does not depend on the impact speed (then the theory's closed forms hold),
        else None."""
        return None

    #: What the engines do with an impact faster than the law covers: "hold" the top end's
    #: value, or "refuse" (an error naming the speed). Slower impacts are always held.
    outside: ClassVar[str] = "hold"

    @property
    def table_range(self) -> tuple[float, float]:
        """(v_min, v_max): the impact speeds (reduced units) the core's table covers."""
        return (TABLE_V_MIN, TABLE_V_MAX)

    def label(self) -> str:
        """A short human-readable description, e.g. for a report's provenance table."""
        inner = ", ".join(f"{k} = {v:g}" for k, v in self.params().items() if _is_number(v))
        return f"{self.kind} ({inner})" if inner else self.kind

    def core(self):
        """The law as the Rust core takes it (``granulargas._core.Law``), built once per law.
        By default the core's table law, sampled from :meth:`evaluate` at build time, with its
        measured interpolation error ``.max_error``."""
        cached = self.__dict__.get("_core_law")
        if cached is None:
            cached = self._build_core()
            object.__setattr__(self, "_core_law", cached)
        return cached

    def _build_core(self):
        v_min, v_max = self.table_range
        return _core.Law.table(
            self._table_source, [float(b) for b in self.breakpoints], v_min, v_max, self.outside
        )

    def _table_source(self, v):
        # what the core calls, once, with every node speed: ε as a float64 array
        return np.ascontiguousarray(self.evaluate(np.asarray(v, dtype=np.float64)), np.float64)

    # -- the same for every law -----------------------------------------------------------------

    def __call__(self, v_imp):
        """ε at impact velocities ``v_imp`` (reduced units, >= 0; any shape): float64 of the
        same shape (a float for a scalar)."""
        v = checks.array("v_imp", v_imp)
        return checks.shaped_like(np.asarray(self.evaluate(v), dtype=np.float64), v_imp)

    def to_dict(self) -> dict:
        """The law's one serialised form: ``{"restitution": kind, **params}`` (result
        attributes, checkpoints, sweep members, report runs); :func:`from_dict` inverts it."""
        return {"restitution": self.kind, **self.params()}

    @classmethod
    def from_params(cls, params: dict):
        """The law of a parameter dict; keys that are not the constructor's are ignored (a
        sweep member also holds n, seed, ...)."""
        names = [
            p.name
            for p in inspect.signature(cls).parameters.values()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        ]
        return cls(**{k: params[k] for k in names if k in params})


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def kinds() -> tuple[str, ...]:
    """The registered kinds of law (:func:`from_dict` knows them)."""
    return _REGISTRY.names()


def law_class(kind: str) -> type:
    """The class of a registered kind of law; ``ValueError`` naming the known kinds."""
    cls = _REGISTRY.get(kind)
    if cls is None:
        raise ValueError(f"restitution = {kind!r} is no known law; allowed: {', '.join(kinds())}")
    return cls


def law_parameters(kind: str) -> tuple[tuple[str, bool], ...]:
    """The parameters of a kind of law: (name, required) for each of its constructor's."""
    law_class(kind)  # an unknown kind refused in the laws' words
    return tuple(_REGISTRY.parameters(kind).items())


def check_law(name: str, law) -> RestitutionLaw:
    """``law`` if it is a restitution law, else a ``ValueError`` naming ``name``."""
    if not isinstance(law, RestitutionLaw):
        raise ValueError(
            f"{name} must be a restitution law (granulargas.models.RestitutionLaw, e.g. "
            f"granulargas.Constant, granulargas.Viscoelastic, granulargas.PowerLaw), "
            f"got {type(law).__name__}"
        )
    return law


# ---------------------------------------------------------------------------------------------
# the laws
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Constant(RestitutionLaw):
    """A constant restitution coefficient: ε(v) = ``epsilon`` in (0, 1] (dimensionless) for
    every impact speed (the paper's section 4 comparison; Haff's law)."""

    kind = "constant"
    epsilon: float

    def __post_init__(self):
        eps = checks.scalar("epsilon", self.epsilon, low=0.0, high=1.0, low_open=True)
        object.__setattr__(self, "epsilon", eps)

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        return np.full(np.shape(v), self.epsilon)

    def params(self) -> dict:
        return {"epsilon": float(self.epsilon)}

    @property
    def constant_epsilon(self) -> float:
        return float(self.epsilon)

    def label(self) -> str:
        return f"constant ε = {self.epsilon:g}"

    def _build_core(self):
        return _core.Law.constant(float(self.epsilon))


@dataclass(frozen=True)
class Viscoelastic(RestitutionLaw):
    """Viscoelastic spheres in reduced units: ε(v_imp) = ε(β = δ v_imp^{1/5}) (paper, eqs.
    ``epsilon``, ``epsC1C2``; Brilliantov & Pöschel 2000, section 2).

    Calling the law refuses impacts with β > 100
    (:data:`granulargas.restitution.BETA_LIMIT`), and with the series beyond β = 5/(6 C1) ≈ 0.72
    (:data:`granulargas.restitution.SERIES_BETA_MAX`), where the series is no restitution
    coefficient.

    Parameters
    ----------
    delta : float
        δ = A κ^{2/5} (T0/m)^{1/10} >= 0 (dimensionless; the paper's δ with m = 1).
    method : {"series", "pade", "exact"}
        "exact" evaluates the fast table of the exact ε (bound
        :func:`granulargas.restitution.table_info`), as the engines do.
    end : {"force", "overlap"}
    """

    kind = "viscoelastic"
    delta: float
    method: str = "exact"
    end: str = "force"

    def __post_init__(self):
        object.__setattr__(self, "delta", checks.scalar("delta", self.delta, low=0.0))
        checks.choice("method", self.method, MODEL_METHODS)
        checks.choice("end", self.end, checks.ALLOWED_ENDS)

    @classmethod
    def from_contact(cls, contact, T0: float, method: str = "exact", end: str = "force"):
        """The law of a monodisperse gas of ``contact``'s spheres at initial temperature
        ``T0`` [J]: δ = A κ^{2/5} (T0/m)^{1/10} with m the particle mass [kg]."""
        if not isinstance(contact, Contact):
            raise ValueError("contact must be a granulargas.contact.Contact")
        T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        if contact.radius1 != contact.radius2:
            raise ValueError(
                "radius1 and radius2 must be equal: a viscoelastic gas model is monodisperse"
            )
        if not contact.one_material:
            raise ValueError(
                "material2 must be material (or None): a viscoelastic gas model is of one "
                "material (granulargas.mixture.Mixture takes a law per pair)"
            )
        delta = contact.A * contact.kappa**0.4 * (T0 / contact.mass1) ** 0.1
        return cls(
            checks.finite("delta", float(delta), "T0 or the contact", positive=False), method, end
        )

    def beta(self, v_imp):
        """β = δ v_imp^{1/5} (v_imp in reduced units, >= 0)."""
        v = checks.array("v_imp", v_imp)
        return checks.shaped_like(self.delta * v**0.2, v_imp)

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        out = self.core().epsilon(np.ascontiguousarray(v.ravel()))
        return np.asarray(out).reshape(v.shape)

    def params(self) -> dict:
        return {"delta": float(self.delta), "method": self.method, "end": self.end}

    @property
    def constant_epsilon(self) -> float | None:
        return 1.0 if self.delta == 0.0 else None

    def label(self) -> str:
        return f"viscoelastic δ = {self.delta:g} ({self.method}, end = {self.end})"

    def _build_core(self):
        return _core.Law.viscoelastic(float(self.delta), self.method, self.end)


@dataclass(frozen=True)
class PowerLaw(RestitutionLaw):
    """A power law: ε(v) = min(1, (v/v_c)^{−exponent}), elastic below ``v_c``.

    With exponent 0.234 this is the law measured for frost-covered ice at about 155 K by
    Bridges, Hatzes & Lin, Nature 309, 333 (1984) (v_c = 0.0077 cm/s in physical units), the
    law planetary-ring simulations use (e.g. Salo; Schmidt et al.).

    Parameters
    ----------
    v_c : float
        Speed below which collisions are elastic, > 0, in the reduced units (T0/m)^{1/2} of the
        other laws (:meth:`from_physical` converts m/s).
    exponent : float
        >= 0 (dimensionless); 0 is elastic.
    """

    kind = "power"
    v_c: float
    exponent: float

    def __post_init__(self):
        object.__setattr__(self, "v_c", checks.scalar("v_c", self.v_c, low=0.0, low_open=True))
        object.__setattr__(self, "exponent", checks.scalar("exponent", self.exponent, low=0.0))

    @classmethod
    def from_physical(cls, v_c: float, exponent: float, T0: float, mass: float):
        """The law with ``v_c`` in m/s for a gas of particles of ``mass`` [kg] at initial
        temperature ``T0`` [J] (the granular temperature m⟨v_x²⟩, kinetic energy per degree
        of freedom times 2): v_c / (T0/m)^{1/2} in reduced units."""
        v_c = checks.scalar("v_c", v_c, low=0.0, low_open=True)
        T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        mass = checks.scalar("mass", mass, low=0.0, low_open=True)
        return cls(checks.finite("v_c", v_c / math.sqrt(T0 / mass), "v_c, T0 or mass"), exponent)

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        x = np.maximum(np.asarray(v, dtype=np.float64) / self.v_c, 1.0)
        return x ** (-self.exponent)

    def params(self) -> dict:
        return {"v_c": float(self.v_c), "exponent": float(self.exponent)}

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (float(self.v_c),) if self.exponent > 0.0 else ()

    @property
    def constant_epsilon(self) -> float | None:
        return 1.0 if self.exponent == 0.0 else None

    def label(self) -> str:
        return f"power law ε = min(1, (v/{self.v_c:g})^−{self.exponent:g})"


def _thornton(x: np.ndarray) -> np.ndarray:
    """Thornton's ε of x = v_y/v <= 1 (J. Appl. Mech. 64, 383 (1997), eq. for v > v_y)."""
    first = np.sqrt(6.0 * math.sqrt(3.0) / 5.0 * (1.0 - x * x / 6.0))
    second = (x / (x + 2.0 * np.sqrt(6.0 / 5.0 - x * x / 5.0))) ** 0.25
    return first * second


@dataclass(frozen=True)
class ElasticPlastic(RestitutionLaw):
    """Elastic–perfectly plastic spheres (Thornton, J. Appl. Mech. 64, 383 (1997)): elastic
    (Hertz) up to the yield velocity v_y, above it

        ε = (6√3/5)^{1/2} [1 − (1/6)(v_y/v)²]^{1/2}
            × [(v_y/v) / (v_y/v + 2 √(6/5 − (1/5)(v_y/v)²))]^{1/4},

    continuous at v = v_y (ε = 3^{1/4} 3^{−1/4} = 1) and falling off as v^{−1/4} for v ≫ v_y,
    ε → (6√3/5)^{1/2} (5/24)^{1/8} (v_y/v)^{1/4}.

    Parameters
    ----------
    v_y : float
        The yield velocity, > 0, in reduced units (T0/m)^{1/2}; :meth:`from_material` computes
        it from the limiting contact pressure as Thornton does.
    """

    kind = "elastic_plastic"
    v_y: float

    def __post_init__(self):
        object.__setattr__(self, "v_y", checks.scalar("v_y", self.v_y, low=0.0, low_open=True))

    @staticmethod
    def yield_velocity(p_y: float, E: float, nu: float, density: float) -> float:
        """v_y [m/s] of two identical spheres (any radius): the impact speed at which the
        Hertzian peak pressure p0 = (2E*/π)(δ/R*)^{1/2} reaches the limiting pressure ``p_y``
        [Pa] (Thornton takes p_y ≈ 1.6 Y, the onset of yield, Johnson, Contact Mechanics 1985,
        §6.1), v_y = (π/(2E*))² (2/(5ρ*))^{1/2} p_y^{5/2}, with E* = E/(2(1 − ν²)) [Pa] and
        ρ* = m*/((4/3)π R*³) = 4ρ for m* = m/2, R* = R/2 (``density`` ρ in kg/m³).

        Derivation: the elastic energy at maximum compression δ_max, (8/15) E* R*^{1/2}
        δ_max^{5/2}, equals (1/2) m* v², and p0 = p_y at δ_y = R* (π p_y/(2E*))²."""
        p_y = checks.scalar("p_y", p_y, low=0.0, low_open=True)
        E = checks.scalar("E", E, low=0.0, low_open=True)
        nu = checks.scalar("nu", nu, low=-1.0, high=0.5, low_open=True, high_open=True)
        density = checks.scalar("density", density, low=0.0, low_open=True)
        e_star = E / (2.0 * (1.0 - nu * nu))
        rho_star = 4.0 * density
        return (math.pi / (2.0 * e_star)) ** 2 * math.sqrt(2.0 / (5.0 * rho_star)) * p_y**2.5

    @classmethod
    def from_material(cls, p_y, E, nu, density, T0: float, mass: float):
        """The law of identical spheres of a material (limiting pressure ``p_y`` [Pa],
        Young's modulus ``E`` [Pa], Poisson ratio ``nu``, ``density`` [kg/m³]), of ``mass``
        [kg] in a gas at initial temperature ``T0`` [J]: v_y of :meth:`yield_velocity` in
        reduced units (T0/m)^{1/2}."""
        v_y = cls.yield_velocity(p_y, E, nu, density)
        T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        mass = checks.scalar("mass", mass, low=0.0, low_open=True)
        return cls(checks.finite("v_y", v_y / math.sqrt(T0 / mass), "the material, T0 or mass"))

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        x = np.minimum(self.v_y / np.maximum(v, self.v_y), 1.0)
        return np.where(v <= self.v_y, 1.0, _thornton(x))

    def params(self) -> dict:
        return {"v_y": float(self.v_y)}

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (float(self.v_y),)

    def label(self) -> str:
        return f"elastic–plastic (Thornton), v_y = {self.v_y:g}"


@dataclass(frozen=True, eq=False)
class Tabulated(RestitutionLaw):
    """A measured law: ε at impact speeds ``v``, interpolated by the monotone, shape-preserving
    piecewise cubic of Fritsch & Carlson (scipy's ``PchipInterpolator``): between the points it
    never overshoots, and it is monotone where the data are.

    Parameters
    ----------
    v : array_like, shape (n,)
        Impact speeds, n >= 2, finite, >= 0, strictly increasing, in reduced units
        (T0/m)^{1/2} (:meth:`from_physical` converts m/s).
    epsilon : array_like, shape (n,)
        ε at those speeds, finite, in (0, 1].
    outside : {"hold", "refuse"}
        Above the last point: hold its value, or refuse the speed (a ``ValueError`` here, an
        engine error naming the speed in a run: a law measured up to some impact speed is not
        extrapolated to faster ones). Below the first point the first value is held in either
        case: a gas always has impacts slower than any measured one.
    interpolation_error : float, optional
        What is known of the table's error against the law it samples (set by
        :func:`from_callable`; None for measured points).
    """

    kind = "table"
    v: tuple
    epsilon: tuple
    outside: str = "hold"
    interpolation_error: float | None = None
    _interp: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        v = checks.array("v", self.v, ndim=1)
        eps = checks.array("epsilon", self.epsilon, min_value=None, ndim=1)
        if v.size < 2:
            raise ValueError(f"v must hold at least two points, got {v.size}")
        if eps.shape != v.shape:
            raise ValueError(
                f"epsilon must have one value per speed: {eps.size} values for {v.size} speeds"
            )
        bad = ~((eps > 0.0) & (eps <= 1.0))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"epsilon = {float(eps[i])!r} at v = {float(v[i])!r} is out of range; "
                "allowed: (0, 1]"
            )
        steps = np.diff(v)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise ValueError(
                f"v must be strictly increasing: v[{i + 1}] = {float(v[i + 1])!r} after "
                f"v[{i}] = {float(v[i])!r}"
            )
        checks.choice("outside", self.outside, OUTSIDE)
        if self.interpolation_error is not None:
            object.__setattr__(
                self,
                "interpolation_error",
                checks.scalar("interpolation_error", self.interpolation_error, low=0.0),
            )
        from scipy.interpolate import PchipInterpolator

        object.__setattr__(self, "v", tuple(float(x) for x in v))
        object.__setattr__(self, "epsilon", tuple(float(x) for x in eps))
        object.__setattr__(self, "_interp", PchipInterpolator(v, eps, extrapolate=False))

    def __eq__(self, other):
        if not isinstance(other, Tabulated):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash((self.v, self.epsilon, self.outside, self.interpolation_error))

    @classmethod
    def from_csv(cls, path, outside: str = "hold", *, v_column=None, epsilon_column=None):
        """The law of a CSV file of two columns, impact speed (reduced units) and ε. A header
        line is optional; with one, the columns named ``v`` and ``epsilon`` (or
        ``v_column``/``epsilon_column``) are taken, else the first two. Lines starting with
        ``#`` are comments."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise ValueError(f"path: no file {str(path)!r}")
        with path.open(newline="") as f:
            rows = [r for r in csv.reader(line for line in f if not line.lstrip().startswith("#"))]
        rows = [[c.strip() for c in r] for r in rows if any(c.strip() for c in r)]
        if not rows:
            raise ValueError(f"{path}: no data rows")
        header = None
        try:
            [float(c) for c in rows[0][:2]]
        except ValueError:
            header, rows = rows[0], rows[1:]
        iv, ie = 0, 1
        if header is not None:
            names = [h.lower() for h in header]
            want_v, want_e = (v_column or "v").lower(), (epsilon_column or "epsilon").lower()
            if want_v in names and want_e in names:
                iv, ie = names.index(want_v), names.index(want_e)
            elif v_column or epsilon_column:
                raise ValueError(f"{path}: columns {want_v!r}, {want_e!r} not in {header}")
        try:
            v = [float(r[iv]) for r in rows]
            eps = [float(r[ie]) for r in rows]
        except (ValueError, IndexError) as exc:
            raise ValueError(f"{path}: every row needs two numbers, v and epsilon") from exc
        return cls(v, eps, outside)

    @classmethod
    def from_physical(cls, v, epsilon, T0: float, mass: float, outside: str = "hold"):
        """The law of speeds ``v`` in m/s (particles of ``mass`` [kg], gas at initial
        temperature ``T0`` [J]): v / (T0/m)^{1/2} in reduced units."""
        T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        mass = checks.scalar("mass", mass, low=0.0, low_open=True)
        return cls(checks.array("v", v, ndim=1) / math.sqrt(T0 / mass), epsilon, outside)

    def evaluate(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        lo, hi = self.v[0], self.v[-1]
        if self.outside == "refuse":
            bad = v > hi
            if np.any(bad):
                raise ValueError(
                    f"v_imp = {float(v[bad].flat[0])!r} is beyond the table; allowed: "
                    f"[0, {hi!r}] (outside = 'refuse')"
                )
        return self._interp(np.clip(v, lo, hi))

    def params(self) -> dict:
        out = {"v": list(self.v), "epsilon": list(self.epsilon), "outside": self.outside}
        if self.interpolation_error is not None:
            out["interpolation_error"] = float(self.interpolation_error)
        return out

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(x for x in self.v if x > 0.0)

    @property
    def constant_epsilon(self) -> float | None:
        return self.epsilon[0] if len(set(self.epsilon)) == 1 else None

    @property
    def table_range(self) -> tuple[float, float]:
        if self.outside == "refuse":
            return (max(self.v[0], TABLE_V_MIN), self.v[-1])
        return (min(TABLE_V_MIN, self.v[0]) or TABLE_V_MIN, max(TABLE_V_MAX, self.v[-1]))

    def label(self) -> str:
        return (
            f"tabulated ({len(self.v)} points, v in [{self.v[0]:g}, {self.v[-1]:g}], "
            f"{self.outside} outside)"
        )


def from_callable(
    function,
    v_min: float = 1e-4,
    v_max: float = 100.0,
    *,
    points_per_octave: int = 32,
    breakpoints=(),
    outside: str = "hold",
) -> Tabulated:
    """Any Python function ε(v) of impact speeds (reduced units), as a :class:`Tabulated`
    law on [``v_min``, ``v_max``]: sampled at ``points_per_octave`` logarithmically spaced
    speeds per doubling of v (plus ``breakpoints``, where the function is not smooth), with
    the largest difference between the table and the function at the midpoints of its
    intervals recorded as ``interpolation_error`` (for a smooth function the monotone cubic
    converges as h³, so that estimate is of the true error's order).

    ``function`` is called with float64 arrays; it must return ε of the same shape, finite and
    in (0, 1]; an exception it raises or a NaN it returns is reported naming the speed."""
    if not callable(function):
        raise ValueError(f"function must be callable ε(v), got {type(function).__name__}")
    v_min = checks.scalar("v_min", v_min, low=0.0, low_open=True)
    v_max = checks.scalar("v_max", v_max, low=v_min, low_open=True)
    n_oct = checks.integer("points_per_octave", points_per_octave, low=2, high=4096)
    octaves = math.log2(v_max / v_min)
    n = max(2, math.ceil(octaves * n_oct) + 1)
    if n > 200_000:
        raise ValueError(
            f"points_per_octave = {n_oct} over [{v_min:g}, {v_max:g}] needs {n} points; "
            "allowed: at most 200000"
        )
    breaks = checks.array("breakpoints", list(breakpoints), ndim=1)
    v = np.unique(
        np.concatenate([np.geomspace(v_min, v_max, n), breaks[(breaks > v_min) & (breaks < v_max)]])
    )
    mid = np.sqrt(v[:-1] * v[1:])

    def call(x):
        try:
            out = np.asarray(function(x), dtype=np.float64)
        except Exception as exc:
            raise ValueError(f"function raised {type(exc).__name__}: {exc}") from exc
        if out.shape != x.shape:
            out = np.broadcast_to(out, x.shape) if out.ndim == 0 else out
        if out.shape != x.shape:
            raise ValueError(
                f"function must return one ε per speed: shape {out.shape} for {x.shape}"
            )
        bad = ~(np.isfinite(out) & (out > 0.0) & (out <= 1.0))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"function returned epsilon = {float(out[i])!r} at v = {float(x[i])!r}; allowed: "
                "finite "
                "values in (0, 1]"
            )
        return out

    eps = call(v)
    table = Tabulated(v, eps, outside)
    error = float(np.max(np.abs(table(mid) - call(mid))))
    return Tabulated(table.v, table.epsilon, outside, error)


# ---------------------------------------------------------------------------------------------
# the serialised form
# ---------------------------------------------------------------------------------------------


def from_dict(d: dict) -> RestitutionLaw:
    """The law of a parameter dict: :meth:`RestitutionLaw.to_dict`'s form ``{"restitution":
    kind, **params}`` for any registered kind (:func:`kinds`), or without that key the short
    forms ``{"epsilon": ε}`` (constant) and ``{"delta": δ}`` (viscoelastic, + optional
    ``"method"``, ``"end"``). Keys that are not the law's are ignored."""
    if not isinstance(d, dict):
        raise ValueError(f"a restitution law's dict must be a dict, got {type(d).__name__}")
    kind = d.get("restitution")
    if kind is None:
        if ("delta" in d) == ("epsilon" in d):
            raise ValueError(
                "a restitution law needs 'restitution' (its kind), or exactly one of 'delta' "
                f"(viscoelastic) and 'epsilon' (constant), got keys {sorted(d)}"
            )
        kind = "viscoelastic" if "delta" in d else "constant"
    cls = law_class(kind)
    needed = [name for name, required in law_parameters(kind) if required]
    missing = [k for k in needed if k not in d]
    if missing:
        raise ValueError(
            f"restitution = {kind!r} takes {', '.join(needed)}; missing {', '.join(missing)} "
            f"(got keys {sorted(d)})"
        )
    return cls.from_params(d)
