"""The granulargas command: every subcommand answers --help, tables agree with the API."""

import json
import re
import subprocess
import sys

import pytest

from granulargas import cli
from granulargas import restitution as R


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "granulargas", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize("args", [[], ["restitution"], ["bench"], ["reproduce"], ["kinetics"]])
@pytest.mark.slow
def test_help_everywhere(args):
    out = run(*args, "--help")
    assert out.returncode == 0 and "usage:" in out.stdout


def test_restitution_beta_json(capsys):
    assert cli.main(["restitution", "--beta", "0.01,0.5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    rows = data["rows"]
    assert [r["beta"] for r in rows] == [0.01, 0.5]
    for r in rows:
        assert r["exact_force"] == R.epsilon(r["beta"], "exact", "force")
        assert r["exact_overlap"] == R.epsilon(r["beta"], "exact", "overlap")
        assert r["pade"] == R.epsilon(r["beta"], "pade")
        assert r["series"] == R.epsilon(r["beta"], "series")
    assert "git_revision" in data


def test_restitution_material_table_and_plot(tmp_path, capsys):
    fig = tmp_path / "eps.png"
    argv = [
        "restitution",
        "--young",
        "1e7",
        "--poisson",
        "0.3",
        "--eta1",
        "1e3",
        "--eta2",
        "1e3",
        "--density",
        "1e3",
        "--radius",
        "0.01",
        "--v",
        "0.1,1,10",
        "--plot",
        str(fig),
    ]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "exact_force" in text and "kappa" in text and len(text.splitlines()) >= 9
    assert fig.stat().st_size > 1000


@pytest.mark.slow
def test_restitution_bad_input_is_a_clear_error():
    out = run("restitution", "--beta", "-1")
    assert out.returncode == 2 and "beta" in out.stderr and "Traceback" not in out.stderr
    out = run("restitution", "--young", "1e7")
    assert out.returncode == 2 and "--poisson" in out.stderr


@pytest.mark.slow
def test_bench_json():
    out = run("bench", "restitution", "--json", "--n", "100000")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["evaluations_per_second"] > 0 and data["integrator_evaluations_per_second"] > 0


@pytest.mark.slow
def test_reproduce_writes_report(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANULARGAS_PAPER", str(tmp_path / "no-paper"))  # the printed values
    out = run("reproduce", "--out", str(tmp_path), "--only", "restitution,kinetics")
    assert out.returncode == 0, out.stderr
    for name in (
        "figures/restitution.png",
        "figures/restitution.pdf",
        "figures/scaling.png",
        "figures/fig_a2.png",
        "figures/fig_u.pdf",
        "figures/fig_a2_large_delta.png",
        "figures/fig_a2_stages.png",
        "data/fig_u.nc",
        "restitution_table.csv",
        "restitution.json",
        "report.md",
        "report.html",
    ):
        assert (tmp_path / name).stat().st_size > 100, name
    report = (tmp_path / "report.md").read_text()
    from granulargas.report import paper

    printed = paper.printed_values()["C3"]
    assert "| β³ (C3) |" in report and f"| {printed} |" in report and "not available" not in report
    assert "| B12 | -567/12500 | 567/12500 | **no** |" in report
    assert "## Errata" in report and "## The paper's figures with DSMC" not in report
    data = json.loads((tmp_path / "restitution.json").read_text())
    row = data["table"][4]
    assert row["exact_force"] == R.epsilon(row["beta"], "exact", "force")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["restitution", "--beta", ","], "at least one number"),
        (["restitution", "--beta", "abc"], "comma-separated"),
        (["restitution", "--beta", "1e6"], "beta"),
        (["restitution", "--poisson", "0.3"], "--young"),
        (["restitution", "--beta", "0.1", "--plot", "/nonexistent/dir/x.png"], "error"),
        (["bench", "restitution", "--n", "1e30"], "integer"),
        (["reproduce", "--out", "/proc/granulargas"], "error"),
        (["reproduce", "--only", "md"], "only"),
    ],
)
@pytest.mark.slow
def test_cli_errors_are_messages_not_tracebacks(args, message):
    out = run(*args)
    assert out.returncode == 2, out
    assert message in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
def test_kinetics_cli(tmp_path):
    out = run("kinetics", "--delta", "0.16", "--t-max", "1e4", "--n", "300", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    from granulargas import kinetics

    ref = kinetics.solve(0.16, data["t"])
    assert data["u"] == pytest.approx(list(ref.u), rel=1e-12)
    assert data["extrema"][0][2] == "max" and data["attrs"]["delta"] == 0.16
    fig = tmp_path / "k.png"
    assert run("kinetics", "--epsilon", "0.8", "--t-max", "1e3", "--plot", str(fig)).returncode == 0
    assert fig.stat().st_size > 1000
    bad = run("kinetics", "--delta", "0.1", "--epsilon", "0.8")
    assert bad.returncode == 2 and "not both" in bad.stderr


@pytest.mark.slow
def test_kinetics_cli_of_higher_order():
    out = run("kinetics", "--delta", "0.1", "--model", "full", "--order", "3", "--t-max", "100",
              "--n", "20", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    from granulargas import kinetics

    ref = kinetics.solve(0.1, data["t"], "full", order=3)
    assert data["a3"] == pytest.approx(list(ref.a3), rel=1e-12, abs=1e-15)
    assert data["attrs"]["order"] == 3
    bad = run("kinetics", "--delta", "0.1", "--order", "3")
    assert bad.returncode == 2 and "--model full" in bad.stderr
    bad = run("kinetics", "--epsilon", "0.8", "--order", "7")
    assert bad.returncode == 2 and "order" in bad.stderr and "[2, 5]" in bad.stderr


@pytest.mark.slow
def test_reproduce_prints_progress_lines_into_a_log(tmp_path):
    """stderr a pipe (a log, CI): plain progress lines with the elapsed time, no bar."""
    out = run("reproduce", "--out", str(tmp_path), "--only", "restitution")
    assert out.returncode == 0, out.stderr
    assert re.search(r"^\[\s*[0-9.]+ s\] restitution$", out.stderr, re.M), out.stderr
    assert re.search(r"^\[\s*[0-9.]+ s\] wrote .*report\.html$", out.stderr, re.M)
    assert "\r" not in out.stderr
    quiet = run("reproduce", "--out", str(tmp_path), "--only", "restitution", "--no-progress")
    assert quiet.returncode == 0 and "restitution" not in quiet.stderr


def test_kinetics_plot_says_where_and_has_a_legend(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    legends = []
    save = matplotlib.figure.Figure.savefig

    def savefig(fig, *args, **kwargs):
        legends.extend(
            [t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else None
            for ax in fig.axes
        )
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    fig = tmp_path / "k.png"
    args = ["kinetics", "--delta", "0.16", "--t-max", "1e4", "--n", "200", "--plot", str(fig)]
    assert cli.main(args) == 0
    assert capsys.readouterr().out.strip() == f"wrote {fig}"
    assert fig.stat().st_size > 1000
    assert legends[0] == ["δ = 0.16, model = paper"]
    assert legends[1] == ["δ = 0.16, model = paper", "extremum of a2"]
    # with --json stdout stays JSON; the message goes to stderr
    assert cli.main([*args, "--json"]) == 0
    got = capsys.readouterr()
    assert json.loads(got.out)["extrema"] and f"wrote {fig}" in got.err


def test_restitution_plot_says_where_and_explains_its_markers(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    legends = []
    save = matplotlib.figure.Figure.savefig

    def savefig(fig, *args, **kwargs):
        legends.extend([t.get_text() for t in ax.get_legend().get_texts()] for ax in fig.axes)
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    fig = tmp_path / "eps.png"
    assert cli.main(["restitution", "--beta", "0.1,1", "--plot", str(fig)]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {fig}")
    assert fig.stat().st_size > 1000 and "the given β (exact)" in legends[0]
