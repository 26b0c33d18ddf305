"""Layer 4, simulation against theory.

:mod:`.common` (statistics across the members of an ensemble: means with standard errors,
fits, windows; the keyed collection of an analysis's runs), :mod:`.dsmc` and :mod:`.edmd` (the
validation runs of each engine and their analyses against the kinetic theory: typed results,
each drawing its figures' panels), :mod:`.sonine` (the measurements beyond a2: the scaling
state order by order, the δ′ collapse, f̃/φ, the amplitudes of ⟨Δr²⟩),
:mod:`.clustering` (the inhomogeneous cooling state in EDMD: the matched systems, the runs and
their typed results against the linear theory, the figures' panels) and
:mod:`.onsets` (the onsets of vortices and clusters and their dissolution),
:mod:`.laws` (any restitution law: DSMC against its kinetic theory at equal 𝒩, EDMD against
DSMC), :mod:`.driven` (driven gases: DSMC steady states against the kinetic theory's, and
their energy balance), :mod:`.memory` (the memory effects from the kinetic theory: the
Mpemba crossings and their region, the Kovacs hump), :mod:`.memory_dsmc` (the same in DSMC,
beside the theory), :mod:`.memory_validation` (their validation runs: constant ε, and
viscoelastic against its effective constant ε), :mod:`.mixture_validation` (granular
mixtures: DSMC's species temperatures against the theory), :mod:`.plotting` (the styles and
legends every figure shares, and the figures of the mechanics and the theory), :mod:`.scales`
(the sizes of the project's own runs, by scale).

May import every layer below: the foundation, the mechanics, the theory and the engines.
Never the report, the sweep or the CLI.
"""
