"""Layer 2, the kinetic theory of the homogeneous cooling state (paper, sections 3 and 4).

Modules, in the order they build on each other: :mod:`.constants` (the closed forms of the
paper's constants) and :mod:`.sonine` (Sonine polynomials, the moments of the Sonine
expansion), :mod:`.moments` (the moments μ_p of the collision integral for any restitution
model, the coefficient tables, the collision frequency, and the Sonine expansion to order K),
:mod:`.law_integrals` (the integrals over the normal relative speed for any restitution
law, split at its breakpoints, and their table along ln u), :mod:`.hierarchy` (the moment
equations of order K, the scaling state of constant ε in each approximation),
:mod:`.law_moments` (μ_p of any law and order along u), :mod:`.mixture` (the species'
temperatures of a granular mixture in the Maxwellian approximation, any restitution law per
pair), :mod:`.mixture_sonine` (the same with the first Sonine correction a2 of each species),
:mod:`.kinetics` (u(t), a2(t), a3(t), … and 𝒩(t) of any law: the paper's model, the
Sonine models of any order, the Maxwellian estimate, free or driven), :mod:`.driven` (a
forcing's terms in the moment equations, the steady state of a driven gas),
:mod:`.asymptotics` (the closed-form solutions: the orders in δ of u(t) and a2(t), the tail's
rate, Haff's law), :mod:`.diffusion`
(self-diffusion: τ_v, D(t), ⟨Δr²⟩), :mod:`.chapman_enskog` (self-diffusion from the
tagged-particle Chapman–Enskog equation in several Sonine terms), :mod:`.dense` (the dense-gas
formulas: g2, Z, the Enskog viscosity, the shear mode), then the linear stability of the
homogeneous cooling state: :mod:`.transport` (the Enskog transport coefficients of Garzó &
Dufty) → :mod:`.hydrodynamics` (the linearised hydrodynamic equations, their modes, the
critical box sizes of the shear and heat modes at constant ε) → :mod:`.quasistatic` (the same
along a cooling gas of any restitution law: the return to stability of a viscoelastic gas) →
:mod:`.fluctuations` (the shear-mode energy grown from thermal noise), with :mod:`.stability`
the one place of their public API.

May import: the foundation (:mod:`granulargas.checks`, :mod:`granulargas.io`,
``granulargas._core``) and the mechanics (:mod:`granulargas.restitution`,
:mod:`granulargas.contact`, :mod:`granulargas.models`, :mod:`granulargas.mixture`). Never the
engines or anything above.
"""

from granulargas.theory import (
    asymptotics,
    chapman_enskog,
    constants,
    dense,
    diffusion,
    driven,
    fluctuations,
    hierarchy,
    hydrodynamics,
    kinetics,
    law_integrals,
    law_moments,
    mixture,
    moments,
    quasistatic,
    sonine,
    stability,
    transport,
)

__all__ = [
    "asymptotics",
    "chapman_enskog",
    "constants",
    "dense",
    "diffusion",
    "driven",
    "fluctuations",
    "hierarchy",
    "hydrodynamics",
    "kinetics",
    "law_integrals",
    "law_moments",
    "mixture",
    "moments",
    "quasistatic",
    "sonine",
    "stability",
    "transport",
]
