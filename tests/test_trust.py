"""Runs a user can trust: no lost work, no clobbered files, what determines a run (issue 15).

Each test here failed before its fix: periodic checkpoints of runs with short output
intervals, GSD frames after a kill and a resume, outputs overwritten or checked only after the
run, aborts and tracebacks instead of errors, and the statement of what determines a run."""

import pytest
from test_dsmc import same_data

import granulargas as gg
from granulargas import dsmc, edmd

VISCO = gg.Viscoelastic(0.1)


# -- 1. periodic checkpoints -------------------------------------------------------------------
@pytest.mark.parametrize("engine", ["dsmc", "edmd"])
def test_short_output_intervals_are_checkpointed(tmp_path, engine):
    """Every output interval here takes far less than the 0.5 s slice of an advance, so each
    advance returns at once: the checkpoint must still be written every ``checkpoint_every``
    seconds (here: after every record), and a crash (no save on the way out, like kill -9)
    loses nothing that the checkpoint held."""
    times = dsmc.log_times(3.0, 12, t_min=0.05)
    ckpt = tmp_path / "run.ckpt"
    seen = []

    def crash(sim, obs):
        seen.append(ckpt.exists())
        if len(seen) == 9:
            raise RuntimeError("crash")  # not KeyboardInterrupt: nothing is saved on the way

    if engine == "dsmc":
        run = lambda **kw: dsmc.simulate(3000, VISCO, times, seed=4, **kw)  # noqa: E731
    else:
        run = lambda **kw: edmd.simulate(800, 0.1, VISCO, times, seed=4, **kw)  # noqa: E731
    ref = run()
    with pytest.raises(RuntimeError, match="crash"):
        run(checkpoint=ckpt, checkpoint_every=0.0, observers=[crash])
    # the observers of record k run before the save after record k: from the second on, a
    # checkpoint of the previous records exists
    assert seen[0] is False and all(seen[1:])
    resumed = run(checkpoint=ckpt, resume=True)
    assert same_data(ref, resumed)
