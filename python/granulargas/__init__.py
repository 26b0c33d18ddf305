"""granulargas: granular gases of viscoelastic particles.

Built from Brilliantov & Pöschel, "Granular Gases with Impact-velocity Dependent Restitution
Coefficient", Lecture Notes in Physics 564 (2000). The package is in layers, each importing
only the ones below it (``ARCHITECTURE.md``):

* foundation: :mod:`~granulargas.checks`, :mod:`~granulargas.io` (provenance),
  :mod:`~granulargas.kinds` (the registry of a protocol's kinds);
* mechanics: :mod:`~granulargas.restitution` (ε(β)), :mod:`~granulargas.contact` (materials
  and contacts in SI), :mod:`~granulargas.models` (the restitution laws: :class:`Constant`,
  :class:`Viscoelastic`, :class:`PowerLaw`, :class:`Tabulated`, :class:`ElasticPlastic`, any
  function through :func:`~granulargas.models.from_callable`, one protocol
  :class:`~granulargas.models.RestitutionLaw`), :mod:`~granulargas.forcing` (what keeps a
  gas hot: :class:`~granulargas.forcing.WhiteNoise`, :class:`~granulargas.forcing.Langevin`,
  one protocol :class:`~granulargas.forcing.Drive`), :mod:`~granulargas.mixture` (species
  of different mass, size and material, and a restitution law per pair);
* :mod:`granulargas.theory`: constants, sonine, moments (the collision integral),
  law_integrals and law_moments (the same for any restitution law), hierarchy (the moment
  equations of order K, the scaling state), mixture (the species' temperatures of a
  mixture), mixture_sonine (their a2), kinetics (u(t), a2(t), …, 𝒩(t)), driven (a forcing's
  terms, the steady state), asymptotics (its closed-form solutions), diffusion and
  chapman_enskog (self-diffusion), dense (dense-gas formulas), stability (the linear stability
  of the cooling state: transport, hydrodynamics, quasistatic, fluctuations);
* :mod:`granulargas.engines`: dsmc and edmd (the simulation engines) and their driver;
* :mod:`granulargas.analysis`: simulation against theory;
* :mod:`granulargas.report`: the reproduction;
* :mod:`~granulargas.sweep` (parameter sweeps on Dask), :mod:`~granulargas.cli` (the
  ``granulargas`` command).

The modules users script against are also attributes of the package: ``gg.restitution``,
``gg.contact``, ``gg.models``, ``gg.forcing``, ``gg.sonine``, ``gg.moments``, ``gg.constants``,
``gg.kinetics``, ``gg.diffusion``, ``gg.dsmc``, ``gg.edmd``, ``gg.sweep``, ``gg.io``.
"""

from granulargas import contact, forcing, io, models, restitution, sweep
from granulargas.contact import Contact, Material
from granulargas.engines import dsmc, edmd
from granulargas.io import version as _version
from granulargas.models import (
    Constant,
    ElasticPlastic,
    PowerLaw,
    RestitutionLaw,
    Tabulated,
    Viscoelastic,
)
from granulargas.theory import constants, diffusion, kinetics, moments, sonine

__version__ = _version()

__all__ = [
    "Constant",
    "Contact",
    "ElasticPlastic",
    "Material",
    "PowerLaw",
    "RestitutionLaw",
    "Tabulated",
    "Viscoelastic",
    "__version__",
    "constants",
    "contact",
    "diffusion",
    "dsmc",
    "edmd",
    "forcing",
    "io",
    "kinetics",
    "models",
    "moments",
    "restitution",
    "sonine",
    "sweep",
]
