"""Forcings that keep a granular gas hot: what ``drive=`` takes in the kinetic theory and both
engines, in the paper's reduced units (m = 1, T0 = 1, velocities in (T0/m)^{1/2}, time in
τ_c(0), the collision time of the initial state).

One protocol, :class:`Drive`. Every forcing here acts on each particle independently, as a
Fokker–Planck operator on the velocity distribution,

    ∂f/∂t |_drive = γ ∇_v·(v f) + (ξ0²/2) ∇_v² f,

so a drive is known to the layers above by its two numbers, not by its type:
:attr:`~Drive.friction` γ [1/τ_c(0)] and :attr:`~Drive.noise` ξ0² [(T0/m)/τ_c(0)], the
growth of ⟨v_x²⟩ per unit time from the noise alone. Alone, the drive changes the temperature
u = T/T0 at the rate :meth:`~Drive.heating` du/dt = ξ0² − 2γu, and leaves a Maxwellian a
Maxwellian: it acts on the shape of f (a2, a3, …) only through the collisions' departure from
it.

* :class:`Free` — no forcing (free cooling: γ = 0, ξ0² = 0); ``drive=None`` means this.
* :class:`WhiteNoise` — independent Gaussian velocity kicks, ξ0² = ``strength``, γ = 0
  (van Noije & Ernst, Granular Matter 1, 57 (1998); Williams & MacKintosh, PRE 54, R9
  (1996)). The engines remove the kicks' mean, so the total momentum is conserved.
* :class:`Langevin` — a bath of temperature ``bath_temperature`` (T_b/T0) with friction
  ``friction`` γ: −γv plus noise of ξ0² = 2γ T_b/T0 (Puglisi et al., PRE 59, 5582 (1999);
  Sarracino et al., PRE 81, 041303 (2010)); alone it relaxes u to T_b/T0 at the rate 2γ.

A drive has one serialised form, :meth:`~Drive.to_dict` → ``{"drive": kind, **params}``, and
:func:`from_dict` rebuilds it through a registry of the kinds (every subclass that sets
``kind`` registers itself).

Layer 1 (mechanics): imports only the foundation.
"""

from __future__ import annotations

import abc
from typing import ClassVar

from granulargas import checks
from granulargas.kinds import Registry

#: The kinds of drive :func:`from_dict` knows.
_REGISTRY = Registry("drive", "drive")


class Drive(abc.ABC):
    """The protocol of a forcing, and the base class of every drive.

    A subclass sets the class attribute ``kind`` (its name in :func:`from_dict`) and
    implements :meth:`params` (its parameters, by the names of its constructor) and the two
    properties :attr:`friction` and :attr:`noise`, from which the theory and the engines take
    all they need."""

    #: The drive's name in :func:`~granulargas.forcing.from_dict` and in ``to_dict()["drive"]``.
    kind: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _REGISTRY.register(cls)

    @abc.abstractmethod
    def params(self) -> dict:
        """The parameters, by the names of the constructor's arguments."""

    @property
    @abc.abstractmethod
    def friction(self) -> float:
        """γ [1/τ_c(0)]: the drag −γv on every particle (0 for none)."""

    @property
    @abc.abstractmethod
    def noise(self) -> float:
        """ξ0² [(T0/m)/τ_c(0)]: the growth of ⟨v_x²⟩ per unit time from the noise alone."""

    @property
    def is_free(self) -> bool:
        """Whether the drive does nothing (free cooling)."""
        return self.friction == 0.0 and self.noise == 0.0

    def heating(self, u):
        """du/dt from the drive alone at the temperature ``u`` = T/T0 (scalar or array):
        ξ0² − 2γu, in 1/τ_c(0)."""
        return self.noise - 2.0 * self.friction * u

    def to_dict(self) -> dict:
        """``{"drive": kind, **params}``: the form :func:`~granulargas.forcing.from_dict`
        rebuilds and results carry in their attributes."""
        return {"drive": self.kind, **self.params()}

    def label(self) -> str:
        """A short text for legends and logs, e.g. ``white noise, ξ0² = 0.1``."""
        return self.kind

    def __eq__(self, other):
        return type(other) is type(self) and other.params() == self.params()

    def __hash__(self):
        return hash((self.kind, tuple(sorted(self.params().items()))))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}({args})"


class Free(Drive):
    """No forcing: the gas cools freely (γ = 0, ξ0² = 0)."""

    kind = "free"

    def params(self) -> dict:
        return {}

    @property
    def friction(self) -> float:
        return 0.0

    @property
    def noise(self) -> float:
        return 0.0

    def label(self) -> str:
        return "free cooling"


class WhiteNoise(Drive):
    """Independent Gaussian velocity kicks on every particle (the stochastic thermostat).

    Parameters
    ----------
    strength : float >= 0, (T0/m)/τ_c(0)
        ξ0², the growth of ⟨v_x²⟩ per unit time from the forcing alone; the temperature grows
        by ``strength`` per τ_c(0) without collisions."""

    kind = "white-noise"

    def __init__(self, strength):
        self.strength = checks.scalar("strength", strength, low=0.0)

    def params(self) -> dict:
        return {"strength": self.strength}

    @property
    def friction(self) -> float:
        return 0.0

    @property
    def noise(self) -> float:
        return self.strength

    def label(self) -> str:
        return f"white noise, ξ0² = {self.strength:g}"


class Langevin(Drive):
    """A bath: a drag −γv and the noise that, alone, holds the temperature ``bath_temperature``.

    Parameters
    ----------
    friction : float >= 0, 1/τ_c(0)
        γ; alone, the bath relaxes u to ``bath_temperature`` at the rate 2γ.
    bath_temperature : float > 0, T0
        T_b/T0; the noise is ξ0² = 2γ T_b/T0."""

    kind = "langevin"

    def __init__(self, friction, bath_temperature):
        self.friction_rate = checks.scalar("friction", friction, low=0.0)
        self.bath_temperature = checks.scalar(
            "bath_temperature", bath_temperature, low=0.0, low_open=True
        )

    def params(self) -> dict:
        return {"friction": self.friction_rate, "bath_temperature": self.bath_temperature}

    @property
    def friction(self) -> float:
        return self.friction_rate

    @property
    def noise(self) -> float:
        return 2.0 * self.friction_rate * self.bath_temperature

    def label(self) -> str:
        return f"Langevin bath, γ = {self.friction_rate:g}, T_b/T0 = {self.bath_temperature:g}"


def as_drive(drive) -> Drive:
    """``drive`` as a :class:`Drive`: None is :class:`Free`; anything else that is not a
    drive is refused, naming ``drive``."""
    if drive is None:
        return Free()
    if not isinstance(drive, Drive):
        raise ValueError(
            "drive must be a granulargas.forcing.Drive (Free, WhiteNoise, Langevin) or None, "
            f"got {type(drive).__name__}"
        )
    return drive


def kinds(*, free: bool = True) -> tuple[str, ...]:
    """The kinds :func:`from_dict` knows; with ``free=False`` those that drive the gas."""
    return tuple(k for k in _REGISTRY.names() if free or k != Free.kind)


def parameters(kind: str) -> tuple[str, ...]:
    """The parameters a drive of ``kind`` takes, by the names of its constructor."""
    return tuple(_REGISTRY.parameters(kind))


def build(kind: str, values: dict, *, name=str, what: str | None = None) -> Drive:
    """The drive of ``kind`` with the parameters ``values``; a parameter the kind does not
    take, or one it needs and lacks, is refused naming it as ``name(parameter)`` and the drive
    as ``what`` (default ``drive 'kind'``; the command line's options, say)."""
    return _REGISTRY.build(kind, values, name=name, what=what)


def from_dict(d: dict) -> Drive:
    """The drive of ``{"drive": kind, **params}`` (:meth:`Drive.to_dict`); a missing
    ``"drive"`` key is free cooling."""
    return _REGISTRY.from_dict(d, Free.kind)


def relaxation_rate(drive: Drive) -> float:
    """2γ [1/τ_c(0)], the rate at which the drive alone relaxes u (0 for white noise and free
    cooling); its inverse bounds an engine's step."""
    return 2.0 * as_drive(drive).friction
