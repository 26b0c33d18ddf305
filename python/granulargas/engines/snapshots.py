"""The GSD files of EDMD runs (:meth:`granulargas.engines.edmd.Simulation.write_snapshot`,
``edmd.simulate(snapshots=...)``): the size of a frame, the output times that get one, and
a file cut back to the frames a checkpoint has seen (so that a resumed run continues its
trajectory file without repeating frames).

Layer 3 (engines): imports the foundation (:mod:`granulargas.io`) and ``gsd``.
"""

from __future__ import annotations

import os

import numpy as np

from granulargas import io


def snapshot_bytes(n_particles: int) -> int:
    """The bytes of one GSD frame of ``n_particles`` as
    :meth:`granulargas.engines.edmd.Simulation.write_snapshot` writes it, at most (the
    particle arrays; the box and the logged time are a few hundred more, and GSD leaves out
    of a later frame the arrays equal to the first frame's: the diameters, and the images
    while no particle has crossed the box): float32 positions, velocities and int32 images
    (3 × 4 bytes each), float32 diameters (4), and the float64 positions and velocities of
    an exact restart (3 × 8 each); a mixture's frame adds its int32 type ids and float32
    masses (4 each)."""
    per_particle = 3 * 4 + 3 * 4 + 3 * 4 + 4 + 3 * 8 + 3 * 8
    return per_particle * int(n_particles)


def snapshot_indices(n_times: int, every: int) -> np.ndarray:
    """The indices of the output times that get a frame: every ``every``-th from the first,
    and the last. int64 array, increasing."""
    idx = np.arange(0, n_times, every)
    return idx if idx[-1] == n_times - 1 else np.append(idx, n_times - 1)


def keep_frames(path, k: int) -> None:
    """Cut the GSD file ``path`` to its first ``k`` frames (atomically; nothing to do for
    ``k = 0``, where the first snapshot starts a new file). Fewer than ``k`` frames: the file
    is not the one this checkpoint wrote to, and ``ValueError`` says so."""
    import gsd.hoomd

    if k == 0:
        return
    if not os.path.exists(path):
        raise ValueError(
            f"snapshots {path} is missing: the checkpoint continues a run that wrote {k} "
            "frames there; restore the file or start the run anew"
        )
    with gsd.hoomd.open(os.fspath(path), "r") as f:
        n = len(f)
        if n < k:
            raise ValueError(
                f"snapshots {path} holds {n} frames, the checkpoint continues from {k}: it "
                "is not the file this run wrote; restore it or start the run anew"
            )
        if n == k:
            return

        def write(tmp):
            with gsd.hoomd.open(os.fspath(tmp), "w") as g:
                for i in range(k):  # one frame at a time: a long file need not fit in memory
                    g.append(f[i])

        io.write_atomic(path, write)


__all__ = ["keep_frames", "snapshot_bytes", "snapshot_indices"]
