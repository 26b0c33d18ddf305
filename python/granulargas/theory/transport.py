"""The Enskog transport coefficients of inelastic hard spheres in the homogeneous cooling state
(HCS): Garzó & Dufty, Phys. Rev. E 59, 5895 (1999) (GD), d = 3, standard first Sonine
approximation (Maxwellian weight), Carnahan–Starling χ = g2(σ)
(:func:`granulargas.theory.dense.g2_carnahan_starling`), c* = 2 a2 (GD's c* is twice the
paper's a2: the HCS distribution is f_M[1 + a2 S2(c²)] with S2(x) = x²/2 − 5x/2 + 15/8,
c = v/(2T/m)^{1/2}).

Reduced as GD do: η* = η/η0, γ* = γ/η0 (bulk viscosity), κ* = κ/κ0 (thermal conductivity),
μ* = nμ/(Tκ0) (heat flux q = −κ∇T − μ∇n), ζ* = ζ/ν0, with η0 = (5/16) σ^{-2} (mT/π)^{1/2},
κ0 = 15η0/(4m) (k_B = 1) and ν0 = nT/η0 = (16/5) √π n σ² (T/m)^{1/2}:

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

The hydrodynamic modes built on these coefficients are in :mod:`.hydrodynamics`.

Layer 2 (theory): imports only the foundation (checks), the mechanics (models) and theory
modules (dense, hierarchy, moments).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from granulargas import checks, models
from granulargas.theory import dense, hierarchy, moments

#: The HCS a2 choices for a constant ε (besides a number).
A2_CONSTANT = ("gd", "quadratic")


def a2_gd(epsilon):
    """GD's (van Noije & Ernst's) HCS a2 = c*/2 = 16(1 − ε)(1 − 2ε²)/(81 − 17ε + 30ε²(1 − ε)),
    ε in (0, 1]; float for a scalar, float64 array otherwise."""
    eps = checks.array("epsilon", epsilon, min_value=0.0, max_value=1.0)
    if np.any(eps <= 0.0):
        raise ValueError("epsilon is out of range; allowed: (0, 1]")
    return checks.shaped_like(a2_gd_formula(eps), epsilon)


def a2_gd_formula(eps):
    """:func:`a2_gd` without the checks: ``eps`` a float or float64 array, the result of the
    same type (for the modules that have validated ε already, e.g. in a root search)."""
    return (
        16.0
        * (1.0 - eps)
        * (1.0 - 2.0 * eps**2)
        / (81.0 - 17.0 * eps + 30.0 * eps**2 * (1.0 - eps))
    )


@cache
def frequency_coefficients() -> tuple[float, float, float]:
    """(R0, R1, R2) of the collision-frequency ratio R(a2) = R0 + R1 a2 + R2 a2² of the Sonine
    distribution: a quadratic polynomial (:func:`granulargas.theory.moments.frequency_kernel`),
    recovered exactly from :func:`granulargas.theory.moments.frequency_ratio` at a2 = 0, ±1."""
    f0, fp, fm = (moments.frequency_ratio(x) for x in (0.0, 1.0, -1.0))
    return f0, 0.5 * (fp - fm), 0.5 * (fp + fm) - f0


def frequency_ratio(a2):
    """R(a2), the collision frequency of the Sonine distribution over the Maxwellian's
    (dimensionless), by the polynomial of :func:`frequency_coefficients`: float or array of
    ``a2``'s shape, unvalidated."""
    r0, r1, r2 = frequency_coefficients()
    return r0 + r1 * a2 + r2 * a2 * a2


def dlnchi_dphi(phi: float) -> float:
    """∂ln χ/∂φ of Carnahan–Starling's χ = (2 − φ)/(2(1 − φ)³)."""
    return 3.0 / (1.0 - phi) - 1.0 / (2.0 - phi)


def gd_coefficients(eps, phi: float, a2) -> dict:
    """GD's coefficients at ε (array or float), φ, a2 (same shape as ε); unvalidated. A dict of
    dimensionless floats or arrays of ε's shape: "chi" χ, "pressure" p*, "c_p" ∂(φp*)/∂φ,
    "c_zeta" 1 + φ∂_φ ln χ, "zeta" ζ*, "zeta_u" ζ_U, "eta" η*, "bulk_viscosity" γ*, "kappa"
    κ*, "mu" μ*, "frequency_ratio" R(a2) (module docstring for the formulas)."""
    eps = np.asarray(eps, dtype=float)
    a2 = np.asarray(a2, dtype=float)
    chi = dense.g2_carnahan_starling(phi)
    dl = phi * dlnchi_dphi(phi)  # φ ∂_φ ln χ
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
        "frequency_ratio": frequency_ratio(a2),
    }


def constant_epsilon(restitution) -> float:
    """The constant ε in (0, 1] of ``restitution``: a float, or a law with a constant ε
    (``law.constant_epsilon``). Raises ValueError naming ``epsilon`` for a number out of range,
    or ``restitution`` for a law whose ε depends on the impact speed."""
    if isinstance(restitution, models.RestitutionLaw):
        if restitution.constant_epsilon is None:
            raise ValueError(
                "restitution: a law whose ε depends on the impact speed has no constant-ε HCS; "
                "use critical_along(kinetics.solve(law, t), ...), restabilisation or "
                "unstable_sizes"
            )
        return float(restitution.constant_epsilon)
    return checks.scalar("epsilon", restitution, low=0.0, high=1.0, low_open=True)


def check_packing_fraction(value, low_open: bool = True) -> float:
    """``value`` checked as the argument ``packing_fraction`` φ: in (0, 0.5), or [0, 0.5) with
    ``low_open`` False (the dilute limit allowed)."""
    return checks.scalar(
        "packing_fraction", value, low=0.0, high=0.5, low_open=low_open, high_open=True
    )


def hcs_a2(eps: float, a2) -> float:
    """The HCS a2 at constant ``eps`` for the argument ``a2``: "gd", "quadratic" (module
    docstring) or a number in [−0.5, 0.5] (checked)."""
    if isinstance(a2, str):
        checks.choice("a2", a2, A2_CONSTANT)
        if a2 == "gd":
            return float(a2_gd_formula(eps))
        return float(hierarchy.scaling_state(eps, order=2, linear=False).a2)
    return checks.scalar("a2", a2, low=-0.5, high=0.5)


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
        return 1.25 * self.chi * float(frequency_ratio(self.a2))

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
    eps = constant_epsilon(epsilon)
    phi = check_packing_fraction(packing_fraction, low_open=False)
    a = hcs_a2(eps, a2)
    g = gd_coefficients(eps, phi, a)
    return Transport(
        epsilon=eps,
        packing_fraction=phi,
        a2=a,
        **{k: float(g[k]) for k in _TRANSPORT_FIELDS},
    )


__all__ = [
    "A2_CONSTANT",
    "Transport",
    "a2_gd",
    "a2_gd_formula",
    "check_packing_fraction",
    "constant_epsilon",
    "dlnchi_dphi",
    "frequency_coefficients",
    "frequency_ratio",
    "gd_coefficients",
    "hcs_a2",
    "transport",
]
