"""Layer 3, the particle simulations that test the theory.

:mod:`.dsmc` (Direct Simulation Monte Carlo of the homogeneous gas) and :mod:`.edmd`
(event-driven molecular dynamics of hard spheres in a periodic box) wrap the Rust engines of
``granulargas._core``; :mod:`.driver` is what they share: the run loop over ensemble members
with checkpoints and resume, the progress bar, the time grid, the observation records and the
``xarray.Dataset`` they become; :mod:`.structure` the collective fields EDMD observes of the
inhomogeneous cooling state (S(k), flow energies, coarse grids, clusters by freud);
:mod:`.initial` the states a run starts from (Maxwellian, Sonine-shaped, given velocities,
the final state of another run), sampled exactly; :mod:`.species` the species of a
mixture (their assignment, the per-species observables and variables), :mod:`.edmd_species`
what EDMD adds for a mixture (its checks, engine, GSD fields and units), :mod:`.snapshots`
EDMD's GSD files (frame sizes, the times that get one, a file cut back for a resume).

May import: the foundation, the mechanics and the theory (sonine for a2 and a3, dense for g2
and the unit of length, kinetics for the horizon of a run and the size of its progress bar).
Never the analysis, the report, the sweep or the CLI.
"""

from granulargas.engines import (
    driver,
    dsmc,
    edmd,
    edmd_species,
    initial,
    snapshots,
    species,
    structure,
)

__all__ = [
    "driver",
    "dsmc",
    "edmd",
    "edmd_species",
    "initial",
    "snapshots",
    "species",
    "structure",
]
