"""Initial velocity states: what both engines start from, in their reduced units (m = 1,
T0 = 1, velocities in (T0/m)^{1/2}).

One protocol, :class:`InitialState`, whose one job is the velocities of the first instant.
The shape of a distribution is given in the Sonine variables c = v/v0, v0 = (2T/m)^{1/2},
with the Maxwellian φ(c) = π^{-3/2} exp(−c²) (:mod:`granulargas.theory.sonine`); the
temperature by u = T/T0, so that a state of u ≠ 1 starts hotter or colder than the reference
temperature T0 that fixes the engines' unit of time τ_c(0).

* :class:`Maxwellian` — f = φ(c) at the temperature ``u``. The engines' default:
  ``Maxwellian()`` (u = 1) is drawn by the engine itself, bit for bit as without an initial
  state (:attr:`~InitialState.is_native`), and never sampled here.
* :class:`Sonine` — f(c) = φ(c)[1 + a2 S2(c²) + a3 S3(c²)], sampled exactly by rejection
  (:meth:`Sonine.sample`); a distribution that would be negative somewhere is refused,
  naming a2, a3 and the speeds c where it is (or, with ``negative="clip"``, its positive
  part is sampled and the bias stated: :attr:`Sonine.clipped_mass`,
  :attr:`Sonine.effective`).
* :class:`Velocities` — a user's (N, 3) float64 array.
* :class:`FinalState` — the last state of another run: :meth:`FinalState.of` a
  ``Simulation`` of either engine, :meth:`FinalState.load` a checkpoint of one; it keeps
  EDMD's positions. :func:`from_dataset` is the Sonine state with the final u, a2, a3 of a
  run's ``xarray.Dataset`` (a Dataset holds no particle velocities).

What the engines share: :func:`initial_velocities` (a state's velocities for a run of N
particles and engine seed, refused naming ``initial``) and :func:`recorded_initial` (the state
of a checkpoint's records, or a :class:`RecordedInitial` where only its digest is known).

How the velocities are made (:meth:`InitialState.sample`): N independent draws from f at the
temperature u, then, as DSMC and MD codes do, the mean velocity is subtracted (zero total
momentum) and the velocities are rescaled so that the temperature Σ|v|²/(3N) is exactly u.
Both change the distribution only at O(1/N) (the shape measured in the instantaneous v0, as
the engines measure a2 and a3, is the same); ``normalise=False`` gives the independent draws
themselves. An engine takes the result with ``normalise=False`` (its own normalisation would
set the temperature to T0).

A state has one serialised form, :meth:`~InitialState.to_dict` → ``{"initial": kind,
**params}``, rebuilt by :func:`from_dict` through a registry of the kinds, and a short
:meth:`~InitialState.key` (a digest in place of an array) for run keys and attributes.
Random draws come from :func:`generator` of the run's seed.

Layer 3 (engines): imports the foundation and :mod:`granulargas.theory.sonine`.
"""

from __future__ import annotations

import abc
import hashlib
import itertools
import math
import os
from fractions import Fraction
from typing import ClassVar

import numpy as np
from scipy import special

from granulargas import _core, checks
from granulargas.kinds import Registry
from granulargas.theory import sonine

#: The kinds of initial state :func:`from_dict` knows.
_REGISTRY = Registry("initial", "initial state")

#: The word that, with the run's seed, seeds :func:`generator` (ASCII "init"), so that the
#: initial state's stream is not the one the engines derive from the same seed.
STREAM_TAG = 0x696E6974

#: A bracket 1 + a2 S2 + a3 S3 down to −TOLERANCE counts as zero (f touching zero at the
#: boundary of the allowed coefficients, e.g. a2 = 4/5, is allowed).
TOLERANCE = 1e-12


def generator(seed: int) -> np.random.Generator:
    """numpy's ``Generator(PCG64)`` of the initial state of the run of engine seed ``seed``
    (int in [0, 2^64)), from ``SeedSequence([seed, STREAM_TAG])``: the same seed, the same
    draws. Member m of an ensemble passes its own engine seed,
    :func:`granulargas.engines.driver.member_seed` (seed, m), so every member differs and a
    ``Simulation`` made with a member's seed starts as that member did."""
    seed = checks.integer("seed", seed, low=0, high=2**64 - 1)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, STREAM_TAG])))


def normalised(v: np.ndarray, u: float) -> np.ndarray:
    """``v`` (float64 (N, 3), (T0/m)^{1/2}) less its mean velocity, rescaled so that its
    temperature Σ|v|²/(3N) is ``u`` (T0): a new array."""
    v = v - v.mean(axis=0)
    s2 = float(np.einsum("ij,ij->", v, v))
    if not (s2 > 0.0 and math.isfinite(s2)):
        raise ValueError("velocities must not all be equal (their temperature is zero)")
    return v * math.sqrt(3.0 * v.shape[0] * u / s2)


def _temperature(name: str, u) -> float:
    return checks.scalar(name, u, low=0.0, low_open=True)


def _rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            "rng must be a numpy.random.Generator (see initial.generator), got "
            f"{type(rng).__name__}"
        )
    return rng


class InitialState(abc.ABC):
    """The protocol of an initial state, and the base class of every one.

    A subclass sets ``kind`` (its name in :func:`from_dict`), implements :meth:`params` (its
    parameters, by the names of its constructor, JSON-serialisable), :attr:`temperature` and
    :meth:`sample`."""

    #: The state's name in :func:`~granulargas.engines.initial.from_dict` and in
    #: ``to_dict()["initial"]``.
    kind: ClassVar[str] = ""
    #: EDMD positions, σ: float64 (N, 3), or None (the engine places the particles).
    positions: np.ndarray | None = None
    #: The box edge of :attr:`positions`, σ, or None.
    box_length: float | None = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _REGISTRY.register(cls)

    @abc.abstractmethod
    def params(self) -> dict:
        """The parameters, by the names of the constructor's arguments (JSON values)."""

    @property
    @abc.abstractmethod
    def temperature(self) -> float:
        """u = T/T0 of the velocities :meth:`sample` returns."""

    @abc.abstractmethod
    def sample(self, n, rng, *, normalise=True) -> np.ndarray:
        """The velocities of ``n`` particles, (T0/m)^{1/2}: float64 array (n, 3), drawn with
        ``rng`` (a ``numpy.random.Generator``). With ``normalise`` (the engines' use) the mean
        velocity is zero and the temperature exactly :attr:`temperature`; without, the
        independent draws."""

    @property
    def is_native(self) -> bool:
        """Whether the engines draw this state themselves (their default Maxwellian at
        T0), so that a run from it is bit-identical to one given no initial state."""
        return False

    def velocities(self, n, seed) -> np.ndarray:
        """What an engine of ``n`` particles and engine seed ``seed`` starts from:
        ``sample(n, generator(seed))``, float64 (n, 3), (T0/m)^{1/2}, zero mean, temperature
        :attr:`temperature`. Refused for a native state, which the engine draws itself."""
        if self.is_native:
            raise ValueError(f"{self!r} is drawn by the engine itself; do not sample it")
        return self.sample(n, generator(seed))

    def to_dict(self) -> dict:
        """``{"initial": kind, **params}``: the form
        :func:`~granulargas.engines.initial.from_dict` rebuilds."""
        return {"initial": self.kind, **self.params()}

    def key(self) -> dict:
        """A short JSON form that tells states apart, for run keys and attributes (the
        dict itself, or a digest of an array in place of it)."""
        return self.to_dict()

    def label(self) -> str:
        """A short text for legends and logs."""
        return self.kind

    def __eq__(self, other):
        return type(other) is type(self) and other.key() == self.key()

    def __hash__(self):
        return hash(repr(sorted(self.key().items())))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.key().items() if k != "initial")
        return f"{type(self).__name__}({args})"


class Maxwellian(InitialState):
    """f(c) = φ(c) at the temperature ``u``: Gaussian velocities of variance u per component.

    Parameters
    ----------
    u : float > 0, T0
        T/T0. ``Maxwellian()`` (u = 1) is the engines' own initial state
        (:attr:`is_native`)."""

    kind = "maxwellian"

    def __init__(self, u=1.0):
        self.u = _temperature("u", u)

    def params(self) -> dict:
        return {"u": self.u}

    @property
    def temperature(self) -> float:
        return self.u

    @property
    def is_native(self) -> bool:
        return self.u == 1.0

    def sample(self, n, rng, *, normalise=True) -> np.ndarray:
        n = checks.integer("n", n, low=2)
        v = _rng(rng).standard_normal((n, 3)) * math.sqrt(self.u)
        return normalised(v, self.u) if normalise else v

    def label(self) -> str:
        return "Maxwellian" if self.u == 1.0 else f"Maxwellian, u = {self.u:g}"


def bracket(a2, a3=0.0) -> np.ndarray:
    """The coefficients (b_0, …, b_3) of the bracket 1 + a2 S2(x) + a3 S3(x) = Σ_j b_j x^j,
    x = c², from :func:`granulargas.theory.sonine.sonine_coefficients`: float64 (4,)."""
    b = np.zeros(4)
    b[0] = 1.0
    for p, a in ((2, a2), (3, a3)):
        for j, s in enumerate(sonine.sonine_coefficients(p)):
            b[j] += float(a) * float(s)
    return b


def _degree(b: np.ndarray) -> int:
    nz = np.flatnonzero(b)
    return int(nz[-1]) if nz.size else -1


def _positive_roots(b: np.ndarray) -> np.ndarray:
    """The real roots x > 0 of Σ b_j x^j, sorted (with their repeats)."""
    d = _degree(b)
    if d < 1:
        return np.empty(0)
    r = np.roots(b[: d + 1][::-1])
    real = r[np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r))].real
    return np.sort(real[real > 0.0])


def negative_intervals(a2, a3=0.0) -> list[tuple[float, float]]:
    """The intervals of c (c = v/v0, ≥ 0; the upper end may be inf) where
    1 + a2 S2(c²) + a3 S3(c²) < −TOLERANCE, so that f would be negative: [] where f ≥ 0."""
    b = bracket(a2, a3)
    cuts = [0.0, *_positive_roots(b), math.inf]
    out: list[tuple[float, float]] = []
    for lo, hi in itertools.pairwise(cuts):
        if hi < math.inf and hi - lo <= 1e-12 * max(1.0, hi):
            continue
        probe = 2.0 * lo + 1.0 if hi == math.inf else 0.5 * (lo + hi)
        if np.polyval(b[::-1], probe) < 0.0 and _minimum(b, lo, hi) < -TOLERANCE:
            lo_c, hi_c = math.sqrt(lo), math.sqrt(hi)
            if out and abs(out[-1][1] - lo_c) <= 1e-12:
                out[-1] = (out[-1][0], hi_c)
            else:
                out.append((lo_c, hi_c))
    return out


def _minimum(b: np.ndarray, lo: float, hi: float) -> float:
    """min over x in [lo, hi] of Σ b_j x^j (−inf where it falls without bound)."""
    d = _degree(b)
    if hi == math.inf and d >= 1 and b[d] < 0.0:
        return -math.inf
    xs = [lo] + ([hi] if hi < math.inf else [])
    db = np.array([j * b[j] for j in range(1, 4)])
    xs += [x for x in _positive_roots(db) if lo <= x <= hi]
    return float(min(np.polyval(b[::-1], x) for x in xs))


def allowed_a2() -> tuple[Fraction, Fraction]:
    """The exact range of a2 for which φ(c)[1 + a2 S2(c²)] ≥ 0 at every c (a3 = 0), from S2's
    coefficients: S2 is convex with its minimum S2(x*) < 0 at x* = −s1/(2 s2) and grows
    without bound, so a2 < 0 makes f negative at large c and a2 > 0 needs
    1 + a2 S2(x*) ≥ 0: (0, −1/S2(x*)) = (0, 4/5)."""
    s0, s1, s2 = sonine.sonine_coefficients(2)
    x = -s1 / (2 * s2)
    return Fraction(0), -1 / (s0 + s1 * x + s2 * x * x)


def _gamma_integrals(b: np.ndarray, k: int, pieces) -> float:
    """Σ over pieces [x_lo, x_hi] of (2/√π) ∫ x^{1/2+k} e^{−x} Σ_j b_j x^j dx (regularised
    incomplete Γ functions): the speed density's moment ⟨c^{2k}⟩ over those pieces."""
    total = 0.0
    for lo, hi in pieces:
        for j in range(4):
            if b[j] == 0.0:
                continue
            s = 1.5 + j + k
            upper = 1.0 if hi == math.inf else special.gammainc(s, hi)
            total += (
                b[j] * 2.0 / math.sqrt(math.pi) * math.gamma(s) * (upper - special.gammainc(s, lo))
            )
    return float(total)


class Sonine(InitialState):
    """f(c) = φ(c)[1 + a2 S2(c²) + a3 S3(c²)] at the temperature ``u``, sampled exactly.

    The speeds' density in x = c² is (2/√π) x^{1/2} e^{−x} B(x), B = 1 + a2 S2 + a3 S3 =
    Σ_j b_j x^j (:func:`bracket`), a signed mixture of Γ(3/2 + j) densities. B is a
    polynomial that grows without bound wherever f ≥ 0 at large c (a2 > 0, or a3 < 0), so no
    multiple of the Maxwellian bounds f; the envelope is the mixture of the positive terms,
    h(x) ∝ x^{1/2} e^{−x} Σ_{b_j>0} b_j x^j ≥ f: x is drawn from it (a Γ(3/2 + j) variate of
    the component j chosen with weight b_j Γ(3/2 + j)) and accepted with probability
    B(x)/Σ_{b_j>0} b_j x^j, which draws x exactly from f. The acceptance is
    1/:attr:`envelope_mass` (1 for the Maxwellian, 0.73 at a2 = 0.1, 0.25 at a2 = 4/5).
    Directions are isotropic.

    f ≥ 0 everywhere only inside a region of (a2, a3): for a3 = 0, 0 ≤ a2 ≤ 4/5
    (:func:`allowed_a2`; a2 < 0 makes f negative at large c, where a2 S2 ~ a2 c⁴/2); a3 > 0
    always makes it negative at large c (S3 ~ −x³/6); a3 < 0 allows some a2 < 0.

    Parameters
    ----------
    a2, a3 : float
        The Sonine coefficients of f (a1 = 0: the temperature is u).
    u : float > 0, T0
        T/T0.
    negative : "refuse" or "clip"
        Where f would be negative: "refuse" raises ``ValueError`` naming a2, a3 and the
        speeds c where it is; "clip" samples the positive part max(f, 0), renormalised, and
        states the bias: :attr:`clipped_mass` (the mass of the negative part, relative to
        f's unit mass) and :attr:`effective` (the a2, a3 the samples have)."""

    kind = "sonine"

    def __init__(self, a2, a3=0.0, u=1.0, negative="refuse"):
        self.a2 = checks.scalar("a2", a2)
        self.a3 = checks.scalar("a3", a3)
        self.u = _temperature("u", u)
        self.negative = checks.choice("negative", negative, ("refuse", "clip"))
        self.b = bracket(self.a2, self.a3)
        bad = negative_intervals(self.a2, self.a3)
        if bad and self.negative == "refuse":
            where = " and ".join(
                f"c > {lo:.4g}" if hi == math.inf else f"{lo:.4g} < c < {hi:.4g}" for lo, hi in bad
            )
            lo, hi = (float(x) for x in allowed_a2())
            raise ValueError(
                f"the Sonine initial state a2 = {self.a2!r}, a3 = {self.a3!r} has a negative "
                f"f(c) = φ(c)[1 + a2 S2(c²) + a3 S3(c²)] for {where} (c = v/v0); with "
                f"a3 = 0, f >= 0 needs {lo:g} <= a2 <= {hi:g}, a3 > 0 is never allowed; "
                "pass negative='clip' to sample the positive part (bias stated)"
            )
        cuts = [0.0, *(x for lo, hi in bad for x in (lo * lo, hi * hi)), math.inf]
        # pieces of x = c² where B >= 0: between the negative intervals
        self._pieces = [(lo, hi) for lo, hi in zip(cuts[::2], cuts[1::2], strict=True) if hi > lo]
        self._neg = [(lo * lo, hi * hi) for lo, hi in bad]
        mass = _gamma_integrals(self.b, 0, self._pieces)
        if not mass > 0.0:
            raise ValueError(
                f"the Sonine initial state a2 = {self.a2!r}, a3 = {self.a3!r} is negative "
                "at every c"
            )
        self._mass = mass
        m = [_gamma_integrals(self.b, k, self._pieces) / mass for k in (1, 2, 3)]
        self._c2 = m[0]  # ⟨c²⟩ of the positive part (3/2 where nothing is clipped)
        g = np.array([2.0 / math.sqrt(math.pi) * math.gamma(1.5 + j) for j in range(4)])
        self._weights = np.where(self.b > 0.0, self.b, 0.0) * g
        if bad:
            # the moments measured in the samples' own v0 (⟨c²⟩ = 3/2): a2, a3 of the samples
            scaled = np.array([m[k] * (1.5 / m[0]) ** (k + 1) for k in range(3)])
            a = sonine.coefficients_from_moments(scaled)
            self._effective = (float(a[1]), float(a[2]))
        else:
            self._effective = (self.a2, self.a3)

    def params(self) -> dict:
        out = {"a2": self.a2, "a3": self.a3, "u": self.u}
        if self.negative != "refuse":
            out["negative"] = self.negative
        return out

    @property
    def temperature(self) -> float:
        return self.u

    @property
    def clipped_mass(self) -> float:
        """−∫ f d³c over the speeds where f < 0: 0 where f ≥ 0 everywhere (the bias of
        ``negative="clip"``, relative to f's unit mass)."""
        return -_gamma_integrals(self.b, 0, self._neg) if self._neg else 0.0

    @property
    def effective(self) -> tuple[float, float]:
        """(a2, a3) of the sampled distribution (as the engines measure them, in the
        instantaneous v0): (a2, a3) themselves where f ≥ 0 everywhere."""
        return self._effective

    @property
    def envelope_mass(self) -> float:
        """The envelope's mass over f's (the mean number of proposals per accepted speed)."""
        return float(self._weights.sum()) / self._mass

    def speeds(self, n, rng) -> np.ndarray:
        """``n`` independent speeds c = v/v0 from 4πc² f(c) (of its positive part with
        ``negative="clip"``), by the rejection of the class docstring: float64 (n,)."""
        n = checks.integer("n", n, low=0)
        rng = _rng(rng)
        p = self._weights / self._weights.sum()
        pos = np.where(self.b > 0.0, self.b, 0.0)[::-1]
        out = np.empty(n)
        have = 0
        while have < n:
            m = int((n - have) * self.envelope_mass * 1.05) + 64
            j = rng.choice(4, size=m, p=p)
            x = rng.standard_gamma(1.5 + j)
            keep = x[rng.random(m) * np.polyval(pos, x) < np.polyval(self.b[::-1], x)]
            take = min(keep.size, n - have)
            out[have : have + take] = keep[:take]
            have += take
        return np.sqrt(out)

    def sample(self, n, rng, *, normalise=True) -> np.ndarray:
        n = checks.integer("n", n, low=2)
        rng = _rng(rng)
        c = self.speeds(n, rng)
        d = rng.standard_normal((n, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        # v = c v0, v0 = (2u)^{1/2} = (3u/⟨c²⟩)^{1/2}; ⟨c²⟩ of the positive part where clipped
        v = d * (c * math.sqrt(3.0 * self.u / self._c2))[:, None]
        return normalised(v, self.u) if normalise else v

    def label(self) -> str:
        text = f"Sonine, a2 = {self.a2:g}"
        if self.a3:
            text += f", a3 = {self.a3:g}"
        return text + ("" if self.u == 1.0 else f", u = {self.u:g}")


def _rows(name: str, value, n: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(checks.array(name, value, min_value=None, ndim=2))
    if arr.shape[1] != 3 or arr.shape[0] < 2 or (n is not None and arr.shape[0] != n):
        want = "(N >= 2, 3)" if n is None else f"({n}, 3)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr


class Velocities(InitialState):
    """A given velocity array.

    Parameters
    ----------
    velocities : array (N, 3), (T0/m)^{1/2}
        Finite; N >= 2, and N must be the run's number of particles. A copy is kept.
    u : float > 0 or None, T0
        The temperature to rescale them to; None keeps theirs, Σ|v − v̄|²/(3N).

    :meth:`sample` (whatever ``rng``) returns them less their mean velocity, rescaled to
    ``u`` if one is given."""

    kind = "velocities"

    def __init__(self, velocities, u=None):
        self.array = _rows("velocities", velocities).copy()
        self.array.flags.writeable = False
        centred = self.array - self.array.mean(axis=0)
        own = float(np.einsum("ij,ij->", centred, centred)) / (3.0 * self.array.shape[0])
        if not own > 0.0:
            raise ValueError("velocities must not all be equal (their temperature is zero)")
        self.u = None if u is None else _temperature("u", u)
        self._own = own

    @property
    def n_particles(self) -> int:
        """N, the rows of the array."""
        return self.array.shape[0]

    def params(self) -> dict:
        return {"velocities": self.array.tolist(), "u": self.u}

    def key(self) -> dict:
        digest = hashlib.sha256(self.array.tobytes()).hexdigest()
        return {"initial": self.kind, "n": self.n_particles, "u": self.u, "sha256": digest}

    @property
    def temperature(self) -> float:
        return self._own if self.u is None else self.u

    def sample(self, n, rng=None, *, normalise=True) -> np.ndarray:
        n = checks.integer("n", n, low=2)
        if n != self.n_particles:
            raise ValueError(
                f"velocities has {self.n_particles} rows but the run has n_particles = {n}"
            )
        if not normalise:
            return self.array.copy()
        if self.u is None:
            return self.array - self.array.mean(axis=0)
        return normalised(self.array, self.u)

    def label(self) -> str:
        return f"given velocities, u = {self.temperature:.4g}"


class FinalState(Velocities):
    """The last state of another run: its velocities and, from EDMD, its positions.

    Parameters
    ----------
    velocities : array (N, 3), (T0/m)^{1/2} of that run
    positions : array (N, 3) or None, σ
        EDMD positions in [0, ``box_length``) (None from DSMC, whose gas is homogeneous).
    box_length : float > 0 or None, σ
        The box edge, with ``positions``.
    u : float > 0 or None, T0
        As for :class:`Velocities`: None keeps the run's final temperature.
    source : dict or None
        What the state came from (engine, t, u, seed, law, path), JSON values.

    Build it with :meth:`of` (a ``Simulation``) or :meth:`load` (a checkpoint)."""

    kind = "final-state"

    def __init__(self, velocities, positions=None, box_length=None, u=None, source=None):
        super().__init__(velocities, u=u)
        if (positions is None) != (box_length is None):
            raise ValueError("positions and box_length must be given together")
        if positions is not None:
            self.positions = _rows("positions", positions, self.n_particles).copy()
            self.positions.flags.writeable = False
            self.box_length = checks.scalar("box_length", box_length, low=0.0, low_open=True)
        if source is not None and not isinstance(source, dict):
            raise ValueError(f"source must be a dict or None, got {type(source).__name__}")
        self.source = dict(source or {})

    def params(self) -> dict:
        pos = None if self.positions is None else self.positions.tolist()
        return {
            "velocities": self.array.tolist(),
            "positions": pos,
            "box_length": self.box_length,
            "u": self.u,
            "source": self.source,
        }

    def key(self) -> dict:
        out = super().key()
        if self.positions is not None:
            out["positions_sha256"] = hashlib.sha256(self.positions.tobytes()).hexdigest()
        return {**out, "source": self.source}

    @classmethod
    def of(cls, simulation, *, u=None) -> FinalState:
        """The state of ``simulation`` now (a ``dsmc.Simulation`` or ``edmd.Simulation``,
        typically after its last ``advance``)."""
        for attr in ("velocities", "t", "u", "parameters", "ENGINE_NAME"):
            if not hasattr(simulation, attr):
                raise ValueError(
                    f"simulation must be a dsmc or edmd Simulation, got {type(simulation).__name__}"
                )
        p = simulation.parameters()
        source = {"engine": simulation.ENGINE_NAME, "t": float(simulation.t),
                  "u": float(simulation.u)}  # fmt: skip
        source.update({k: p[k] for k in ("n_particles", "seed", "law") if k in p})
        pos = box = None
        if hasattr(simulation, "box_length"):
            pos, box = simulation.positions(), simulation.box_length
        return cls(simulation.velocities(), pos, box, u=u, source=source)

    @classmethod
    def load(cls, path, *, u=None) -> FinalState:
        """The state held by the checkpoint at ``path`` (written by either engine's
        ``save_checkpoint``; verified whole by the engine: ``docs/checkpoints.md``)."""
        path = os.fspath(path)
        try:
            with open(path, "rb") as f:
                head = f.read(16)
        except OSError as exc:
            raise ValueError(f"checkpoint {path} cannot be read: {exc}") from exc
        engine = head[8:16].rstrip(b"\0").decode("ascii", "replace")
        if head[:8] != b"GRANGAS\0" or engine not in ("DSMC", "EDMD"):
            raise ValueError(f"checkpoint refused: {path}: not a granulargas checkpoint")
        if engine == "DSMC":
            core, _ = _core.Dsmc.load(path, threads=1)
            pos = box = None
        else:
            core, _ = _core.Edmd.load(path)
            pos, box = core.positions(), core.config()["box_length"]
        cfg = core.config()
        source = {"engine": engine, "t": float(core.t), "u": float(core.u), "n_particles":
                  int(cfg["n"]), "seed": int(cfg["seed"]), "path": path}  # fmt: skip
        return cls(core.velocities(), pos, box, u=u, source=source)

    def label(self) -> str:
        engine = self.source.get("engine", "another run")
        return f"final state of {engine}, u = {self.temperature:.4g}"


def from_dataset(ds, *, member=None, order=3, u=None, negative="refuse") -> Sonine:
    """The :class:`Sonine` state of a run's last time: its u, a2 and (``order`` 3) a3 from
    the ``xarray.Dataset`` of ``dsmc.simulate`` or ``edmd.simulate`` (the ensemble mean, or
    member ``member`` where the Dataset has ``<name>_member``).

    A Dataset holds no particle velocities, so this is the final state as far as its first
    Sonine coefficients describe it; :meth:`FinalState.of` and :meth:`FinalState.load` give
    the velocities themselves. ``u`` (T0) overrides the final temperature; ``negative`` is
    :class:`Sonine`'s (a measured a3 > 0 makes f negative at large c: ``order=2`` drops it)."""
    order = checks.integer("order", order, low=2, high=3)

    def last(name):
        if member is None:
            return float(ds[name].isel(t=-1))
        if f"{name}_member" not in ds:
            raise ValueError(f"member = {member} given, but the Dataset has no {name}_member")
        m = checks.integer("member", member, low=0, high=ds.sizes["member"] - 1)
        return float(ds[f"{name}_member"].isel(member=m, t=-1))

    a3 = last("a3") if order == 3 else 0.0
    return Sonine(last("a2"), a3, last("u") if u is None else u, negative=negative)


def as_initial(initial) -> InitialState:
    """``initial`` as an :class:`InitialState`: None is ``Maxwellian()`` (the engines' own);
    anything else that is not one is refused, naming ``initial``."""
    if initial is None:
        return Maxwellian()
    if not isinstance(initial, InitialState):
        raise ValueError(
            "initial must be a granulargas.engines.initial.InitialState (Maxwellian, Sonine, "
            f"Velocities, FinalState) or None, got {type(initial).__name__}"
        )
    return initial


def initial_velocities(state, n_particles: int, seed: int) -> np.ndarray:
    """The velocities a run of ``n_particles`` and engine seed ``seed`` starts from in the
    initial state ``state`` (not native; both engines use it): ``state.velocities(n, seed)``,
    float64 (n_particles, 3), (T0/m)^{1/2}, zero mean, temperature ``state.temperature``; a
    state that does not fit the run (a velocity array of another N) is refused naming
    ``initial``."""
    try:
        return state.velocities(n_particles, seed)
    except ValueError as exc:
        raise ValueError(f"initial: {exc}") from exc


def recorded_initial(key):
    """The initial state of a checkpoint's records (either engine's) from its
    :meth:`~granulargas.engines.initial.InitialState.key` (None: the native
    Maxwellian). A state whose key is its whole dict is rebuilt; one that keeps only a
    digest of an array (:class:`~granulargas.engines.initial.Velocities`,
    :class:`~granulargas.engines.initial.FinalState`) cannot be, and a loaded run continues
    from its checkpoint anyway: a :class:`RecordedInitial` then carries its key."""
    if key is None:
        return None
    try:
        state = from_dict(key)
    except (ValueError, TypeError):
        return RecordedInitial(key)
    return state if state.key() == key else RecordedInitial(key)


class RecordedInitial(InitialState):
    """The initial state of a loaded run that only its key describes (a digest of its
    velocity array): enough for the run's identity and attributes; it cannot be sampled."""

    def __init__(self, key: dict):
        self._key = dict(key)

    def params(self) -> dict:
        return dict(self._key)

    def key(self) -> dict:
        return dict(self._key)

    def to_dict(self) -> dict:
        return dict(self._key)

    @property
    def temperature(self) -> float:
        u = self._key.get("u")
        return math.nan if u is None else float(u)

    def sample(self, n, rng, *, normalise=True) -> np.ndarray:
        raise ValueError(
            f"initial: the state {self._key.get('initial')!r} of a checkpoint is known by its "
            "digest only and cannot be sampled again"
        )


def kinds() -> tuple[str, ...]:
    """The kinds :func:`from_dict` knows."""
    return _REGISTRY.names()


def from_dict(d: dict) -> InitialState:
    """The state of ``{"initial": kind, **params}`` (:meth:`InitialState.to_dict`); a
    missing ``"initial"`` key is the Maxwellian."""
    return _REGISTRY.from_dict(d, Maxwellian.kind)
