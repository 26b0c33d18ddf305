"""The tutorials of notebooks/ run: each is executed top to bottom by nbclient in a kernel of
this interpreter (the .venv's, whatever kernels the user has installed elsewhere), in a scratch
folder, and a check cell appended to it reads back what it computed: the physics it shows must
hold, not only the cells run. The notebooks are kept without outputs (checked here too)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NAMES = ["01-material-to-cooling", "02-theory-vs-dsmc", "03-edmd-clustering"]
# each runs in well under a minute on two cores; the limit is for one cell
CELL_TIMEOUT = 300
KERNEL = "granulargas-tests"


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernelspec of this interpreter, found first through JUPYTER_PATH."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    (spec / "kernel.json").write_text(
        json.dumps({"argv": argv, "display_name": KERNEL, "language": "python"})
    )
    return root


def _execute(name: str, checks: dict[str, str], cwd: Path, kernel_dir: Path, monkeypatch):
    """Run notebook ``name`` and then one cell that prints ``checks`` (name → expression in
    the notebook's namespace) as JSON; returns the executed notebook and those values."""
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    body = ", ".join(f"{k!r}: {v}" for k, v in checks.items())
    nb.cells.append(nbformat.v4.new_code_cell(f"import json\nprint(json.dumps({{{body}}}))"))
    client = nbclient.NotebookClient(
        nb, timeout=CELL_TIMEOUT, kernel_name=KERNEL, resources={"metadata": {"path": str(cwd)}}
    )
    client.execute()
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            assert out.output_type != "error", (name, out.get("ename"), out.get("evalue"))
    printed = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream")
    return nb, json.loads(printed.strip().splitlines()[-1])


@pytest.mark.parametrize("name", NAMES)
def test_notebooks_are_kept_without_outputs(name):
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, name
    assert nb.metadata["kernelspec"]["name"] == "python3"


@pytest.mark.slow
def test_material_to_cooling(tmp_path, kernel_dir, monkeypatch):
    nb, got = _execute(
        "01-material-to-cooling",
        {"delta": "delta", "slope_visco": "slope_visco", "slope_haff": "slope_haff",
         "a2_min": "a2_min", "pade_error": "float(np.abs(eps['pade'] - eps['exact']).max())",
         "series_error": "float(np.abs(eps['series'] - eps['exact']).max())"},
        tmp_path, kernel_dir, monkeypatch,
    )  # fmt: skip
    assert 0.05 < got["delta"] < 0.15
    # u ∝ t^{-5/3} for viscoelastic spheres, Haff's t^{-2} for a constant ε
    assert got["slope_visco"] == pytest.approx(-5.0 / 3.0, abs=0.02)
    assert got["slope_haff"] == pytest.approx(-2.0, abs=1e-3)
    assert -0.05 < got["a2_min"] < -0.005
    assert got["pade_error"] < 1e-6 and got["series_error"] > 100 * got["pade_error"]
    images = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 2


@pytest.mark.slow
def test_theory_vs_dsmc(tmp_path, kernel_dir, monkeypatch):
    _, got = _execute(
        "02-theory-vs-dsmc",
        {"within3": "within[3]", "mean_z": "mean_z", "mean_z2": "mean_z2",
         "within_a3": "within_a3", "a2_late": "float(ds.a2[-1])",
         "u_deviation": "u_deviation"},
        tmp_path, kernel_dir, monkeypatch,
    )  # fmt: skip
    # order 3 describes DSMC's a2 within its standard errors; order 2 is biased
    assert got["within3"] >= 0.85
    assert abs(got["mean_z"]["3"]) < 0.5 < -got["mean_z"]["2"]
    assert got["mean_z2"]["3"] < got["mean_z2"]["2"]
    assert got["within_a3"] >= 0.8
    assert -0.03 < got["a2_late"] < -0.005  # a2 of viscoelastic spheres: negative here
    assert got["u_deviation"] < 0.01


@pytest.mark.slow
def test_edmd_clustering(tmp_path, kernel_dir, monkeypatch):
    _, got = _execute(
        "03-edmd-clustering",
        {"growth": "growth", "recomputed": "recomputed", "engine": "engine",
         "unstable": "bool(box > crit.L_heat)", "frames": "len(slices)"},
        tmp_path, kernel_dir, monkeypatch,
    )  # fmt: skip
    assert got["unstable"]
    assert got["growth"] > 10.0  # S(2π/L) grew: clusters
    assert got["recomputed"] == pytest.approx(got["engine"], rel=1e-9)
    assert got["frames"] >= 3
