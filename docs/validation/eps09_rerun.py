"""The constant-ε = 0.9 scaling state rerun (docs/validation.md, section 2.2).

The full-size table's a2 at ε = 0.9 (−0.01601 ± 0.00006, `granulargas validate dsmc --scale
full`, seed 2) was not reproduced by an independent audit. This script reruns that case exactly
as :func:`granulargas.analysis.dsmc.haff` does (N = 5·10⁵, 8 runs, to 𝒩 = 80 on 40 log-spaced
times, a2 … a4 per run averaged over the snapshots with 𝒩 ≥ 20, then mean and standard error
over the runs), with the table's seed and four new ones, and two diagnostics of seed 2 (80
observation times instead of 40, and N = 2·10⁵ to 𝒩 = 700 with the window 𝒩 = 30–700). It
writes 𝒩, a2, a3 and a4 of every run at every observation time to ``eps09_rerun.json`` beside
it; ``tests/test_docs.py`` checks the numbers of docs/validation.md and docs/errata.md against
that file (with :func:`plateau`) and the package's theory.

    python docs/validation/eps09_rerun.py      # 5–8 minutes on one core

Single-threaded (the result does not depend on the number of threads).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from granulargas import io, models
from granulargas.analysis.common import haff_time
from granulargas.engines import dsmc

EPSILON = 0.9
#: (label, seed, particles, runs, collisions per particle, observation times, window 𝒩).
CASES = (
    ("table", 2, 500_000, 8, 80.0, 40, (20.0, np.inf)),
    ("new seed 1002", 1002, 500_000, 8, 80.0, 40, (20.0, np.inf)),
    ("new seed 2002", 2002, 500_000, 8, 80.0, 40, (20.0, np.inf)),
    ("new seed 3002", 3002, 500_000, 8, 80.0, 40, (20.0, np.inf)),
    ("new seed 4002", 4002, 500_000, 8, 80.0, 40, (20.0, np.inf)),
    ("seed 2, 80 times", 2, 500_000, 8, 80.0, 80, (20.0, np.inf)),
    ("seed 2, N = 2e5 to 700", 2, 200_000, 8, 700.0, 60, (30.0, 700.0)),
)


def plateau(case: dict, name: str, window=None) -> np.ndarray:
    """Per run the mean of ``name`` (a2, a3, a4) over the snapshots with 𝒩 in ``window`` (the
    case's own by default), as :func:`granulargas.analysis.dsmc.haff` averages them."""
    lo, hi = case["window"] if window is None else window
    hi = np.inf if hi is None else hi
    n = np.asarray(case["collisions_per_particle"])
    x = np.asarray(case[name])
    return np.array([x[m][(n[m] >= lo) & (n[m] <= hi)].mean() for m in range(x.shape[0])])


def run_case(seed, n, runs, collisions, points) -> dict:
    """One ensemble as :func:`granulargas.analysis.dsmc.haff` runs it: the observation times,
    and per run 𝒩, a2, a3 and a4 at every one of them."""
    t_max = haff_time(EPSILON, collisions)
    times = dsmc.log_times(t_max, points, t_min=min(0.05, t_max / 10))
    start = time.perf_counter()
    ds = dsmc.simulate(
        n, models.Constant(EPSILON), times, seed=seed, ensemble=runs, threads=1, progress=False
    )
    wall = time.perf_counter() - start
    out = {"t": [float(x) for x in times]}
    for key, var in (("collisions_per_particle", "collisions_per_particle_member"),
                     ("a2", "a2_member"), ("a3", "a3_member"), ("a4", "a4_member")):  # fmt: skip
        out[key] = ds[var].values.tolist()
    out["wall_seconds"] = wall
    out["member_seeds"] = json.loads(ds.attrs["member_seeds"])
    return out


def main() -> None:
    rows = []
    for label, seed, n, runs, collisions, points, window in CASES:
        row = {
            "label": label,
            "seed": seed,
            "n_particles": n,
            "runs": runs,
            "collisions": collisions,
            "times": points,
            "window": [window[0], None if np.isinf(window[1]) else window[1]],
            **run_case(seed, n, runs, collisions, points),
        }
        rows.append(row)
        a2 = plateau(row, "a2")
        print(f"{label}: a2 = {a2.mean():.6f} ± {a2.std(ddof=1) / np.sqrt(a2.size):.6f}")
    out = Path(__file__).with_name("eps09_rerun.json")
    data = {"epsilon": EPSILON, "cases": rows, **io.provenance()}
    out.write_text(json.dumps(data, default=str) + "\n")


if __name__ == "__main__":
    main()
