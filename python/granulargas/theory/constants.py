"""Constants of the kinetic theory, each from its closed form (paper, sections 2–4).

Reduced units: m = 1, T0 = 1, time in units of the initial mean collision time τ_c(0);
δ = A κ^{2/5} T0^{1/10}, δ'(t) = δ (2u)^{1/10}.

* C1 = Γ(3/5) √π / (2^{1/5} 5^{2/5} Γ(21/10)), C2 = (3/5) C1² (eq. ``C1C2``; derived in
  :func:`granulargas.restitution.c1`).
* ω0 = 2 √(2π) 2^{1/10} Γ(21/10) C1 and ω1 = √(2π) 2^{1/5} Γ(16/5) C1²: the first- and
  second-order coefficients of μ2 = ω0 δ' − ω1 δ'² + … for a Maxwellian. For a Maxwellian
  μ2 = √(2π) (1/2) ∫_0^∞ g³ e^{−g²/2} (1 − ε(g)²) dg (the a2 = 0 part of
  :func:`granulargas.theory.moments.kernel`); with 1 − ε² = 2 C1 δ' g^{1/5} − (C1² + 2 C2) δ'²
  g^{2/5} + … and ∫ g^{3+k/5} e^{−g²/2} dg = 2^{1+k/10} Γ(2 + k/10) this is
  2 √(2π) 2^{1/10} Γ(21/10) C1 δ' + … = ω0 δ' + …; :mod:`granulargas.theory.moments` computes the
  tables and the tests check that A10 = ω0 and A20 = −ω1.
* q0 = 2^{1/5} Γ(21/10) C1 / 8 = 5^{-2/5} √π Γ(3/5)/8: τ0^{-1} = (16/5) q0 δ τ_c(0)^{-1}
  follows from u̇ = −(2/3)(8π)^{-1/2} u^{3/2} μ2 with μ2 = ω0 δ (2u)^{1/10}, i.e.
  (5/3) τ0^{-1} = (2/3)(8π)^{-1/2} 2^{1/10} ω0 δ.
* q1 = 2^{1/10} ω1/ω0: the ratio of the δ² and δ terms of u̇.
* h = 2^{1/10} (B10 − 5 A10) / (4 √(2π)) = (3/10) Γ(21/10) 2^{1/5} C1: the quasi-steady
  a2 = −h δ of the first stage, from 0 = (4/3) μ2 (1 + a2) − (4/15) μ4 to first order
  (μ2 ≈ A10 δ', μ4 ≈ B01 a2 + B10 δ', B01 = 4√(2π)). The paper prints the denominator as
  16π (``docs/errata.md``).
* b = √(π/2) (16 q0/5)^{-1} = 5π/(2^{1/10} ω0) (with q0 = (8π)^{-1/2} 2^{1/10} ω0 / 8): the
  paper's tail f̃ ~ exp[−(b/δ) c (1 + t/τ0)^{1/6}]. Our own large-c balance
  (μ2/3) A + B^{-1} Ȧ = π gives half of it, ``B_TAIL_DERIVED`` (open, ``docs/errata.md`` N2).
* u1 prefactor: for t ≫ τ0, a2 ≈ −h δ (t/τ0)^{-1/6} in the first-order equation for u1
  (see :func:`granulargas.theory.asymptotics.u_first_order`) gives
  u1 = (1+θ)^{-8/3}[(2/5)(6/5) h (1+θ)^{5/6} + 2 q1 (1+θ)^{5/6}] → ((12/25) h + 2 q1) θ^{-11/6}.
* u1 prefactor (12/25) h + 2 q1 of u1(t) = (...)(t/τ0)^{-11/6}; D(t) prefactor
  4 q0 + q1 + (171/400) h (the paper prints (21/400) h in eq. ``Diffinal``; both are here).
"""

from __future__ import annotations

import math

import sympy as sp

from granulargas.restitution import c1 as _c1

#: C1 as a sympy expression (exact).
C1_SYMBOLIC = (
    sp.gamma(sp.Rational(3, 5))
    * sp.sqrt(sp.pi)
    / (2 ** sp.Rational(1, 5) * 5 ** sp.Rational(2, 5) * sp.gamma(sp.Rational(21, 10)))
)

C1 = _c1()
C2 = 0.6 * C1**2
OMEGA0 = 2.0 * math.sqrt(2.0 * math.pi) * 2.0**0.1 * math.gamma(2.1) * C1
OMEGA1 = math.sqrt(2.0 * math.pi) * 2.0**0.2 * math.gamma(3.2) * C1**2
Q0 = 2.0**0.2 * math.gamma(2.1) * C1 / 8.0
Q1 = 2.0**0.1 * OMEGA1 / OMEGA0
H = 0.3 * math.gamma(2.1) * 2.0**0.2 * C1
B_TAIL = math.sqrt(math.pi / 2.0) / (16.0 * Q0 / 5.0)
#: Our leading-order tail coefficient (5π/2)/(2^{1/10} ω0) = b/2 (``docs/errata.md``, N2).
B_TAIL_DERIVED = 2.5 * math.pi / (2.0**0.1 * OMEGA0)
U1_PREFACTOR = 12.0 / 25.0 * H + 2.0 * Q1
D_PREFACTOR_PAPER = 4.0 * Q0 + Q1 + 21.0 / 400.0 * H
#: K_D of D/D0 ≈ (t/τ0)^{-5/6} + δ K_D (t/τ0)^{-1} from our expansion (derivation in
#: :mod:`granulargas.theory.diffusion`; the paper's 21/400 has the sign of the a2 term reversed).
D_PREFACTOR = 4.0 * Q0 + Q1 + 171.0 / 400.0 * H

#: Symbolic versions (sympy) of ω0, ω1.
OMEGA0_SYMBOLIC = (
    2 * sp.sqrt(2 * sp.pi) * 2 ** sp.Rational(1, 10) * sp.gamma(sp.Rational(21, 10)) * C1_SYMBOLIC
)
OMEGA1_SYMBOLIC = (
    sp.sqrt(2 * sp.pi) * 2 ** sp.Rational(1, 5) * sp.gamma(sp.Rational(16, 5)) * C1_SYMBOLIC**2
)
