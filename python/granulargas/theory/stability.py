"""Linear stability of the homogeneous cooling state (HCS) of inelastic hard spheres with the
Enskog transport coefficients: when a periodic cubic box of side L becomes unstable to the
shear (vortex) and heat (clustering) modes, and, for viscoelastic spheres, when it becomes
stable again as the gas cools and ε → 1.

Transport coefficients
----------------------
Garzó & Dufty, Phys. Rev. E 59, 5895 (1999) (GD), d = 3, standard first Sonine approximation
(Maxwellian weight), Carnahan–Starling χ = g2(σ) (:func:`granulargas.theory.dense.
g2_carnahan_starling`), c* = 2 a2 (GD's c* is twice the paper's a2: the HCS distribution is
f_M[1 + a2 S2(c²)] with S2(x) = x²/2 − 5x/2 + 15/8, c = v/(2T/m)^{1/2}). Reduced as GD do:
η* = η/η0, γ* = γ/η0 (bulk viscosity), κ* = κ/κ0 (thermal conductivity), μ* = nμ/(Tκ0)
(heat flux q = −κ∇T − μ∇n), ζ* = ζ/ν0, with η0 = (5/16) σ^{-2} (mT/π)^{1/2}, κ0 = 15η0/(4m)
(k_B = 1) and ν0 = nT/η0 = (16/5) √π n σ² (T/m)^{1/2}:

* p* = p/(nT) = 1 + 2(1 + ε)φχ;
* ζ* = (5/12) χ (1 − ε²)(1 + 3c*/32);
* ν_η* = χ (1 − (1 − ε)²/4)(1 − c*/64), ν_κ* = (χ/3)(1 + ε)[1 + (33/16)(1 − ε)
  + (19 − 3ε) c*/1024];
* η_k* = [1 − (2/5)(1 + ε)(1 − 3ε)φχ]/(ν_η* − ζ*/2),
  γ* = (128/(5π)) φ²χ (1 + ε)(1 − c*/32),
  η* = η_k* [1 + (4/5)φχ(1 + ε)] + (3/5) γ*;
* κ_k* = (2/3)[1 + (1 + p*) c*/2 + (3/5)φχ(1 + ε)²(2ε − 1 + ((1 + ε)/2 − 5/(3(1 + ε))) c*)]
  /(ν_κ* − 2ζ*),
  κ* = κ_k* [1 + (6/5)φχ(1 + ε)] + (256/(25π)) φ²χ (1 + ε)(1 + 7c*/32);
* μ_k* = 2[(1 + φ∂_φ ln χ) ζ* κ_k* + (p*/3)(1 + φ∂_φ ln p*) c*
  − (4/5)φχ(1 + (φ/2)∂_φ ln χ)(1 + ε)(ε(1 − ε) + (4/3 + ε(1 − ε)) c*/4)]/(2ν_κ* − 3ζ*),
  μ* = μ_k* [1 + (6/5)φχ(1 + ε)];
* ζ_U (the cooling rate to first order, ζ = ζ0 + ζ_U ∇·U): its collisional-transfer part
  ζ10 = −2φχ(1 − ε²) (exact for any isotropic HCS distribution: the mean approach velocity
  of a colliding pair at contact shifts by −σ σ̂σ̂:∇U); the kinetic part ζ11 (Lutsko 2005,
  Garzó 2005), O((1 − ε²)² φχ), is neglected (about 2 % of ζ10 at ε = 0.8, φ = 0.2 by the
  monodisperse limit of the mixture expressions in MFIX's GHD theory, an estimate). ζ_U enters
  neither k_⊥ nor k_∥ (only the sound modes and the heat mode away from its zero).

Cross-checked against the same formulas in MFIX's ``GD_99`` kinetic theory (which writes
1 + φ dχ/dφ where GD's density derivative of ζ0 ∝ nχ gives 1 + φ ∂_φ ln χ; we use the latter),
the dilute limit of Brey, Dufty, Kim & Santos, PRE 58, 4638 (1998), and the elastic Enskog
values (Chapman & Cowling, ch. 16); see ``tests/test_stability.py`` and ``docs/stability.md``.

a2 of the HCS (argument ``a2``): ``"gd"`` (default) GD's closed form
a2 = 16(1 − ε)(1 − 2ε²)/(81 − 17ε + 30ε²(1 − ε)), the a2 their coefficients were derived with
(linear in c*); it equals this project's ``hierarchy.scaling_state(ε, order=2)`` (the linear
variant). ``"quadratic"``: the order-2 stationary point with the quadratic terms of μ2, μ4,
which ``kinetics.solve(Constant(ε), t)`` relaxes to. Or a number.

Hydrodynamic modes
------------------
The Enskog–Navier–Stokes equations linearised about the HCS in ρ = δn/n, θ = δT/T and
w = δU/(T/m)^{1/2} (T = T_HCS(t)), Fourier e^{ik·r}, time s with ds = ν0(t) dt and
q = k (T/m)^{1/2}/ν0 = (5√π/(96 φ)) kσ (time independent): the transverse w_⊥ obeys
∂_s w_⊥ = (ζ*/2 − η* q²) w_⊥, and (ρ, θ, W), w_∥ = iW, the real matrix

    [ 0,                        0,                        q                   ]
    [ −ζ*C_ζ − (5/2)μ*q²,       −ζ*χ_T − (5/2)κ*q²,       q(2p*/3 + ζ_U)      ]
    [ −q C_p,                   −q p_T,                   ζ*/2 − (4η*/3 + γ*)q² ]

with C_p = ∂(n p*)/∂n = p*(1 + φ∂_φ ln p*), C_ζ = ∂ln ζ/∂ln n = 1 + φ∂_φ ln χ, χ_T =
∂ln ζ/∂ln T = 1/2 and p_T = ∂(p*T)/∂T = p* for constant ε (the ζ*/2 from rescaling w by the
cooling thermal velocity, ζ*χ_T θ from the linearised cooling term δ(ζT)). Rates are given per
collision per particle: divided by the collision frequency ω R(a2), with Enskog's
ω = 4√π χ n σ² (T/m)^{1/2} (ω/ν0 = 5χ/4) and R(a2) = 1 − a2/16 − … the collision-frequency
ratio of the Sonine distribution (:func:`granulargas.theory.moments.frequency_ratio`), so
that they are rates per unit of the 𝒩 that EDMD counts. Wave numbers are in 1/σ, lengths in
σ. The critical wave numbers are closed forms: k_⊥ from ζ*/2 = η* q², k_∥ from the
determinant at eigenvalue 0,

    q_∥² = (2/5) ζ* (p_T C_ζ − C_p χ_T)/(C_p κ* − p_T μ*),

and a box of side L is unstable to a mode if 2π/L < k_c, i.e. L > L_c = 2π/k_c. References:
Brey, Ruiz-Montero & Cubero, PRE 60, 3150 (1999) (dilute); Garzó, PRE 72, 021106 (2005)
(Enskog).

Impact-speed dependent ε (e.g. viscoelastic particles)
------------------------------------------------------
Quasi-static: at each time of a ``kinetics.solve(law, t)`` solution the cooling rate per
collision is the solution's own, ζ/(ωR) = (2/3)(8π)^{-1/2} μ2/R(a2) (exactly −d ln u/d𝒩 of
the kinetic equations), and η*, γ*, κ*, μ*, p*, ζ_U are GD's at the effective constant ε_eff
whose GD cooling rate equals it (with the solution's a2, or GD's a2(ε_eff)). ε depends on T
through the thermal speed, so χ_T = 1/2 + ∂ln μ2/∂ln T (at fixed a2; viscoelastic:
(1/10) ∂ln μ2/∂ln δ′ with δ′ = δ(2u)^{1/10}, → 0.6 in all as δ′ → 0) and
p_T = p* + 2φχ ∂ε_eff/∂ln T. Neglected: the explicit time dependence of the coefficients
(relative order ζ/ω per collision, the slow drift of T), the T-dependence of a2 in f^(0), and
the spread of the impact-velocity weights that distinct transport coefficients give ε(g) (a
relative correction of order 1 − ε_eff to η*, κ*, whose leading elastic values are exact).

Thermal noise
-------------
y(𝒩) = ⟨|j_⊥(k)|²⟩/(2NT/m), j(k) = Σ v_i e^{−ik·r_i}, obeys dy/d𝒩 = r y + b with
r = 2λ_⊥/(ωR) and the fluctuation–dissipation noise b = 2νk²/(ωR) (y = 1 stays put in an
elastic fluid); with y(0) = 1, z = y − 1 obeys dz/d𝒩 = r z + c, c = r + b = ζ/(ωR), so for
constant ε y = 1 + c 𝒩 (e^{r𝒩} − 1)/(r𝒩) (:func:`shear_energy`, :func:`onset`).

Layer 2 (theory): imports only the foundation (checks) and theory modules (dense, kinetics,
hierarchy, moments) and models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy import optimize, special
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from granulargas import checks, models
from granulargas.theory import dense, hierarchy, kinetics, moments

#: The HCS a2 choices for a constant ε (besides a number).
A2_CONSTANT = ("gd", "quadratic")
#: The a2 choices along a kinetic solution: its own a2(t), or GD's a2(ε_eff).
A2_ALONG = ("solution", "gd")
#: Mode names, in the order the results list them.
MODES = ("shear", "heat")

#: (8π)^{-1/2}: u̇ = −(2/3)(8π)^{-1/2} u^{3/2} μ2 in units of τ_c(0) (kinetics).
_B0 = 1.0 / math.sqrt(8.0 * math.pi)
#: q = K_FACTOR kσ/φ: the wave number in units of ν0/(T/m)^{1/2}.
_K_FACTOR = 5.0 * math.sqrt(math.pi) / 96.0


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def a2_gd(epsilon):
    """GD's (van Noije & Ernst's) HCS a2 = c*/2 = 16(1 − ε)(1 − 2ε²)/(81 − 17ε + 30ε²(1 − ε)),
    ε in (0, 1]; float for a scalar, float64 array otherwise."""
    eps = checks.array("epsilon", epsilon, min_value=0.0, max_value=1.0)
    if np.any(eps <= 0.0):
        raise ValueError("epsilon is out of range; allowed: (0, 1]")
    return checks.shaped_like(_a2_gd(eps), epsilon)


def _a2_gd(eps):
    return (
        16.0
        * (1.0 - eps)
        * (1.0 - 2.0 * eps**2)
        / (81.0 - 17.0 * eps + 30.0 * eps**2 * (1.0 - eps))
    )


@cache
def _frequency_coefficients() -> tuple[float, float, float]:
    # R(a2) is a quadratic polynomial (moments.frequency_kernel): recover it exactly
    f0, fp, fm = (moments.frequency_ratio(x) for x in (0.0, 1.0, -1.0))
    return f0, 0.5 * (fp - fm), 0.5 * (fp + fm) - f0


def _frequency_ratio(a2):
    r0, r1, r2 = _frequency_coefficients()
    return r0 + r1 * a2 + r2 * a2 * a2


def _dlnchi(phi: float) -> float:
    """∂ln χ/∂φ of Carnahan–Starling's χ = (2 − φ)/(2(1 − φ)³)."""
    return 3.0 / (1.0 - phi) - 1.0 / (2.0 - phi)


def _gd(eps, phi: float, a2) -> dict:
    """GD's coefficients at ε (array or float), φ, a2 (same shape as ε); unvalidated."""
    eps = np.asarray(eps, dtype=float)
    a2 = np.asarray(a2, dtype=float)
    chi = dense.g2_carnahan_starling(phi)
    dl = phi * _dlnchi(phi)  # φ ∂_φ ln χ
    c = 2.0 * a2  # GD's c*
    e1 = 1.0 + eps
    p = 1.0 + 2.0 * e1 * phi * chi
    c_p = 1.0 + 2.0 * e1 * phi * chi * (2.0 + dl)  # ∂(φ p*)/∂φ
    zeta = 5.0 / 12.0 * chi * (1.0 - eps**2) * (1.0 + 3.0 / 32.0 * c)
    nu_eta = chi * (1.0 - (1.0 - eps) ** 2 / 4.0) * (1.0 - c / 64.0)
    nu_kappa = chi / 3.0 * e1 * (1.0 + 33.0 / 16.0 * (1.0 - eps) + (19.0 - 3.0 * eps) / 1024.0 * c)
    bulk = 128.0 / (5.0 * math.pi) * phi**2 * chi * e1 * (1.0 - c / 32.0)
    eta_k = (1.0 - 2.0 / 5.0 * e1 * (1.0 - 3.0 * eps) * phi * chi) / (nu_eta - zeta / 2.0)
    eta = eta_k * (1.0 + 4.0 / 5.0 * phi * chi * e1) + 3.0 / 5.0 * bulk
    kappa_source = (
        1.0
        + (1.0 + p) / 2.0 * c
        + 3.0 / 5.0 * phi * chi * e1**2 * (2.0 * eps - 1.0 + (e1 / 2.0 - 5.0 / (3.0 * e1)) * c)
    )
    kappa_k = 2.0 / 3.0 * kappa_source / (nu_kappa - 2.0 * zeta)
    kappa_coll = 256.0 / (25.0 * math.pi) * phi**2 * chi * e1 * (1.0 + 7.0 / 32.0 * c)
    kappa = kappa_k * (1.0 + 6.0 / 5.0 * phi * chi * e1) + kappa_coll
    mu_source = (
        (1.0 + dl) * zeta * kappa_k
        + c_p / 3.0 * c
        - 4.0
        / 5.0
        * phi
        * chi
        * (1.0 + dl / 2.0)
        * e1
        * (eps * (1.0 - eps) + (4.0 / 3.0 + eps * (1.0 - eps)) * c / 4.0)
    )
    mu_k = 2.0 * mu_source / (2.0 * nu_kappa - 3.0 * zeta)
    mu = mu_k * (1.0 + 6.0 / 5.0 * phi * chi * e1)
    return {
        "chi": chi,
        "pressure": p,
        "c_p": c_p,
        "c_zeta": 1.0 + dl,
        "zeta": zeta,
        "zeta_u": -2.0 * phi * chi * (1.0 - eps**2),
        "eta": eta,
        "bulk_viscosity": bulk,
        "kappa": kappa,
        "mu": mu,
        "frequency_ratio": _frequency_ratio(a2),
    }


def _restitution_epsilon(restitution) -> float:
    if isinstance(restitution, models.RestitutionLaw):
        if restitution.constant_epsilon is None:
            raise ValueError(
                "restitution: a law whose ε depends on the impact speed has no constant-ε HCS; "
                "use critical_along(kinetics.solve(law, t), ...), restabilisation or "
                "unstable_sizes"
            )
        return float(restitution.constant_epsilon)
    return checks.scalar("epsilon", restitution, low=0.0, high=1.0, low_open=True)


def _phi(packing_fraction, low_open: bool = True) -> float:
    return checks.scalar(
        "packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=low_open, high_open=True
    )


def _a2_constant(eps: float, a2) -> float:
    if isinstance(a2, str):
        checks.choice("a2", a2, A2_CONSTANT)
        if a2 == "gd":
            return float(_a2_gd(eps))
        return float(hierarchy.scaling_state(eps, order=2, linear=False).a2)
    return checks.scalar("a2", a2, low=-0.5, high=0.5)


# ---------------------------------------------------------------------------------------------
# transport coefficients
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Transport:
    """GD's Enskog transport coefficients of inelastic hard spheres (first Sonine approximation)
    at constant ε and packing fraction φ (module docstring for the formulas).

    Dimensionless floats, reduced as GD do: ``eta`` η* = η/η0, ``bulk_viscosity`` γ* = γ/η0,
    ``kappa`` κ* = κ/κ0 (thermal conductivity, GD's κ*), ``mu`` μ* = nμ/(Tκ0), ``zeta``
    ζ* = ζ0/ν0 (HCS cooling rate), ``zeta_u`` ζ_U (ζ = ζ0 + ζ_U ∇·U; dimensionless), with
    η0 = (5/16) σ^{-2} (mT/π)^{1/2}, κ0 = 15η0/(4m), ν0 = nT/η0. ``pressure`` p* = p/(nT),
    ``chi`` = g2(σ) (Carnahan–Starling), ``a2`` the HCS Sonine coefficient used (c* = 2 a2).
    """

    epsilon: float
    packing_fraction: float
    a2: float
    chi: float
    pressure: float
    zeta: float
    zeta_u: float
    eta: float
    bulk_viscosity: float
    kappa: float
    mu: float

    @property
    def c_star(self) -> float:
        """GD's c* = 2 a2."""
        return 2.0 * self.a2

    @property
    def collision_frequency(self) -> float:
        """The collision frequency ωR(a2) in units of ν0: (5/4) χ R(a2)."""
        return 1.25 * self.chi * float(_frequency_ratio(self.a2))

    @property
    def cooling_per_collision(self) -> float:
        """ζ0/(ωR(a2)) = −d ln T/d𝒩: the cooling rate per collision per particle,
        (1/3)(1 − ε²)(1 + 3a2/16)/R(a2)."""
        return self.zeta / self.collision_frequency


_TRANSPORT_FIELDS = ("chi", "pressure", "zeta", "zeta_u", "eta", "bulk_viscosity", "kappa", "mu")


def transport(epsilon, packing_fraction, a2="gd") -> Transport:
    """GD's transport coefficients at constant ``epsilon`` in (0, 1] (float or a law with a
    constant ε, ``law.constant_epsilon``), ``packing_fraction`` φ in [0, 0.5) (0: dilute)
    and HCS ``a2`` ("gd", "quadratic" or a number in [−0.5, 0.5]; module docstring)."""
    eps = _restitution_epsilon(epsilon)
    phi = _phi(packing_fraction, low_open=False)
    a = _a2_constant(eps, a2)
    g = _gd(eps, phi, a)
    return Transport(
        epsilon=eps,
        packing_fraction=phi,
        a2=a,
        **{k: float(g[k]) for k in _TRANSPORT_FIELDS},
    )


# ---------------------------------------------------------------------------------------------
# the linear equations
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Linear:
    """The coefficients of the linear equations (per ν0, wave numbers q), floats or arrays."""

    phi: float
    zeta: object
    chi_t: object
    c_zeta: object
    pressure: object
    p_t: object
    c_p: object
    zeta_u: object
    eta: object
    nu_l: object
    kappa: object
    mu: object
    rate: object  # ν0/(ωR): per ν0 → per collision

    def q(self, k):
        return _K_FACTOR / self.phi * k

    def k(self, q):
        return q * self.phi / _K_FACTOR

    def q_shear(self):
        return np.sqrt(self.zeta / (2.0 * self.eta))

    def q_heat(self):
        num = self.zeta * (self.p_t * self.c_zeta - self.c_p * self.chi_t)
        den = self.c_p * self.kappa - self.p_t * self.mu
        return np.sqrt(np.maximum(2.0 / 5.0 * num / den, 0.0))  # < 0: stable at every k


def _linear_from_gd(g: dict, phi: float, chi_t=0.5, p_t=None) -> _Linear:
    return _Linear(
        phi=phi,
        zeta=g["zeta"],
        chi_t=chi_t,
        c_zeta=g["c_zeta"],
        pressure=g["pressure"],
        p_t=g["pressure"] if p_t is None else p_t,
        c_p=g["c_p"],
        zeta_u=g["zeta_u"],
        eta=g["eta"],
        nu_l=4.0 / 3.0 * g["eta"] + g["bulk_viscosity"],
        kappa=g["kappa"],
        mu=g["mu"],
        rate=1.0 / (1.25 * g["chi"] * g["frequency_ratio"]),
    )


def _constant_linear(restitution, packing_fraction, a2) -> _Linear:
    eps = _restitution_epsilon(restitution)
    phi = _phi(packing_fraction)
    return _linear_from_gd(_gd(eps, phi, _a2_constant(eps, a2)), phi)


def _longitudinal_polynomial(co: _Linear, q):
    """(A2, A1, A0) of λ³ + A2 λ² + A1 λ + A0 = det(λ − M_∥) per ν0, for wave numbers q."""
    a = q
    b = -co.zeta * co.c_zeta - 2.5 * co.mu * q * q
    c = -co.zeta * co.chi_t - 2.5 * co.kappa * q * q
    d = q * (2.0 * co.pressure / 3.0 + co.zeta_u)
    e = -q * co.c_p
    f = -q * co.p_t
    g = co.zeta / 2.0 - co.nu_l * q * q
    return -(c + g), c * g - d * f - a * e, -a * (b * f - c * e)


@dataclass(frozen=True, eq=False)
class Modes:
    """Eigenvalues of the linearised equations per collision per particle (rates of the mode
    amplitudes in the thermal-velocity scaling; > 0: growth) at wave numbers ``k`` [1/σ].

    ``shear`` (float64, k's shape): the two transverse modes (degenerate), ζ/2 − νk² over ωR;
    ``heat`` (float64): the real longitudinal mode that tends to ζ/2 as k → 0 (the largest real
    root; the label is meaningful in the hydrodynamic range k ℓ ≲ 1); ``sound`` (complex128,
    k's shape + (2,)): the other two (a complex pair, larger imaginary part first, or two real
    roots where over-damped); ``longitudinal`` (complex128, (..., 3)): heat, then sound."""

    k: np.ndarray
    shear: np.ndarray
    heat: np.ndarray
    sound: np.ndarray
    longitudinal: np.ndarray


def _modes(co: _Linear, k: np.ndarray) -> Modes:
    q = co.q(k)
    shear = co.rate * (co.zeta / 2.0 - co.eta * q * q)
    a2, a1, a0 = (np.broadcast_to(x, q.shape).ravel() for x in _longitudinal_polynomial(co, q))
    comp = np.zeros((a2.size, 3, 3))
    comp[:, 0, :] = -np.stack([a2, a1, a0], axis=-1)
    comp[:, 1, 0] = 1.0
    comp[:, 2, 1] = 1.0
    roots = (
        np.linalg.eigvals(comp).astype(complex) * np.broadcast_to(co.rate, q.shape).ravel()[:, None]
    )
    scale = 1.0 + np.max(np.abs(roots), axis=-1, keepdims=True)
    real = np.abs(roots.imag) <= 1e-10 * scale
    heat_i = np.argmax(np.where(real, roots.real, -np.inf), axis=-1)
    others = np.sort(np.stack([(heat_i + 1) % 3, (heat_i + 2) % 3], axis=-1), axis=-1)
    heat = roots[np.arange(roots.shape[0]), heat_i]
    sound = np.take_along_axis(roots, others, axis=-1)
    swap = sound[:, 0].imag < sound[:, 1].imag
    sound[swap] = sound[swap][:, ::-1]
    longitudinal = np.concatenate([heat[:, None], sound], axis=-1)
    shape = q.shape
    return Modes(
        k=k,
        shear=np.asarray(shear, dtype=float),
        heat=heat.real.reshape(shape),
        sound=sound.reshape((*shape, 2)),
        longitudinal=longitudinal.reshape((*shape, 3)),
    )


def modes(restitution, packing_fraction, k, a2="gd") -> Modes:
    """The hydrodynamic modes at wave numbers ``k`` [1/σ, >= 0, any shape] of a gas with
    constant ``restitution`` ε in (0, 1] (float or :class:`granulargas.Constant`) at
    ``packing_fraction`` φ in (0, 0.5), per collision per particle (:class:`Modes`). The
    longitudinal eigenvalues are the roots of the characteristic cubic of the 3×3 matrix of the
    module docstring, whose coefficients are written out."""
    co = _constant_linear(restitution, packing_fraction, a2)
    kk = checks.array("k", k)
    return _modes(co, kk)


def linear_matrix(restitution, packing_fraction, k_vector, a2="gd") -> np.ndarray:
    """The full linear matrix per collision per particle for wave vector(s) ``k_vector``
    [1/σ, shape (..., 3)] acting on (δn/n, δT/T, w_x, w_y, w_z) (w = δU/(T/m)^{1/2}, Fourier
    amplitudes of e^{ik·r}): complex128, shape (..., 5, 5). Its eigenvalues are the two shear
    modes and the three longitudinal ones of :func:`modes` (an independent construction: the
    vector equations, any direction of k)."""
    co = _constant_linear(restitution, packing_fraction, a2)
    kv = checks.array("k_vector", k_vector, min_value=None)
    if kv.ndim == 0 or kv.shape[-1] != 3:
        raise ValueError(f"k_vector must have shape (..., 3), got {kv.shape}")
    q = co.q(kv)
    q2 = np.sum(q * q, axis=-1)
    m = np.zeros((*kv.shape[:-1], 5, 5), dtype=complex)
    m[..., 0, 2:] = -1j * q
    m[..., 1, 0] = -co.zeta * co.c_zeta - 2.5 * co.mu * q2
    m[..., 1, 1] = -co.zeta * co.chi_t - 2.5 * co.kappa * q2
    m[..., 1, 2:] = -1j * (2.0 * co.pressure / 3.0 + co.zeta_u) * q
    shear = co.zeta / 2.0 - co.eta * q2
    cross = co.nu_l - co.eta  # η/3 + γ: the coefficient of ∇(∇·U)
    for i in range(3):
        m[..., 2 + i, 0] = -1j * q[..., i] * co.c_p
        m[..., 2 + i, 1] = -1j * q[..., i] * co.p_t
        for j in range(3):
            m[..., 2 + i, 2 + j] = -cross * q[..., i] * q[..., j] + (shear if i == j else 0.0)
    return m * co.rate


# ---------------------------------------------------------------------------------------------
# critical wave numbers
# ---------------------------------------------------------------------------------------------


def _lengths(k):
    with np.errstate(divide="ignore"):
        return np.where(k > 0, 2.0 * np.pi / np.where(k > 0, k, 1.0), np.inf)


def _particles(length, phi):
    return 6.0 * phi * np.asarray(length, dtype=float) ** 3 / math.pi


@dataclass(frozen=True)
class Critical:
    """Critical wave numbers [1/σ] and box sides [σ] of a gas with constant ε at packing
    fraction φ: ``k_shear`` = k_⊥, ``k_heat`` = k_∥, ``L_shear`` = 2π/k_⊥, ``L_heat`` =
    2π/k_∥ (inf in the elastic limit), and ``N_shear``, ``N_heat`` = 6φL³/π, the particle
    numbers of those boxes. A periodic box of side L (N particles) is unstable to a mode for
    L > L_c (N > N_c)."""

    epsilon: float
    packing_fraction: float
    k_shear: float
    k_heat: float
    L_shear: float
    L_heat: float
    N_shear: float
    N_heat: float


def critical(epsilon, packing_fraction, a2="gd") -> Critical:
    """The closed-form critical wave numbers and box sides of the shear and heat modes
    (module docstring) for constant ``epsilon`` in (0, 1] and ``packing_fraction`` in (0, 0.5)."""
    co = _constant_linear(epsilon, packing_fraction, a2)
    k_s = float(co.k(co.q_shear()))
    k_h = float(co.k(co.q_heat()))
    ls, lh = float(_lengths(k_s)), float(_lengths(k_h))
    return Critical(
        epsilon=_restitution_epsilon(epsilon),
        packing_fraction=co.phi,
        k_shear=k_s,
        k_heat=k_h,
        L_shear=ls,
        L_heat=lh,
        N_shear=float(_particles(ls, co.phi)),
        N_heat=float(_particles(lh, co.phi)),
    )


def critical_table(epsilons=(0.9, 0.8), packing_fractions=(0.1, 0.2), a2="gd") -> str:
    """A Markdown table of k_⊥, k_∥ [1/σ], L_⊥, L_∥ [σ] and N_⊥, N_∥ for each ε and φ (the
    table of ``docs/stability.md``)."""
    eps = checks.array("epsilons", epsilons, min_value=0.0, max_value=1.0, ndim=1)
    phis = checks.array("packing_fractions", packing_fractions, max_value=0.5, ndim=1)
    lines = [
        "| φ | ε | k_⊥ [1/σ] | k_∥ [1/σ] | L_⊥ [σ] | L_∥ [σ] | N_⊥ | N_∥ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for phi in phis:
        for e in eps:
            c = critical(float(e), float(phi), a2=a2)
            lines.append(
                f"| {phi:g} | {e:g} | {c.k_shear:.4f} | {c.k_heat:.4f} | {c.L_shear:.2f} | "
                f"{c.L_heat:.2f} | {c.N_shear:.4g} | {c.N_heat:.4g} |"
            )
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# viscoelastic particles: quasi-static along a kinetic solution
# ---------------------------------------------------------------------------------------------


def _check_solution(solution) -> kinetics.KineticSolution:
    if not isinstance(solution, kinetics.KineticSolution):
        raise ValueError("solution must be a granulargas.kinetics.KineticSolution")
    if solution.model == "paper" or solution.order != 2:
        raise ValueError(
            "solution must be a law's (solve(law, t); not the 'paper' model) at order 2 (first "
            f"Sonine), got model {solution.model!r}, order {solution.order}"
        )
    return solution


def _epsilon_matched(c, a2, mode: str):
    """ε_eff with GD's cooling per collision (1/3)(1 − ε²)(1 + 3a2/16)/R(a2) = c, and the a2
    that goes with it (the given one, or GD's a2(ε_eff) for mode "gd")."""
    c = np.asarray(c, dtype=float)
    a2 = np.asarray(a2, dtype=float)
    if mode == "solution":
        one_m = 3.0 * c * _frequency_ratio(a2) / (1.0 + 3.0 * a2 / 16.0)
        if np.any(one_m >= 1.0):
            raise ValueError("solution: its cooling rate exceeds that of any ε in (0, 1]")
        return np.sqrt(1.0 - one_m), a2

    def gd_cooling(e):
        a = _a2_gd(e)
        return (1.0 - e * e) * (1.0 + 3.0 * a / 16.0) / (3.0 * _frequency_ratio(a))

    lo = 1e-9
    top = gd_cooling(lo)
    out = np.empty(c.shape)
    for i, ci in np.ndenumerate(c):
        if not 0.0 < ci < top:
            raise ValueError("solution: its cooling rate is out of the range of GD's ε in (0, 1]")
        out[i] = optimize.brentq(lambda e, ci=ci: gd_cooling(e) - ci, lo, 1.0, xtol=1e-15)
    return out, _a2_gd(out)


def _law_linear(moments_2, u, a2, phi, mode, h: float = 1e-2) -> tuple:
    """(_Linear, ε_eff, cooling per collision, χ_T, a2 used) at states (u, a2) of a gas whose
    ε depends on the impact speed, μ2(u, a2) from ``moments_2``
    (:class:`~granulargas.theory.law_moments.LawMoments` of order 2); the u-derivatives by
    central differences in ln u with step ``h``."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    a2 = np.atleast_1d(np.asarray(a2, dtype=float))

    def cooling(scale):
        mu2 = np.array([moments_2.mu2_mu4(x * scale, a)[0] for x, a in zip(u, a2, strict=True)])
        return 2.0 / 3.0 * _B0 * mu2 / _frequency_ratio(a2), mu2

    c, _ = cooling(1.0)
    c_up, mu_up = cooling(math.exp(h))
    c_dn, mu_dn = cooling(math.exp(-h))
    if np.any(mu_dn < 0.0) or np.any(mu_up < 0.0):
        raise ValueError("solution: μ2 must be >= 0 along it (a gas that does not heat up)")
    # where the gas is elastic (μ2 = 0: ζ = 0, L_c = ∞) χ_T does not enter
    live = (mu_up > 0.0) & (mu_dn > 0.0)
    chi_t = np.full(u.shape, 0.5)
    chi_t[live] += (np.log(mu_up[live]) - np.log(mu_dn[live])) / (2.0 * h)
    eps, a_used = _epsilon_matched(c, a2, mode)
    eps_up, _ = _epsilon_matched(c_up, a2, mode)
    eps_dn, _ = _epsilon_matched(c_dn, a2, mode)
    g = _gd(eps, phi, a_used)
    deps_dlnt = (eps_up - eps_dn) / (2.0 * h)  # ∂ε_eff/∂ln T
    p_t = g["pressure"] + 2.0 * phi * g["chi"] * deps_dlnt
    return _linear_from_gd(g, phi, chi_t=chi_t, p_t=p_t), eps, c, chi_t, a_used


def _along(solution, phi, mode):
    """(_Linear, ε, cooling per collision, χ_T, a2 used) at the solution's states."""
    u, a2 = solution.u, solution.a2
    eps = solution.law.constant_epsilon
    if eps is not None:
        a_used = np.asarray(a2, dtype=float) if mode == "solution" else np.full_like(u, _a2_gd(eps))
        g = _gd(np.full_like(a_used, eps), phi, a_used)
        co = _linear_from_gd(g, phi)
        c = g["zeta"] / (1.25 * g["chi"] * g["frequency_ratio"])
        return co, np.full_like(a_used, eps), c, np.full_like(a_used, 0.5), a_used
    return _law_linear(kinetics.first_sonine_moments(solution), u, a2, phi, mode)


@dataclass(frozen=True, eq=False)
class CriticalAlong:
    """Critical wave numbers and box sides along a kinetic solution (float64 arrays of the
    solution's length): ``t`` [τ_c(0)], ``u`` = T/T0, ``collisions_per_particle`` 𝒩,
    ``epsilon`` ε_eff (ε for a constant-ε solution), ``a2`` (used in GD's coefficients),
    ``cooling_per_collision`` ζ/(ωR) = −d ln u/d𝒩, ``cooling_exponent`` χ_T = ∂ln ζ/∂ln T,
    ``k_shear``, ``k_heat`` [1/σ], ``L_shear``, ``L_heat`` [σ]."""

    t: np.ndarray
    u: np.ndarray
    collisions_per_particle: np.ndarray
    epsilon: np.ndarray
    a2: np.ndarray
    cooling_per_collision: np.ndarray
    cooling_exponent: np.ndarray
    k_shear: np.ndarray
    k_heat: np.ndarray
    L_shear: np.ndarray
    L_heat: np.ndarray


def critical_along(solution, packing_fraction, a2="solution") -> CriticalAlong:
    """k_⊥(t), k_∥(t), L_⊥(t), L_∥(t) quasi-statically along ``solution`` (``kinetics.solve(law,
    t)``, any law, order 2) at ``packing_fraction`` φ in (0, 0.5); ``a2``: "solution" (its a2(t)
    in GD's coefficients, default) or "gd" (GD's a2(ε_eff)). Module docstring for the rest."""
    sol = _check_solution(solution)
    phi = _phi(packing_fraction)
    checks.choice("a2", a2, A2_ALONG)
    co, eps, c, chi_t, a_used = _along(sol, phi, a2)
    k_s = co.k(co.q_shear())
    k_h = co.k(co.q_heat())
    return CriticalAlong(
        t=sol.t.copy(),
        u=sol.u.copy(),
        collisions_per_particle=sol.collisions_per_particle.copy(),
        epsilon=np.asarray(eps, dtype=float),
        a2=np.asarray(a_used, dtype=float),
        cooling_per_collision=np.asarray(c, dtype=float),
        cooling_exponent=np.asarray(chi_t, dtype=float),
        k_shear=k_s,
        k_heat=k_h,
        L_shear=_lengths(k_s),
        L_heat=_lengths(k_h),
    )


@dataclass(frozen=True)
class Restabilisation:
    """Whether a box of side ``box_length`` [σ] is unstable to ``mode`` ("shear" or "heat")
    at t = 0, and when it becomes stable again (L_c(t) = L): ``t`` [τ_c(0)],
    ``collisions_per_particle`` 𝒩 and ``temperature_time`` 𝒯 = T0/T at that time; all inf if
    it stays unstable up to ``t_max``, and 0, 0, 1 if it is stable from the start."""

    mode: str
    box_length: float
    unstable_initially: bool
    t: float
    collisions_per_particle: float
    temperature_time: float


def _time_grid(t_max: float, n: int) -> np.ndarray:
    return np.concatenate([[0.0], np.logspace(-3.0, math.log10(t_max), n)])


def restabilisation(
    restitution, packing_fraction, box_length, t_max=1e12, a2="solution", n_grid: int = 300
) -> dict:
    """For a gas of a restitution law (or viscoelastic spheres of ``restitution`` δ in
    (0, 0.5], the legacy form) at ``packing_fraction`` φ in a periodic box of side
    ``box_length`` [σ]: a :class:`Restabilisation` for each mode (dict keyed "shear", "heat").

    The kinetic equations (order 2) are solved on ``n_grid`` times log-spaced to
    ``t_max`` [τ_c(0), <= kinetics.T_MAX]; L_c(t) there brackets the crossing, which is then
    refined by Brent's method on L_c at states (ln u, a2, 𝒩) interpolated by cubic splines in
    ln(1 + t), L_c recomputed exactly at each."""
    law = restitution
    if not isinstance(law, models.RestitutionLaw):
        law = models.Viscoelastic(checks.scalar("delta", law, low=0.0, high=0.5, low_open=True))
    phi = _phi(packing_fraction)
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    t_max = checks.scalar("t_max", t_max, low=1e-2, high=kinetics.T_MAX)
    checks.choice("a2", a2, A2_ALONG)
    n_grid = checks.integer("n_grid", n_grid, low=20, high=100_000)
    sol = kinetics.solve(law, _time_grid(t_max, n_grid))
    along = critical_along(sol, phi, a2=a2)
    s = np.log1p(sol.t)
    splines = [CubicSpline(s, y) for y in (np.log(sol.u), sol.a2, sol.collisions_per_particle)]
    moments_2 = kinetics.first_sonine_moments(sol)

    def length(si: float, mode: str) -> float:
        u = math.exp(float(splines[0](si)))
        co = _law_linear(moments_2, [u], [float(splines[1](si))], phi, a2)[0]
        q = co.q_shear() if mode == "shear" else co.q_heat()
        return float(_lengths(co.k(q))[0])

    out = {}
    for mode in MODES:
        lc = along.L_shear if mode == "shear" else along.L_heat
        if not box > lc[0]:
            out[mode] = Restabilisation(mode, box, False, 0.0, 0.0, 1.0)
            continue
        above = np.flatnonzero(lc >= box)
        if above.size == 0:
            out[mode] = Restabilisation(mode, box, True, math.inf, math.inf, math.inf)
            continue
        j = int(above[0])
        root = optimize.brentq(lambda x, m=mode: length(x, m) - box, s[j - 1], s[j], xtol=1e-13)
        out[mode] = Restabilisation(
            mode,
            box,
            True,
            float(np.expm1(root)),
            float(splines[2](root)),
            float(math.exp(-float(splines[0](root)))),
        )
    return out


def unstable_sizes(restitution, packing_fraction, a2=None) -> dict:
    """The box sides [σ] and particle numbers N = 6φL³/π beyond which each mode is unstable:
    ``{"shear": {"L": L_⊥, "N": N_⊥}, "heat": {"L": L_∥, "N": N_∥}}`` (a box is unstable to a
    mode for L > L, N > N; inf for an elastic gas). ``restitution``: ε in (0, 1] or a law
    with a constant ε (``a2`` default "gd"), or any other law, e.g.
    :class:`granulargas.Viscoelastic` (the initial state, u = 1, a2 = 0; ``a2`` default
    "solution"); the thresholds of a viscoelastic gas grow as it cools (:func:`critical_along`,
    :func:`restabilisation`)."""
    phi = _phi(packing_fraction)
    if isinstance(restitution, models.RestitutionLaw) and restitution.constant_epsilon is None:
        sol = kinetics.solve(restitution, [0.0])
        c = critical_along(sol, phi, a2="solution" if a2 is None else a2)
        ls, lh = float(c.L_shear[0]), float(c.L_heat[0])
    else:
        c = critical(restitution, phi, a2="gd" if a2 is None else a2)
        ls, lh = c.L_shear, c.L_heat
    return {
        "shear": {"L": ls, "N": float(_particles(ls, phi))},
        "heat": {"L": lh, "N": float(_particles(lh, phi))},
    }


def viscoelastic_table(deltas=(0.05, 0.1, 0.2), packing_fractions=(0.1, 0.2), box_factor=2.0):
    """A Markdown table (the second of ``docs/stability.md``; seconds to compute): for each φ
    and δ the initial L_⊥, N_⊥, L_∥, N_∥ (:func:`unstable_sizes`) and, for a box of side
    L = ``box_factor`` · L_∥(0) rounded to σ, when each mode is stable again
    (:func:`restabilisation`, 𝒩 and t [τ_c(0)])."""
    ds = checks.array("deltas", deltas, max_value=0.5, ndim=1)
    phis = checks.array("packing_fractions", packing_fractions, max_value=0.5, ndim=1)
    factor = checks.scalar("box_factor", box_factor, low=1.0, low_open=True, high=100.0)
    lines = [
        "| φ | δ | L_⊥(0) [σ] | N_⊥(0) | L_∥(0) [σ] | N_∥(0) | L [σ] | shear stable again: "
        "𝒩 (t [τ_c(0)]) | heat stable again: 𝒩 (t [τ_c(0)]) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def when(r: Restabilisation) -> str:
        if not r.unstable_initially:
            return "stable"
        return f"{r.collisions_per_particle:.4g} ({r.t:.3g})"

    for phi in phis:
        for d in ds:
            size = unstable_sizes(models.Viscoelastic(float(d)), float(phi))
            box = float(round(factor * size["heat"]["L"]))
            res = restabilisation(float(d), float(phi), box)
            lines.append(
                f"| {phi:g} | {d:g} | {size['shear']['L']:.2f} | {size['shear']['N']:.4g} | "
                f"{size['heat']['L']:.2f} | {size['heat']['N']:.4g} | {box:g} | "
                f"{when(res['shear'])} | {when(res['heat'])} |"
            )
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# thermal noise: the shear-mode energy at the smallest wave number of the box
# ---------------------------------------------------------------------------------------------


def _shear_rates(co: _Linear, k: float):
    """(r, c): r = 2λ_⊥/(ωR) and c = ζ/(ωR), per collision."""
    q = co.q(k)
    return co.rate * (co.zeta - 2.0 * co.eta * q * q), co.rate * co.zeta


def _noise_source(epsilon_or_solution, packing_fraction, box_length, a2):
    phi = _phi(packing_fraction)
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    k = 2.0 * math.pi / box
    if isinstance(epsilon_or_solution, kinetics.KineticSolution):
        sol = _check_solution(epsilon_or_solution)
        mode = "solution" if a2 is None else checks.choice("a2", a2, A2_ALONG)
        co = _along(sol, phi, mode)[0]
        r, c = _shear_rates(co, k)
        n = sol.collisions_per_particle
        return "along", (CubicSpline(n, r), CubicSpline(n, c), float(n[-1]))
    co = _constant_linear(epsilon_or_solution, phi, "gd" if a2 is None else a2)
    r, c = _shear_rates(co, k)
    return "closed", (float(r), float(c))


def _integrate(r_fn, c_fn, n_end: float, events=None, n_eval=None):
    def rhs(n, z):
        return [float(r_fn(n)) * z[0] + float(c_fn(n))]

    return solve_ivp(
        rhs,
        (0.0, n_end),
        [0.0],
        method="LSODA",
        rtol=1e-10,
        atol=1e-12,
        t_eval=n_eval,
        events=events,
    )


def shear_energy(epsilon_or_solution, packing_fraction, box_length, collisions, a2=None):
    """y(𝒩) = ⟨|j_⊥(k)|²⟩/(2NT/m) at k = 2π/L (the smallest wave number of a periodic box of
    side ``box_length`` [σ]) in linear fluctuating hydrodynamics with y(0) = 1 (module
    docstring), at ``collisions`` 𝒩 (>= 0, any shape; float64 of that shape, float for a
    scalar).

    ``epsilon_or_solution``: ε in (0, 1] or a constant law (closed form
    y = 1 + c𝒩 (e^{r𝒩} − 1)/(r𝒩); ``a2`` default "gd"), or a kinetic solution of a law
    (order 2; ``a2`` default "solution"), along which dz/d𝒩 = r(𝒩) z + c(𝒩) is
    integrated (LSODA, rtol 1e-10; r, c cubic splines in 𝒩 through the solution's points),
    ``collisions`` within its range."""
    kind, data = _noise_source(epsilon_or_solution, packing_fraction, box_length, a2)
    n = checks.array("collisions", collisions)
    if kind == "closed":
        r, c = data
        return checks.shaped_like(1.0 + c * n * special.exprel(r * n), collisions)
    r_fn, c_fn, n_end = data
    if np.any(n > n_end * (1.0 + 1e-12)):
        raise ValueError(
            f"collisions must be within the solution's range [0, {n_end}] collisions per particle"
        )
    flat = np.minimum(np.ravel(n), n_end)
    order = np.argsort(flat)
    res = _integrate(r_fn, c_fn, n_end, n_eval=flat[order])
    if not res.success:
        raise RuntimeError(f"the shear-mode energy could not be integrated: {res.message}")
    out = np.empty(flat.size)
    out[order] = 1.0 + res.y[0]
    return checks.shaped_like(out.reshape(n.shape), collisions)


def onset(epsilon_or_solution, packing_fraction, box_length, factor=10.0, a2=None) -> float:
    """The collisions per particle 𝒩 at which the shear-mode energy y(𝒩) of
    :func:`shear_energy` first reaches ``factor`` F (> 1) times equipartition; inf if it never
    does (a stable box whose stationary y = 1 + c/|r| stays below F, or a solution that ends
    first). Constant ε: 𝒩 = ln(1 + r(F − 1)/c)/r (𝒩 = (F − 1)/c at r = 0)."""
    f = checks.scalar("factor", factor, low=1.0, low_open=True)
    kind, data = _noise_source(epsilon_or_solution, packing_fraction, box_length, a2)
    if kind == "closed":
        r, c = data
        if c <= 0.0:
            return math.inf
        x = r * (f - 1.0) / c
        if x <= -1.0:
            return math.inf
        return float((f - 1.0) / c) if r == 0.0 else float(math.log1p(x) / r)
    r_fn, c_fn, n_end = data

    def hit(_n, z):
        return z[0] - (f - 1.0)

    hit.terminal = True
    hit.direction = 1.0
    res = _integrate(r_fn, c_fn, n_end, events=hit)
    if not res.success:
        raise RuntimeError(f"the shear-mode energy could not be integrated: {res.message}")
    return float(res.t_events[0][0]) if res.t_events[0].size else math.inf


__all__ = [
    "A2_ALONG",
    "A2_CONSTANT",
    "MODES",
    "Critical",
    "CriticalAlong",
    "Modes",
    "Restabilisation",
    "Transport",
    "a2_gd",
    "critical",
    "critical_along",
    "critical_table",
    "linear_matrix",
    "modes",
    "onset",
    "restabilisation",
    "shear_energy",
    "transport",
    "unstable_sizes",
    "viscoelastic_table",
]
