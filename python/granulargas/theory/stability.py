"""Linear stability of the homogeneous cooling state (HCS) of inelastic hard spheres with the
Enskog transport coefficients: when a periodic cubic box of side L becomes unstable to the
shear (vortex) and heat (clustering) modes, and, for viscoelastic spheres, when it becomes
stable again as the gas cools and ε → 1.

One place for the whole public API (``from granulargas.theory import stability``), built in
four modules, each with its equations in its docstring:

* :mod:`.transport`: the Enskog transport coefficients of Garzó & Dufty, PRE 59, 5895 (1999),
  in the first Sonine approximation (:func:`transport`, :class:`Transport`, GD's HCS a2
  :func:`a2_gd`);
* :mod:`.hydrodynamics`: the Enskog–Navier–Stokes equations linearised about the HCS, their
  modes (:func:`modes`, :func:`linear_matrix`) and the closed-form critical wave numbers and
  box sizes at constant ε (:func:`critical`, :class:`Critical`);
* :mod:`.quasistatic`: the same quasi-statically along a kinetic solution of any restitution
  law, whose ε grows towards 1 as it cools (:func:`critical_along`, :func:`restabilisation`,
  :func:`unstable_sizes`);
* :mod:`.fluctuations`: the shear-mode energy grown from thermal noise (:func:`shear_energy`,
  :func:`onset`).

Wave numbers are in 1/σ, lengths in σ, rates per collision per particle. The tables of
``docs/stability.md`` are written by :mod:`granulargas.report.stability`.

Layer 2 (theory): imports only the theory modules transport, hydrodynamics, quasistatic and
fluctuations.
"""

from granulargas.theory.fluctuations import onset, shear_energy
from granulargas.theory.hydrodynamics import (
    MODES,
    Critical,
    Modes,
    critical,
    linear_matrix,
    modes,
)
from granulargas.theory.quasistatic import (
    A2_ALONG,
    CriticalAlong,
    Restabilisation,
    critical_along,
    restabilisation,
    unstable_sizes,
)
from granulargas.theory.transport import A2_CONSTANT, Transport, a2_gd, transport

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
    "linear_matrix",
    "modes",
    "onset",
    "restabilisation",
    "shear_energy",
    "transport",
    "unstable_sizes",
]
