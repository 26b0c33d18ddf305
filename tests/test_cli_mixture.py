"""A mixture in a file (``granulargas.mixture.from_toml``) and on the command line
(``granulargas dsmc|edmd|kinetics --mixture FILE``): the TOML form round trip against the
Mixture built in Python, every refusal naming its key, a tiny DSMC run whose Dataset has the
species, the kinetics of a constant-α binary against theory.mixture.temperature_ratios, the
options a mixture does not take, and the EDMD hook."""

from __future__ import annotations

import copy
import json
import tomllib

import numpy as np
import pytest
import xarray as xr

from granulargas import cli, models
from granulargas.cli import mixtures as cli_mixtures
from granulargas.contact import Material
from granulargas.engines import edmd
from granulargas.mixture import Mixture, Species, from_toml
from granulargas.theory import mixture as theory

BINARY = """
[mixture]
restitution = {kind = "constant", epsilon = 0.9}
[[mixture.species]]
name = "big"
mass = 8.0
diameter = 2.0
fraction = 0.5
[[mixture.species]]
name = "small"
mass = 1.0
diameter = 1.0
fraction = 0.5
"""

PAIRS = """
[mixture]
[[mixture.species]]
name = "big"
mass = 3
diameter = 1.0
fraction = 0.3
[[mixture.species]]
mass = 1.0
diameter = 2.0
fraction = 0.7
[mixture.pairs]
big-big = {epsilon = 0.9}
1-big = {delta = 0.1, method = "pade"}
1-1 = {kind = "power", v_c = 0.5, exponent = 0.2}
"""

GLASS = {"young": 6.3e10, "poisson": 0.24, "eta1": 1e3, "eta2": 1e3, "density": 2500.0}
GLASS_TOML = "{young = 6.3e10, poisson = 0.24, eta1 = 1e3, eta2 = 1e3, density = 2500.0}"
MATERIALS = f"""
[mixture]
restitution = "materials"
T0 = 1e-6
length = 1e-3
[[mixture.species]]
name = "small"
diameter = 1.0
fraction = 0.5
material = {GLASS_TOML}
[[mixture.species]]
name = "large"
diameter = 2.0
fraction = 0.5
material = {GLASS_TOML}
"""


def table(text: str) -> dict:
    return tomllib.loads(text)["mixture"]


def write(tmp_path, text: str, name: str = "mix.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# ---------------------------------------------------------------------------------------------
# the TOML form
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            BINARY,
            lambda: Mixture(
                [Species(8.0, 2.0, 0.5, name="big"), Species(1.0, 1.0, 0.5, name="small")],
                models.Constant(0.9),
            ),
        ),
        (
            PAIRS,
            lambda: Mixture(
                [Species(3.0, 1.0, 0.3, name="big"), Species(1.0, 2.0, 0.7)],
                {
                    (0, 0): models.Constant(0.9),
                    (0, 1): models.Viscoelastic(0.1, method="pade"),
                    (1, 1): models.PowerLaw(v_c=0.5, exponent=0.2),
                },
            ),
        ),
        (
            MATERIALS,
            lambda: Mixture(
                [
                    Species.of_material(Material(**GLASS), 1.0, 0.5, "small"),
                    Species.of_material(Material(**GLASS), 2.0, 0.5, "large"),
                ],
                T0=1e-6,
                length=1e-3,
            ),
        ),
    ],
    ids=["one-law", "pairs", "materials"],
)
def test_the_toml_form_is_the_mixture_built_in_python(text, expected):
    mix = from_toml(table(text))
    want = expected()
    assert mix == want
    assert mix.to_dict() == want.to_dict()
    assert Mixture.from_dict(mix.to_dict()) == mix
    assert mix.laws == want.laws


def test_a_table_law_reads_its_file_relative_to_the_base(tmp_path):
    (tmp_path / "drops.csv").write_text("v,epsilon\n0.0,1.0\n1.0,0.8\n4.0,0.6\n")
    text = BINARY.replace(
        '{kind = "constant", epsilon = 0.9}', '{kind = "table", file = "drops.csv"}'
    )
    mix = from_toml(table(text), base=tmp_path)
    law = mix.law(0, 1)
    assert isinstance(law, models.Tabulated)
    np.testing.assert_array_equal(law.v, [0.0, 1.0, 4.0])
    assert cli_mixtures.read(write(tmp_path, text)) == mix


def _set(path, value):
    """A change of the BINARY table: ``path`` a tuple of keys and indices; value None deletes."""

    def change(d):
        *head, last = path
        for k in head:
            d = d[k]
        if value is None:
            del d[last]
        else:
            d[last] = value

    return change


ERRORS = {
    "mass <= 0": (
        _set(("species", 0, "mass"), -1.0),
        "mixture.species[0].mass = -1.0 is out of range",
    ),
    "mass = 0": (_set(("species", 1, "mass"), 0), "mixture.species[1].mass = 0.0 is out of range"),
    "diameter <= 0": (_set(("species", 1, "diameter"), 0.0), "mixture.species[1].diameter = 0.0"),
    "no diameter": (_set(("species", 1, "diameter"), None), "mixture.species[1] needs diameter"),
    "no mass": (
        _set(("species", 0, "mass"), None),
        "mixture.species[0] needs mass (> 0), or a material",
    ),
    "fraction > 1": (_set(("species", 0, "fraction"), 1.5), "mixture.species[0].fraction = 1.5"),
    "fractions": (
        _set(("species", 0, "fraction"), 0.4),
        "mixture.species[*].fraction: the fractions must sum to 1, got 0.9",
    ),
    "species key": (
        _set(("species", 0, "colour"), "red"),
        "mixture.species[0].colour is no key of a species",
    ),
    "name": (
        _set(("species", 0, "name"), "big one"),
        "mixture.species[0].name = 'big one' is not allowed",
    ),
    "name twice": (
        _set(("species", 1, "name"), "big"),
        "mixture.species: the name 'big' is given twice",
    ),
    "no species": (_set(("species",), []), "mixture needs species"),
    "mixture key": (_set(("colour",), 1), "mixture.colour is no key of a mixture"),
    "no law": (_set(("restitution",), None), "mixture needs exactly one of restitution"),
    "law and pairs": (_set(("pairs",), {}), "mixture needs exactly one of restitution"),
    "law kind": (
        _set(("restitution",), {"kind": "nope"}),
        "mixture.restitution.kind: restitution = 'nope' is no known law",
    ),
    "law parameter": (
        _set(("restitution",), {"kind": "constant", "epsilon": 0.9, "delta": 0.1}),
        "mixture.restitution.delta is no parameter of kind = 'constant'",
    ),
    "law lacks": (
        _set(("restitution",), {"kind": "power", "v_c": 0.5}),
        "mixture.restitution: kind = 'power' needs exponent",
    ),
    "law range": (
        _set(("restitution",), {"epsilon": 1.5}),
        "mixture.restitution.epsilon = 1.5 is out of range",
    ),
    "law form": (_set(("restitution",), 0.9), "mixture.restitution must be a law table"),
    "law short": (
        _set(("restitution",), {"delta": 0.1, "epsilon": 0.9}),
        "mixture.restitution needs kind",
    ),
    "law word": (
        _set(("restitution",), "material"),
        "mixture.restitution = 'material' is not allowed",
    ),
    "law file": (
        _set(("restitution",), {"kind": "table", "file": "none.csv"}),
        "mixture.restitution.file: ",
    ),
    "no materials": (
        _set(("restitution",), "materials"),
        "mixture.restitution: pair laws from materials need a material for every species",
    ),
    "T0 without": (_set(("T0",), 1e-6), "mixture.T0 applies only to pair laws from materials"),
    "material keys": (
        _set(("species", 0, "material"), {"young": 1.0}),
        "mixture.species[0].material takes young, poisson",
    ),
    "material range": (
        _set(("species", 0, "material"), {**GLASS, "density": -1.0}),
        "mixture.species[0].material.density = -1.0",
    ),
}


@pytest.mark.parametrize("change, message", ERRORS.values(), ids=ERRORS.keys())
def test_every_bad_mixture_is_refused_naming_its_key(change, message):
    d = copy.deepcopy(table(BINARY))
    change(d)
    with pytest.raises(ValueError) as err:
        from_toml(d)
    assert message in str(err.value)


def _pairs(**pairs):
    d = copy.deepcopy(table(BINARY))
    del d["restitution"]
    d["pairs"] = pairs
    return d


PAIR_ERRORS = {
    "missing": (
        _pairs(**{"big-big": {"epsilon": 0.9}, "big-small": {"epsilon": 0.8}}),
        "mixture.pairs: no law for the pair small-small",
    ),
    "unknown": (
        _pairs(**{"big-big": {"epsilon": 0.9}, "big-medium": {"epsilon": 0.8}}),
        "mixture.pairs.big-medium: no species 'medium'; species: big, small",
    ),
    "index": (
        _pairs(**{"big-big": {"epsilon": 0.9}, "0-2": {"epsilon": 0.8}}),
        "mixture.pairs.0-2: no species '2'",
    ),
    "twice": (
        _pairs(**{"big-small": {"epsilon": 0.9}, "small-big": {"epsilon": 0.9}}),
        "mixture.pairs.small-big: the pair big-small is given twice",
    ),
    "form": (_pairs(**{"big": {"epsilon": 0.9}}), "mixture.pairs.big: a pair's key is two species"),
    "law": (
        _pairs(
            **{
                "big-big": {"epsilon": 0.9},
                "big-small": {"epsilon": 0.8},
                "small-small": {"v_c": 1.0},
            }
        ),
        "mixture.pairs.small-small needs kind",
    ),
}


@pytest.mark.parametrize("d, message", PAIR_ERRORS.values(), ids=PAIR_ERRORS.keys())
def test_a_bad_pair_is_refused_naming_its_key(d, message):
    with pytest.raises(ValueError) as err:
        from_toml(d)
    assert message in str(err.value)


FILE_ERRORS = {
    "no file": (None, "--mixture {path}: no such file"),
    "not toml": ("[mixture\n", "--mixture {path}: not valid TOML"),
    "no table": ("x = 1\n", "--mixture {path}: x is not allowed at the top of a mixture file"),
    "empty": ("", "--mixture {path}: no [mixture] table"),
    "a key": (
        BINARY.replace("mass = 8.0", "mass = -8.0"),
        "--mixture {path}: mixture.species[0].mass = -8.0 is out of range",
    ),
}


@pytest.mark.parametrize("text, message", FILE_ERRORS.values(), ids=FILE_ERRORS.keys())
def test_a_bad_file_is_refused_naming_it_and_the_key(tmp_path, text, message):
    path = tmp_path / "mix.toml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError) as err:
        cli_mixtures.read(path)
    assert message.format(path=path) in str(err.value)


# ---------------------------------------------------------------------------------------------
# the commands
# ---------------------------------------------------------------------------------------------


def test_dsmc_runs_the_mixture_of_a_file(tmp_path, capsys):
    mix_file = write(tmp_path, BINARY)
    out = tmp_path / "run.nc"
    argv = ["dsmc", "--mixture", mix_file, "--n", "500", "--t-max", "1", "--n-times", "4",
            "--seed", "3", "--out", str(out), "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    said = capsys.readouterr().out
    assert f"wrote {out}" in said and "T_i/T0: big " in said and ", small " in said
    ds = xr.load_dataset(out)
    assert ds.u_species.dims == ("t", "species")
    assert list(ds.species_name.values) == ["big", "small"]
    assert Mixture.from_dict(json.loads(ds.attrs["mixture"])) == from_toml(table(BINARY))
    assert ds.t.size == 5 and np.all(np.isfinite(ds.u_species.values))
    # the mixture's T = Σ x_i T_i is the run's u
    np.testing.assert_allclose(ds.u_species.values @ [0.5, 0.5], ds.u.values, rtol=1e-12)
    assert "granulargas dsmc --mixture" in ds.attrs["history"]
    assert not (tmp_path / "run.nc.ckpt").exists()


REFUSED = {
    "--epsilon": (
        ["--epsilon", "0.9"],
        "--mixture holds the restitution law of each pair of species: give it without --epsilon",
    ),
    "--law": (["--law", "power", "--v-c", "1"], "give it without --law, --v-c"),
    "--delta --method": (
        ["--delta", "0.1", "--method", "pade"],
        "give it without --delta, --method",
    ),
    "--drive": (
        ["--drive", "white-noise", "--strength", "1"],
        "--drive: a driven mixture is not supported yet",
    ),
    "--strength": (["--strength", "1"], "--strength: a driven mixture is not supported yet"),
    "--initial": (
        ["--initial", "sonine", "--a2", "0.1"],
        "--initial: a mixture starts from the engine's Maxwellian",
    ),
    "--u0": (["--u0", "2"], "--u0: a mixture starts from the engine's Maxwellian"),
    "--initial-file": (["--initial-file", "v.npy"], "--initial-file: a mixture starts"),
}


@pytest.mark.parametrize("extra, message", REFUSED.values(), ids=REFUSED.keys())
def test_dsmc_refuses_with_a_mixture_what_it_holds_or_does_not_take(
    tmp_path, capsys, extra, message
):
    out = tmp_path / "run.nc"
    argv = ["dsmc", "--mixture", write(tmp_path, BINARY), "--out", str(out), *extra]
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_edmd_runs_the_mixture_of_a_file(tmp_path, capsys):
    out = tmp_path / "e.nc"
    argv = ["edmd", "--mixture", write(tmp_path, BINARY), "--n", "600", "--t-max", "2",
            "--n-times", "4", "--seed", "5", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    ds = xr.load_dataset(out)
    mix = from_toml(table(BINARY))
    alone = edmd.simulate(600, 0.1, None, ds.t.values, seed=5, mixture=mix, progress=False)
    np.testing.assert_array_equal(ds.u_species.values, alone.u_species.values)
    assert Mixture.from_dict(json.loads(ds.attrs["mixture"])) == mix
    assert "T_i/T0: big" in capsys.readouterr().out


def test_edmd_passes_the_file_s_mixture_and_no_law(tmp_path, capsys, monkeypatch):
    argv = ["edmd", "--mixture", write(tmp_path, BINARY), "--n", "500", "--t-max", "1",
            "--out", str(tmp_path / "e.nc")]  # fmt: skip
    # the hook: an edmd.simulate that takes mixture= gets the file's, and no law
    seen = {}

    class Reached(Exception):
        pass

    def simulate(n_particles, packing_fraction, restitution, times, *args, mixture=None, **kw):
        seen.update(n=n_particles, phi=packing_fraction, law=restitution, mixture=mixture, **kw)
        raise Reached

    monkeypatch.setattr(edmd, "simulate", simulate)
    with pytest.raises(Reached):
        cli.cmd_edmd(cli.build_parser().parse_args(argv))
    assert seen["law"] is None and seen["n"] == 500 and seen["phi"] == 0.1
    assert seen["mixture"] == from_toml(table(BINARY))


def _kinetics(tmp_path, capsys, *extra, text=BINARY):
    argv = ["kinetics", "--mixture", write(tmp_path, text), *extra]
    rc = cli.main(argv)
    return rc, capsys.readouterr()


def test_kinetics_of_a_constant_mixture_is_the_theory_with_its_scaling_state(tmp_path, capsys):
    rc, said = _kinetics(tmp_path, capsys, "--json", "--t-max", "1e4", "--n", "40")
    assert rc == 0
    out = json.loads(said.out)
    mix = from_toml(table(BINARY))
    want = theory.temperature_ratios(mix)
    np.testing.assert_allclose(out["temperature_ratios"], want, rtol=1e-12)
    assert out["species"] == ["big", "small"] and Mixture.from_dict(out["mixture"]) == mix
    t = np.array(out["t"])
    assert t[0] == 0.0 and t.size == 41 and t[-1] == pytest.approx(1e4)
    sol = theory.solve(mix, t)
    np.testing.assert_allclose(out["u_species"], sol.u_species, rtol=1e-12)
    np.testing.assert_allclose(out["u"], sol.u, rtol=1e-12)
    # the ratios along t settle to the scaling state's
    np.testing.assert_allclose(out["temperature_ratios_t"][-1], want, rtol=1e-7)
    rc, said = _kinetics(tmp_path, capsys, "--t-max", "1e4", "--n", "40")
    assert rc == 0
    assert "T_big/T" in said.out.splitlines()[0]
    assert (
        f"scaling state (constant laws): T_big/T = {want[0]:.8g}, T_small/T = {want[1]:.8g}"
        in said.out
    )


def test_kinetics_of_a_viscoelastic_mixture_says_its_ratios_evolve(tmp_path, capsys):
    rc, said = _kinetics(tmp_path, capsys, "--t-max", "1e3", "--n", "20", text=MATERIALS)
    assert rc == 0
    assert "T_i/T evolve as the gas cools" in said.out
    rc, said = _kinetics(tmp_path, capsys, "--json", "--t-max", "1e3", "--n", "20", text=MATERIALS)
    assert json.loads(said.out)["temperature_ratios"] is None


def test_kinetics_plots_a_mixture(tmp_path, capsys):
    fig = tmp_path / "k.png"
    rc, said = _kinetics(tmp_path, capsys, "--plot", str(fig), "--n", "20")
    assert rc == 0 and fig.stat().st_size > 0 and f"wrote {fig}" in said.out


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            ["--epsilon", "0.9"],
            "--mixture holds the restitution law of each pair of species: give it without "
            "--epsilon",
        ),
        (
            ["--model", "full"],
            "--mixture is solved in the Maxwellian approximation: give it without --model",
        ),
        (["--end", "overlap"], "give it without --end"),
        (["--order", "3"], "--order 3: a mixture is solved in the Maxwellian approximation"),
        (["--t-max", "1e40"], "--t-max = 1e+40 is out of range; allowed: (0.01, 1e+30]"),
    ],
)
def test_kinetics_refuses_with_a_mixture_what_it_does_not_take(tmp_path, capsys, extra, message):
    rc, said = _kinetics(tmp_path, capsys, *extra)
    assert rc == 2 and message in said.err


def test_kinetics_and_dsmc_without_a_mixture_are_unchanged(tmp_path, capsys):
    """The monodisperse paths take no mixture and say what they did before."""
    assert cli.main(["kinetics", "--epsilon", "0.9", "--t-max", "10", "--n", "3"]) == 0
    assert "collisions" in capsys.readouterr().out
    out = tmp_path / "one.nc"
    argv = ["dsmc", "--epsilon", "0.9", "--n", "500", "--t-max", "1", "--n-times", "3",
            "--out", str(out), "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    said = capsys.readouterr().out
    assert "T_i/T0" not in said and "mixture" not in xr.load_dataset(out).attrs


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["edmd", "dsmc"])
def test_a_killed_mixture_run_resumes_bit_identically(tmp_path, engine):
    """SIGKILL at an arbitrary moment, then --resume: a mixture's run of either engine, from
    its TOML file, is the uninterrupted one bit for bit."""
    from test_dsmc import same_data
    from tests_support import kill_and_resume

    path = write(tmp_path, BINARY)
    size = ["--n", "40000", "--phi", "0.1"] if engine == "edmd" else ["--n", "400000"]
    args = [engine, "--mixture", path, *size, "--t-max", "60", "--n-times", "6"]
    ref, out = kill_and_resume(args, tmp_path, settle=0.2)
    assert "u_species" in out and same_data(ref, out)
