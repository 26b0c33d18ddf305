"""The report's driven part at the small scale: it runs, has its three figures and tables, and
its Mpemba crossing is the analysis function's."""

import numpy as np

from granulargas import models
from granulargas.analysis import memory_dsmc
from granulargas.report import driven
from granulargas.report.context import Context


def test_driven_part_small(tmp_path):
    ctx = Context(tmp_path, scale="small")
    text = "\n".join(driven.section(ctx))
    for stem in ("driven_approach", "driven_mpemba", "driven_kovacs"):
        assert f"![{stem}](figures/{stem}.png)" in text
        assert (tmp_path / "figures" / f"{stem}.png").exists()
    assert text.count("|---|") >= 3
    law = models.Constant(0.3)
    d = driven.drives(0.3)
    ds = next(r for r in ctx.runs if r.name == "driven_mpemba")
    import xarray as xr

    with xr.open_dataset(tmp_path / "cache" / f"driven_mpemba-{ds.key}.nc") as f:
        mp = memory_dsmc.mpemba_crossing(f.load(), law, d["steady"])
    assert f"{mp.t_dsmc:.3f} ± {mp.t_dsmc_stderr:.3f}" in text
    assert np.isclose(mp.t_theory(2), 0.7989, atol=1e-3)


def test_first_crossing():
    t = np.array([0.0, 1.0, 2.0])
    assert memory_dsmc.first_crossing(t, [1.0, 0.5, -0.5]) == 1.5
    assert np.isnan(memory_dsmc.first_crossing(t, [1.0, 0.5, 0.1]))
