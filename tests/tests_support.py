"""Helpers shared by the tests."""

import os

from granulargas.analysis.common import z_limit  # noqa: F401  (the tests' tolerance)

#: The validation tier runs at full size when GG_FULL=1.
FULL = os.environ.get("GG_FULL") == "1"


def kill_and_resume(args, tmp_path, settle=0.2, env=None, cwd=None):
    """Run ``granulargas ARGS --out ref.nc`` uninterrupted; run it again with a checkpoint
    every slice, SIGKILL it (no chance to clean up) once its checkpoint exists, and finish it
    with ``--resume``. Returns the two datasets (reference, resumed); skips the test when the
    run finished before it could be killed. ``env``, ``cwd``: of the processes (for example
    a PYTHONPATH that makes them import an installed wheel)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import pytest
    import xarray as xr

    out, ref = tmp_path / "run.nc", tmp_path / "ref.nc"
    cmd = [sys.executable, "-m", "granulargas", *args]
    subprocess.run([*cmd, "--out", str(ref)], check=True, capture_output=True, env=env, cwd=cwd)
    proc = subprocess.Popen(
        [*cmd, "--out", str(out), "--checkpoint-every", "0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        cwd=cwd,
    )
    ckpt = tmp_path / "run.nc.ckpt"
    deadline = time.time() + 60
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(settle)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed (machine too fast)")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    if out.exists():
        pytest.skip("the run finished just before the kill (machine too fast)")
    assert ckpt.exists()
    # no half-written temporary file is taken for a checkpoint
    done = subprocess.run(
        [*cmd, "--out", str(out), "--resume"], capture_output=True, text=True, env=env, cwd=cwd
    )
    assert done.returncode == 0, done.stderr
    assert not ckpt.exists()
    return xr.load_dataset(ref), xr.load_dataset(out)


def assert_damaged_checkpoints_refused(good, load, other_kind: bytes, tmp_path):
    """Truncated, corrupted, foreign (a pickle) and other-engine copies of the checkpoint
    ``good`` are each refused by ``load`` with ValueError naming the defect."""
    import pytest

    data = good.read_bytes()
    cases = {
        "truncated": data[: len(data) // 2],
        "corrupted": data[:100] + bytes([data[100] ^ 1]) + data[101:],
        "magic": b"\x80\x04\x95pickle" + data[16:],
        "another engine": data[:8] + other_kind + data[16:],
    }
    for what, blob in cases.items():
        p = tmp_path / f"{what}.ckpt"
        p.write_bytes(blob)
        with pytest.raises(ValueError, match=what):
            load(p)
