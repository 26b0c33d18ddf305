"""Dense-gas formulas of hard spheres at packing fraction φ = N π σ³/(6 L³): what the engines
need for their units and what the EDMD analyses compare with.

Carnahan–Starling (:func:`g2_carnahan_starling`, the pair correlation at contact, eq. ``g2``;
:func:`carnahan_starling_z`, the compressibility factor; :func:`s0_carnahan_starling`, the
structure factor at k → 0), the virial series (:data:`VIRIAL_REDUCED`,
:func:`virial_series_z`), Enskog's shear viscosity (:func:`enskog_viscosity`) and the linear
hydrodynamics of the transverse flow in the homogeneous cooling state (:func:`shear_mode`).

Layer 2 (theory): imports only the foundation (:mod:`granulargas.checks`).
"""

import math

from granulargas import checks


def g2_carnahan_starling(packing_fraction):
    """Contact value of the pair correlation, g2(σ) = (2 − φ)/(2 (1 − φ)³) (eq. ``g2``);
    φ in [0, 0.5)."""
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    return (2.0 - phi) / (2.0 * (1.0 - phi) ** 3)


def carnahan_starling_z(packing_fraction):
    """Carnahan–Starling compressibility factor Z = (1 + φ + φ² − φ³)/(1 − φ)³, φ in [0, 0.5)."""
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    return (1.0 + phi + phi**2 - phi**3) / (1.0 - phi) ** 3


def s0_carnahan_starling(packing_fraction) -> float:
    """S(k → 0) of the hard-sphere fluid from the Carnahan–Starling equation of state:
    1/∂(φZ)/∂φ = (1 − φ)⁴/(1 + 4φ + 4φ² − 4φ³ + φ⁴)."""
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    return (1.0 - phi) ** 4 / (1.0 + 4.0 * phi + 4.0 * phi**2 - 4.0 * phi**3 + phi**4)


#: B4/b³ of hard spheres from its closed form (Boltzmann; van Laar):
#: (2707π + 438√2 − 4131 arccos(1/3)) / (4480π) = 0.2869495…
B4_REDUCED = (2707.0 * math.pi + 438.0 * math.sqrt(2.0) - 4131.0 * math.acos(1.0 / 3.0)) / (
    4480.0 * math.pi
)


#: Reduced virial coefficients B_n/b^{n−1} of hard spheres, b = B2 = 2πσ³/3, for n = 2 … 10:
#: 1 and 5/8 (exact), B4 (exact, :data:`B4_REDUCED`), B5 … B10 (Monte Carlo, Clisby &
#: McCoy, J. Stat. Phys. 122, 15 (2006): no closed form exists beyond B4, so these are the
#: published values, with errors of one to a few units in their last digit).
VIRIAL_REDUCED = (1.0, 5.0 / 8.0, B4_REDUCED, 0.1102520, 0.03888198, 0.01302354, 0.0041832,
                  0.0013094, 0.0004035)  # fmt: skip


def virial_series_z(packing_fraction) -> tuple[float, float]:
    """Z of hard spheres from the virial series through B10: 1 + Σ (B_n/b^{n−1}) (4φ)^{n−1}
    (b n = 4φ), and a bound on the terms left out: the tail of Carnahan–Starling's series,
    Σ_{n>=11} (n² + n − 2) φ^{n−1}, whose coefficients exceed the known ones from B6 to B10
    (assumed beyond)."""
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    z = 1.0 + sum(b * (4.0 * phi) ** (k + 1) for k, b in enumerate(VIRIAL_REDUCED))
    cs_head = 1.0 + sum((n * n + n - 2) * phi ** (n - 1) for n in range(2, 11))
    return z, carnahan_starling_z(phi) - cs_head


def enskog_viscosity(packing_fraction) -> float:
    """Enskog's shear viscosity of elastic hard spheres in units of the dilute (first Sonine)
    η0 = (5/16) σ^{-2} (m T/π)^{1/2}: (1/χ)[(1 + (2/5) y χ)² + (48/(25π)) (y χ)²] with
    y = (2π/3) n σ³ = 4φ and χ = g2(σ) (Carnahan–Starling); Chapman & Cowling, ch. 16."""
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, high_open=True)
    chi = g2_carnahan_starling(phi)
    yc = 4.0 * phi * chi
    return ((1.0 + 0.4 * yc) ** 2 + 48.0 / (25.0 * math.pi) * yc**2) / chi


def shear_mode(cooling_per_collision, packing_fraction, box_length) -> dict:
    """Linear hydrodynamics of the transverse flow at k = 2π/L in the homogeneous cooling state.

    The flow scaled by the thermal velocity, w = u_⊥/√T, obeys ẇ = (ζ/2 − ν k²) w, with the
    cooling rate ζ = c ω (c = −d ln T/d𝒩, ω = 4√π g2 n σ² √(T/m) the collision frequency) and
    ν = η/(m n) (Enskog's η, :func:`enskog_viscosity`; its inelastic corrections are neglected).
    Per collision both rates are independent of T. Returns k_c = (ζ/2ν)^{1/2} and L_c = 2π/k_c
    (σ), the growth rate of ``transverse_momentum`` (∝ |w|²) per collision, 2(ζ/2 − νk²)/ω
    (negative: decay), and, for a stable box (L < L_c), the stationary enhancement of
    ``transverse_momentum`` over equipartition, νk²/(νk² − ζ/2) = 1/(1 − k_c²/k²), which
    assumes the equilibrium noise strength (fluctuation–dissipation)."""
    c = checks.scalar("cooling_per_collision", cooling_per_collision, low=0.0)
    phi = checks.scalar("packing_fraction", packing_fraction, low=0.0, high=0.5, low_open=True,
                         high_open=True)  # fmt: skip
    box = checks.scalar("box_length", box_length, low=0.0, low_open=True)
    n = 6.0 * phi / math.pi
    # natural units σ = m = T = 1 (the ratios below do not depend on T)
    omega = 4.0 * math.sqrt(math.pi) * g2_carnahan_starling(phi) * n
    nu = enskog_viscosity(phi) * 5.0 / (16.0 * math.sqrt(math.pi)) / n
    zeta = c * omega
    k = 2.0 * math.pi / box
    k_c = math.sqrt(zeta / (2.0 * nu))
    rate = 2.0 * (zeta / 2.0 - nu * k * k) / omega
    return {
        "k": k,
        "k_c": k_c,
        "L_c": 2.0 * math.pi / k_c if k_c > 0 else math.inf,
        "box_length": box,
        "stable": bool(k > k_c),
        "growth_per_collision": rate,
        "enhancement": 1.0 / (1.0 - (k_c / k) ** 2) if k > k_c else math.inf,
    }
