"""The homogeneous cooling state of a granular mixture (:class:`granulargas.mixture.Mixture`)
in the Maxwellian approximation (Garzó & Dufty, PRE 60, 5706 (1999)), for any restitution law
ε_ij(g_n) of each pair of species.

Units (:mod:`granulargas.mixture`): temperatures u_i = T_i/T0, T0 the initial temperature of
the mixture; masses in the mean mass m̄; velocities in (T0/m̄)^{1/2}; time in τ_c(0), the mean
collision time at T0 with every T_i = T0 (for one species the monodisperse τ_c(0)).

Derivation
----------
Species i is a Maxwellian at T_i (mass m_i, density n_i = n x_i). In a collision of a
particle of species i with one of species j, with relative velocity g = v_i − v_j, unit
vector n̂ from i to j and normal relative speed g_n = g·n̂ > 0 (approaching), v_i changes by
−μ_ji (1 + ε) g_n n̂, μ_ji = m_j/(m_i + m_j), ε = ε_ij(g_n), and its kinetic energy by

    Δ_i = m_i [−μ_ji (1 + ε) g_n (v_i·n̂) + (1/2) μ_ji² (1 + ε)² g_n²].

Collisions of the pair happen at the rate n_i n_j σ_ij² Θ(g_n) g_n dn̂ per unit volume, so
that d(n_i (3/2) T_i)/dt = Σ_j n_i n_j σ_ij² ∫ dn̂ ⟨Θ(g_n) g_n Δ_i⟩. For two Maxwellians g is
Gaussian with variance s_ij = T_i/m_i + T_j/m_j per component, and given g the mean of v_i
is w_i g, w_i = (T_i/m_i)/s_ij. Δ_i is linear in v_i, so ⟨v_i·n̂ | g⟩ = w_i g_n, and what
remains depends on g only through g_n, a Gaussian of variance s_ij for each fixed n̂: the
angular integral gives 4π and, with g_n = x s_ij^{1/2},

    ζ_i = −(1/T_i) dT_i/dt = (2/(3 T_i)) Σ_j n_j σ_ij² (8π)^{1/2} μ_ij s_ij^{3/2}
          × [w_i M1_ij − (1/2) μ_ji M2_ij],

    M_k,ij = ∫_0^∞ x³ e^{−x²/2} (1 + ε_ij(x s_ij^{1/2}))^k dx,

μ_ij = m_i m_j/(m_i + m_j) the reduced mass (m_i μ_ji). With the excess integrals of
:mod:`granulargas.theory.law_integrals`, ΔI_jm(u) = ∫ g^{m+1} e^{−g²/2} (ε(g (2u)^{1/2})^j − 1)
dg at u = s_ij/2 (tabulated along ln u by
:class:`~granulargas.theory.law_integrals.ExcessTable`, as the monodisperse theory does),
M1 = 4 + ΔI_12 and M2 = 8 + 2 ΔI_12 + ΔI_22, so that

    w_i M1 − μ_ji M2/2 = (w_i − μ_ji)(4 + ΔI_12) − μ_ji ΔI_22/2:

the exchange term, then the dissipation term. The exchange term drives the temperatures
together and conserves energy (x_i T_i times it, summed over the pair (i, j) and (j, i),
vanishes: w_i + w_j = μ_ji + μ_ij = 1); the dissipation term is (1 − ε²) of the pair's
energy lost, shared in proportion to μ_ji. In the reduced units, dividing by
ν0 = n (T0/m̄)^{1/2} Σ_kl x_k x_l σ_kl² (8π/μ_kl)^{1/2}
(:meth:`granulargas.mixture.Mixture.frequency_factor`), every n and scale cancels.

A constant ε_ij = α_ij has M1 = 2(1 + α), M2 = 2(1 + α)², and this is Garzó & Dufty's
closed form (:func:`garzo_dufty`)

    ζ_i = (8 (2π)^{1/2}/3) Σ_j n_j μ_ji σ_ij² s_ij^{1/2} (1 + α_ij)
          × [1 − (μ_ji/2)(1 + α_ij)(1 + m_i T_j/(m_j T_i))].

One species (w = μ_ji = 1/2, s = 2T/m): ζ = −u^{1/2} ΔI_22(u)/6 τ_c(0)^{-1}, the Maxwellian
cooling rate (2/3)(8π)^{-1/2} u^{1/2} μ2(u, 0) of :mod:`granulargas.theory.kinetics`, and for
constant ε, (1 − ε²) u^{1/2}/3 (Haff).

The temperatures follow du_i/dt = −ζ_i u_i (:func:`solve`). For constant laws ζ_i is
homogeneous of degree 1/2 in the temperatures and w_i depends only on their ratios: the
scaling state has ζ_1 = ζ_2 = … with fixed T_i/T, T = Σ x_i T_i (:func:`temperature_ratios`);
for a velocity-dependent law the ratios evolve as the gas cools (:func:`solve`). The tracer
limit x_t → 0 (:func:`tracer_ratios`): the hosts' collisions with the tracer drop out of
their ζ, the tracer's with itself out of its own.

May import: what the theory may; here checks, io, mixture and law_integrals.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from granulargas import checks, io
from granulargas.mixture import Mixture
from granulargas.theory import law_integrals

#: The excess integrals (j, m) a pair needs: ΔI_12 and ΔI_22.
PAIRS = ((1, 2), (2, 2))
#: The latest time (τ_c(0)) :func:`solve` takes, as :data:`granulargas.theory.kinetics.T_MAX`.
T_MAX = 1e30
#: The tables' lattice ends this far above the highest s_ij/2 expected.
_MARGIN = math.exp(0.25)


def check_mixture(mixture) -> Mixture:
    """``mixture`` if it is a :class:`~granulargas.mixture.Mixture`, else ``ValueError``."""
    if not isinstance(mixture, Mixture):
        raise ValueError(
            f"mixture must be a granulargas.mixture.Mixture, got {type(mixture).__name__}"
        )
    return mixture


def _temperatures(name: str, u, n: int) -> np.ndarray:
    arr = checks.array(name, u, ndim=1, min_value=0.0)
    if arr.shape != (n,):
        raise ValueError(f"{name} must hold one temperature per species ({n}), got {arr.size}")
    if np.any(arr <= 0.0):
        raise ValueError(f"{name} must be > 0 for every species, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class PairRates:
    """The cooling rates split by pair and cause (1/τ_c(0), float64, shape
    (n_species, n_species)): row i, column j is what collisions with species j contribute to
    ζ_i; ``exchange`` the energy-conserving part, ``dissipation`` the loss (module
    docstring). ζ_i = Σ_j (exchange + dissipation)[i, j]."""

    exchange: np.ndarray
    dissipation: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """exchange + dissipation."""
        return self.exchange + self.dissipation

    @property
    def zeta(self) -> np.ndarray:
        """ζ_i (shape (n_species,))."""
        return self.total.sum(axis=1)


class CoolingRates:
    """ζ_i(u) of a mixture (module docstring), its integrals tabulated once per law: call it
    with the temperatures u_i = T_i/T0 (shape (n_species,)) for ζ_i [1/τ_c(0)].

    ``u_max``: the highest temperature expected (the tables extend above it on demand).
    ``packing_fraction``: φ of a dense gas (Enskog): each pair's collisions, and ν0 of the
    time unit, carry the pair's contact value χ_ij
    (:meth:`granulargas.mixture.Mixture.contact_values`); 0, the default, is the dilute gas.
    """

    def __init__(self, mixture, u_max: float = 1.0, packing_fraction: float = 0.0):
        self.mixture = check_mixture(mixture)
        u_max = checks.scalar("u_max", u_max, low=0.0, low_open=True)
        mix, n = self.mixture, self.mixture.n_species
        m = mix.masses
        self._m = m
        chi = mix.contact_values(packing_fraction)
        self._sigma2 = np.array([[mix.sigma(i, j) ** 2 for j in range(n)] for i in range(n)])
        self._sigma2 = self._sigma2 * chi
        self._mu = m[:, None] * m[None, :] / (m[:, None] + m[None, :])
        self._share = m[None, :] / (m[:, None] + m[None, :])  # μ_ji at [i, j]
        tables: dict = {}
        self._tables = {}
        for i, j in mix.pairs:
            law = mix.law(i, j)
            top = _MARGIN * 0.5 * u_max * (1.0 / m[i] + 1.0 / m[j])
            key = id(law)
            if key not in tables:
                tables[key] = law_integrals.ExcessTable(law, PAIRS, u_top=top)
            self._tables[(i, j)] = self._tables[(j, i)] = tables[key]

    @property
    def error(self) -> float:
        """The tables' largest a-posteriori relative error estimate so far."""
        return max(t.error for t in self._tables.values())

    def pair_rates(self, u, fractions=None) -> PairRates:
        """The rates by pair and cause at temperatures ``u`` (:class:`PairRates`); with
        ``fractions`` (shape (n_species,), >= 0, summing to 1) another composition of the
        same species (a fraction of 0: the tracer limit)."""
        n = self.mixture.n_species
        u = _temperatures("u", u, n)
        x = self.mixture.fractions if fractions is None else np.asarray(fractions, dtype=float)
        freq = math.fsum(
            x[i] * x[j] * self._sigma2[i, j] * math.sqrt(8.0 * math.pi / self._mu[i, j])
            for i in range(n)
            for j in range(n)
        )
        thermal = u / self._m
        exchange = np.zeros((n, n))
        dissipation = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                s = thermal[i] + thermal[j]
                d12, d22 = self._tables[(i, j)](0.5 * s)
                w = thermal[i] / s
                share = self._share[i, j]
                scale = (2.0 / (3.0 * u[i])) * x[j] * self._sigma2[i, j] * math.sqrt(8.0 * math.pi)
                scale *= self._mu[i, j] * s**1.5 / freq
                exchange[i, j] = scale * (w - share) * (4.0 + d12)
                dissipation[i, j] = -scale * 0.5 * share * d22
        return PairRates(exchange, dissipation)

    def __call__(self, u) -> np.ndarray:
        """ζ_i [1/τ_c(0)] at temperatures ``u`` (float64, shape (n_species,))."""
        return self.pair_rates(u).zeta


def cooling_rates(mixture, T) -> np.ndarray:
    """ζ_i = −d ln T_i/dt [1/τ_c(0)] of each species at temperatures ``T`` = T_i/T0
    (sequence, one per species), in the Maxwellian approximation (module docstring); float64,
    shape (n_species,)."""
    mix = check_mixture(mixture)
    u = _temperatures("T", T, mix.n_species)
    return CoolingRates(mix, u_max=float(u.max())).pair_rates(u).zeta


def pair_rates(mixture, T) -> PairRates:
    """:meth:`CoolingRates.pair_rates` at temperatures ``T`` = T_i/T0."""
    mix = check_mixture(mixture)
    u = _temperatures("T", T, mix.n_species)
    return CoolingRates(mix, u_max=float(u.max())).pair_rates(u)


def garzo_dufty(mixture, T) -> np.ndarray:
    """Garzó & Dufty's closed-form ζ_i [1/τ_c(0)] of a mixture whose pair laws are all
    constant (module docstring), at temperatures ``T`` = T_i/T0; float64, shape
    (n_species,). ``ValueError`` for a law that depends on the impact speed."""
    mix = check_mixture(mixture)
    alpha = _constant_laws(mix, "garzo_dufty")
    u = _temperatures("T", T, mix.n_species)
    m, x, n = mix.masses, mix.fractions, mix.n_species
    out = np.zeros(n)
    for i in range(n):
        for j in range(n):
            a, share = alpha[(min(i, j), max(i, j))], mix.mass_ratio(j, i)
            s = u[i] / m[i] + u[j] / m[j]
            bracket = 1.0 - 0.5 * share * (1.0 + a) * (1.0 + m[i] * u[j] / (m[j] * u[i]))
            out[i] += x[j] * share * mix.sigma(i, j) ** 2 * math.sqrt(s) * (1.0 + a) * bracket
    return 8.0 * math.sqrt(2.0 * math.pi) / 3.0 * out / mix.frequency_factor()


def _constant_laws(mix: Mixture, what: str) -> dict:
    alpha = {}
    for pair, law in mix.laws.items():
        eps = law.constant_epsilon
        if eps is None:
            raise ValueError(
                f"{what}: the pair {pair}'s law ({law.label()}) depends on the impact speed: "
                "the temperature ratios of such a mixture evolve as it cools; use "
                "granulargas.theory.mixture.solve for T_i(t)"
            )
        alpha[pair] = eps
    return alpha


# ---------------------------------------------------------------------------------------------
# the scaling state of constant laws
# ---------------------------------------------------------------------------------------------


def _scaling_state(rates: CoolingRates, fractions: np.ndarray) -> np.ndarray:
    """T_i/T with Σ x_i T_i/T = 1 where every ζ_i is equal, for the composition ``fractions``
    (a tracer may have 0): ln(T_i/T_0) solved by scipy's hybrid Powell method."""
    n = fractions.size
    if n == 1:
        return np.ones(1)

    def temperatures(y):
        u = np.exp(np.concatenate([[0.0], y]))
        return u / float(fractions @ u)

    def residual(y):
        z = rates.pair_rates(temperatures(y), fractions).zeta
        return (z[1:] - z[0]) / z.mean()

    sol = optimize.root(residual, np.zeros(n - 1), method="hybr", options={"xtol": 1e-12})
    # "not making good progress" is hybr's word for a root found to rounding: the residual
    # decides
    if np.max(np.abs(residual(sol.x))) > 1e-11:
        raise RuntimeError(
            f"the scaling state's temperature ratios did not converge: {sol.message}"
        )
    return temperatures(sol.x)


def temperature_ratios(mixture, packing_fraction: float = 0.0) -> np.ndarray:
    """The scaling state's T_i/T of a mixture whose pair laws are all constant, T = Σ x_i T_i
    the mixture's temperature (so Σ x_i T_i/T = 1), where ζ_1 = ζ_2 = … in the Maxwellian
    approximation (module docstring); float64, shape (n_species,). A law that depends on the
    impact speed is refused (its ratios evolve: :func:`solve`). ``packing_fraction``: φ of
    the Enskog gas (:class:`CoolingRates`), 0 the dilute one."""
    mix = check_mixture(mixture)
    _constant_laws(mix, "temperature_ratios")
    return _scaling_state(CoolingRates(mix, packing_fraction=packing_fraction), mix.fractions)


def tracer_ratios(mixture, tracer: int = 0) -> np.ndarray:
    """The scaling state's T_i/T in the tracer limit x_tracer → 0 (the other species' fractions
    scaled up to sum to 1; T = Σ x_i T_i of the hosts): float64, shape (n_species,), the
    tracer's entry its T_t/T. For a binary mixture ``tracer_ratios(mix)[0]`` is T1/T2 at
    x1 → 0. Constant laws only (:func:`temperature_ratios`)."""
    mix = check_mixture(mixture)
    if mix.n_species < 2:
        raise ValueError("tracer_ratios: a mixture of one species has no tracer")
    if isinstance(tracer, (bool, np.bool_)) or not isinstance(tracer, (int, np.integer)):
        raise ValueError(f"tracer must be a species index (int), got {tracer!r}")
    if not 0 <= tracer < mix.n_species:
        raise ValueError(f"tracer = {tracer} is no species; allowed: 0 … {mix.n_species - 1}")
    _constant_laws(mix, "tracer_ratios")
    x = np.array(mix.fractions, dtype=float)
    x[tracer] = 0.0
    x /= x.sum()
    return _scaling_state(CoolingRates(mix), x)


# ---------------------------------------------------------------------------------------------
# T_i(t)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MixtureSolution:
    """T_i(t)/T0 of a mixture (:func:`solve`): ``t`` [τ_c(0)] (shape (n_t,)), ``u_species``
    (shape (n_t, n_species)), the ``mixture``."""

    t: np.ndarray
    u_species: np.ndarray
    mixture: Mixture

    @property
    def u(self) -> np.ndarray:
        """The mixture's T/T0 = Σ x_i T_i/T0 (shape (n_t,))."""
        return self.u_species @ self.mixture.fractions

    def ratio(self, i: int, j: int) -> np.ndarray:
        """T_i/T_j along t (shape (n_t,))."""
        i, j = self._index("i", i), self._index("j", j)
        return self.u_species[:, i] / self.u_species[:, j]

    def _index(self, name: str, i) -> int:
        n = self.mixture.n_species
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise ValueError(f"{name} must be a species index (int), got {i!r}")
        if not 0 <= i < n:
            raise ValueError(f"{name} = {i} is no species; allowed: 0 … {n - 1}")
        return int(i)

    def to_dataset(self):
        """An ``xarray.Dataset`` on (t, species): ``u_species`` and ``u``, the mixture's dict
        as JSON in the attribute ``mixture``."""
        import xarray as xr

        names = [s.name or str(k) for k, s in enumerate(self.mixture.species)]
        temp = io.reduced_units("T/T0")
        data = {
            "u_species": (("t", "species"), self.u_species,
                          {**temp, "long_name": "species temperature T_i/T0"}),
            "u": ("t", self.u, {**temp, "long_name": "mixture temperature sum_i x_i T_i/T0"}),
        }  # fmt: skip
        attrs = {
            "Conventions": io.CF_CONVENTIONS,
            "title": "granulargas: Maxwellian theory of a mixture's homogeneous cooling state",
            "mixture": json.dumps(self.mixture.to_dict()),
            **io.provenance(),
        }
        coords = {"t": ("t", self.t, dict(io.TIME_ATTRS)), "species": names}
        return xr.Dataset(data, coords=coords, attrs=attrs)


def solve(
    mixture, t, u0=None, rtol: float = 1e-10, packing_fraction: float = 0.0
) -> MixtureSolution:
    """T_i(t)/T0 of a mixture cooling freely (du_i/dt = −ζ_i u_i, module docstring).

    Parameters
    ----------
    mixture : granulargas.mixture.Mixture
    t : array_like
        Output times [τ_c(0)], >= 0, strictly increasing, at most :data:`T_MAX`.
    u0 : sequence of float, optional
        The initial T_i/T0 (one per species, > 0, with Σ x_i u0_i = 1: T0 is the mixture's
        initial temperature); default all 1.
    rtol : float
        The integrator's relative tolerance (in [1e-13, 1e-4]).
    packing_fraction : float
        φ of the Enskog gas (:class:`CoolingRates`; time in its τ_c(0)); 0, the dilute gas.
    """
    mix = check_mixture(mixture)
    times = checks.times("t", t, T_MAX)
    n = mix.n_species
    u_init = np.ones(n) if u0 is None else _temperatures("u0", u0, n)
    total = float(mix.fractions @ u_init)
    if abs(total - 1.0) > 1e-9:
        raise ValueError(
            f"u0: the initial temperatures must average to 1 (Σ x_i u0_i = 1, T0 the "
            f"mixture's initial temperature), got {total!r}"
        )
    rtol = checks.scalar("rtol", rtol, low=1e-13, high=1e-4)
    rates = CoolingRates(mix, u_max=float(u_init.max()), packing_fraction=packing_fraction)
    s_eval = np.log1p(times)

    def rhs(s, y):  # y = ln u_i, s = ln(1 + t)
        return -rates(np.exp(y)) * math.exp(s)

    if s_eval[-1] <= 0.0:
        return MixtureSolution(times, np.tile(u_init, (times.size, 1)), mix)
    sol = solve_ivp(rhs, (0.0, float(s_eval[-1])), np.log(u_init), method="LSODA",
                    t_eval=s_eval, rtol=rtol, atol=rtol * 1e-2)  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the mixture's cooling could not be integrated: {sol.message}")
    return MixtureSolution(times, np.exp(sol.y.T), mix)


__all__ = [
    "PAIRS",
    "T_MAX",
    "CoolingRates",
    "MixtureSolution",
    "PairRates",
    "check_mixture",
    "cooling_rates",
    "garzo_dufty",
    "pair_rates",
    "solve",
    "temperature_ratios",
    "tracer_ratios",
]
