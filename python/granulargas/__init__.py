"""granulargas: granular gases of viscoelastic particles.

Built from Brilliantov & Pöschel, "Granular Gases with Impact-velocity Dependent Restitution
Coefficient", Lecture Notes in Physics 564 (2000). Modules: :mod:`~granulargas.restitution`
(ε(β) and restitution models), :mod:`~granulargas.contact` (materials and contacts in SI),
:mod:`~granulargas.sonine`, :mod:`~granulargas.moments` (the collision integral),
:mod:`~granulargas.constants`, :mod:`~granulargas.kinetics` (u(t), a2(t)),
:mod:`~granulargas.diffusion` (self-diffusion), :mod:`~granulargas.dsmc` and
:mod:`~granulargas.edmd` (the simulation engines), :mod:`~granulargas.sweep` (parameter
sweeps on Dask), :mod:`~granulargas.io` (provenance),
:mod:`~granulargas.report` (the reproduction),
:mod:`~granulargas.cli` (the ``granulargas`` command).
"""

from granulargas import contact, io, models, restitution, sweep
from granulargas.contact import Contact, Material
from granulargas.engines import dsmc, edmd
from granulargas.io import version as _version
from granulargas.models import Constant, Viscoelastic
from granulargas.theory import constants, diffusion, kinetics, moments, sonine

__version__ = _version()

__all__ = [
    "Constant",
    "Contact",
    "Material",
    "Viscoelastic",
    "__version__",
    "constants",
    "contact",
    "diffusion",
    "dsmc",
    "edmd",
    "io",
    "kinetics",
    "models",
    "moments",
    "restitution",
    "sonine",
    "sweep",
]
