"""The hydrodynamic modes of the homogeneous cooling state (HCS): the Enskog–Navier–Stokes
equations linearised about it, with the transport coefficients of :mod:`.transport`, and the
critical box sizes of the shear (vortex) and heat (clustering) modes at constant ε.

The equations are linearised in ρ = δn/n, θ = δT/T and w = δU/(T/m)^{1/2} (T = T_HCS(t)),
Fourier e^{ik·r}, time s with ds = ν0(t) dt and q = k (T/m)^{1/2}/ν0 = (5√π/(96 φ)) kσ (time
independent): the transverse w_⊥ obeys ∂_s w_⊥ = (ζ*/2 − η* q²) w_⊥, and (ρ, θ, W), w_∥ = iW,
the real matrix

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

The same equations with coefficients that follow a cooling gas whose ε depends on the impact
speed are in :mod:`.quasistatic`.

Layer 2 (theory): imports only the foundation (checks) and the theory module transport.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granulargas import checks
from granulargas.theory import transport as tr

#: Mode names, in the order the results list them.
MODES = ("shear", "heat")
#: q = K_FACTOR kσ/φ: the wave number in units of ν0/(T/m)^{1/2}.
K_FACTOR = 5.0 * math.sqrt(math.pi) / 96.0


@dataclass(frozen=True)
class LinearCoefficients:
    """The coefficients of the linear equations (module docstring; per ν0, wave numbers q),
    dimensionless floats or float64 arrays of one shape (the states of a cooling gas):
    ``phi`` φ, ``zeta`` ζ*, ``chi_t`` χ_T, ``c_zeta`` C_ζ, ``pressure`` p*, ``p_t`` p_T,
    ``c_p`` C_p, ``zeta_u`` ζ_U, ``eta`` η*, ``nu_l`` 4η*/3 + γ*, ``kappa`` κ*, ``mu`` μ*,
    and ``rate`` ν0/(ωR), which turns a rate per ν0 into one per collision per particle."""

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
    rate: object

    @classmethod
    def from_gd(cls, g: dict, phi: float, chi_t=0.5, p_t=None) -> LinearCoefficients:
        """From GD's coefficients ``g`` (:func:`granulargas.theory.transport.gd_coefficients`)
        at packing fraction ``phi``; ``chi_t`` χ_T and ``p_t`` p_T (default p*) are those of
        constant ε unless given."""
        return cls(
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

    def q(self, k):
        """The reduced wave number q of ``k`` [1/σ]."""
        return K_FACTOR / self.phi * k

    def k(self, q):
        """The wave number k [1/σ] of the reduced ``q``."""
        return q * self.phi / K_FACTOR

    def q_shear(self):
        """The critical reduced wave number of the shear mode, (ζ*/(2η*))^{1/2}."""
        return np.sqrt(self.zeta / (2.0 * self.eta))

    def q_heat(self):
        """The critical reduced wave number of the heat mode (module docstring); 0 where the
        mode is stable at every k."""
        num = self.zeta * (self.p_t * self.c_zeta - self.c_p * self.chi_t)
        den = self.c_p * self.kappa - self.p_t * self.mu
        return np.sqrt(np.maximum(2.0 / 5.0 * num / den, 0.0))  # < 0: stable at every k


def linear_coefficients(restitution, packing_fraction, a2="gd") -> LinearCoefficients:
    """The :class:`LinearCoefficients` of a gas with constant ``restitution`` ε in (0, 1]
    (float or a law with a constant ε) at ``packing_fraction`` φ in (0, 0.5) and HCS ``a2``
    ("gd", "quadratic" or a number; :mod:`.transport`)."""
    eps = tr.constant_epsilon(restitution)
    phi = tr.check_packing_fraction(packing_fraction)
    return LinearCoefficients.from_gd(tr.gd_coefficients(eps, phi, tr.hcs_a2(eps, a2)), phi)


def _longitudinal_polynomial(co: LinearCoefficients, q):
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


def _modes(co: LinearCoefficients, k: np.ndarray) -> Modes:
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
    co = linear_coefficients(restitution, packing_fraction, a2)
    kk = checks.array("k", k)
    return _modes(co, kk)


def linear_matrix(restitution, packing_fraction, k_vector, a2="gd") -> np.ndarray:
    """The full linear matrix per collision per particle for wave vector(s) ``k_vector``
    [1/σ, shape (..., 3)] acting on (δn/n, δT/T, w_x, w_y, w_z) (w = δU/(T/m)^{1/2}, Fourier
    amplitudes of e^{ik·r}): complex128, shape (..., 5, 5). Its eigenvalues are the two shear
    modes and the three longitudinal ones of :func:`modes` (an independent construction: the
    vector equations, any direction of k)."""
    co = linear_coefficients(restitution, packing_fraction, a2)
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


def box_lengths(k):
    """The box sides L = 2π/k [σ] of wave numbers ``k`` [1/σ] (float64 array of k's shape;
    inf where k = 0: no box is unstable)."""
    with np.errstate(divide="ignore"):
        return np.where(k > 0, 2.0 * np.pi / np.where(k > 0, k, 1.0), np.inf)


def particle_numbers(length, phi):
    """N = 6φL³/π, the particles in a cubic box of side ``length`` [σ] at packing fraction
    ``phi`` (float64 array of length's shape)."""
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
    co = linear_coefficients(epsilon, packing_fraction, a2)
    k_s = float(co.k(co.q_shear()))
    k_h = float(co.k(co.q_heat()))
    ls, lh = float(box_lengths(k_s)), float(box_lengths(k_h))
    return Critical(
        epsilon=tr.constant_epsilon(epsilon),
        packing_fraction=co.phi,
        k_shear=k_s,
        k_heat=k_h,
        L_shear=ls,
        L_heat=lh,
        N_shear=float(particle_numbers(ls, co.phi)),
        N_heat=float(particle_numbers(lh, co.phi)),
    )


__all__ = [
    "K_FACTOR",
    "MODES",
    "Critical",
    "LinearCoefficients",
    "Modes",
    "box_lengths",
    "critical",
    "linear_coefficients",
    "linear_matrix",
    "modes",
    "particle_numbers",
]
