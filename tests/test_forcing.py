"""The drive protocol (:mod:`granulargas.forcing`): the Fokker–Planck numbers of each drive, its
dict form, and its refusals."""

import math

import numpy as np
import pytest

from granulargas import forcing


def test_each_drive_by_its_friction_and_noise():
    free, white, bath = forcing.Free(), forcing.WhiteNoise(0.3), forcing.Langevin(0.5, 2.0)
    assert (free.friction, free.noise, free.is_free) == (0.0, 0.0, True)
    assert (white.friction, white.noise, white.is_free) == (0.0, 0.3, False)
    assert (bath.friction, bath.noise) == (0.5, 2.0)  # ξ0² = 2γ T_b
    u = np.array([0.5, 1.0, 4.0])
    np.testing.assert_array_equal(white.heating(u), 0.3)
    # the bath alone relaxes u to T_b: du/dt vanishes there and is −2γ(u − T_b)
    assert bath.heating(2.0) == 0.0
    np.testing.assert_allclose(bath.heating(u), -2 * 0.5 * (u - 2.0))
    assert forcing.relaxation_rate(bath) == 1.0 and forcing.relaxation_rate(None) == 0.0


def test_heating_is_the_growth_of_vx2_of_the_fokker_planck_operator():
    """d⟨v_x²⟩/dt of ∂f/∂t = γ∇·(vf) + (ξ0²/2)∇²f, by parts: −2γ⟨v_x²⟩ + ξ0²; checked on the
    exact Ornstein–Uhlenbeck variance after a finite time (an independent route)."""
    d = forcing.Langevin(0.7, 1.5)
    g, x2, u0, t = d.friction, d.noise, 0.4, 0.9
    exact = u0 * math.exp(-2 * g * t) + x2 / (2 * g) * (1 - math.exp(-2 * g * t))
    h = 1e-6
    rate = ((u0 * math.exp(-2 * g * h) + x2 / (2 * g) * (1 - math.exp(-2 * g * h))) - u0) / h
    assert rate == pytest.approx(d.heating(u0), rel=1e-5)
    assert exact == pytest.approx(d.bath_temperature + (u0 - 1.5) * math.exp(-2 * g * t))


@pytest.mark.parametrize(
    "drive", [forcing.Free(), forcing.WhiteNoise(0.25), forcing.Langevin(1.0, 0.5)]
)
def test_dict_round_trip(drive):
    d = drive.to_dict()
    assert d["drive"] == drive.kind
    again = forcing.from_dict(d)
    assert again == drive and hash(again) == hash(drive)
    assert forcing.from_dict({}) == forcing.Free()
    assert set(forcing.kinds()) >= {"free", "white-noise", "langevin"}


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: forcing.WhiteNoise(-1.0), "strength"),
        (lambda: forcing.WhiteNoise(float("nan")), "strength"),
        (lambda: forcing.WhiteNoise(float("inf")), "strength"),
        (lambda: forcing.WhiteNoise("1"), "strength"),
        (lambda: forcing.Langevin(-0.1, 1.0), "friction"),
        (lambda: forcing.Langevin(0.1, 0.0), "bath_temperature"),
        (lambda: forcing.from_dict({"drive": "shaker"}), "drive must be one of"),
        (lambda: forcing.from_dict({"drive": "white-noise"}), "needs strength"),
        (
            lambda: forcing.from_dict({"drive": "white-noise", "strength": 1, "g": 2}),
            "g does not apply",
        ),
        (lambda: forcing.as_drive(0.3), "drive must be"),
    ],
)
def test_bad_drives_are_refused_naming_the_parameter(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_build_names_what_a_kind_takes_and_lacks():
    assert forcing.parameters("langevin") == ("friction", "bath_temperature")
    assert forcing.parameters("free") == ()
    got = forcing.build("white-noise", {"strength": 0.2})
    assert got == forcing.WhiteNoise(0.2)
    flag = {"strength": "--strength", "friction": "--friction"}.__getitem__
    with pytest.raises(ValueError, match="--friction does not apply to --drive white-noise"):
        forcing.build("white-noise", {"strength": 1, "friction": 1}, name=flag,
                      what="--drive white-noise")  # fmt: skip
    with pytest.raises(ValueError, match="drive 'langevin' needs friction, bath_temperature"):
        forcing.build("langevin", {})
    with pytest.raises(ValueError, match="drive must be one of"):
        forcing.parameters("shaker")


def test_no_module_switches_on_the_type_of_a_drive():
    """The layers above take a drive by its friction and noise: no isinstance/issubclass or
    type comparison against a drive class, and no comparison with a drive's kind string,
    outside granulargas.forcing (an ast scan of the package)."""
    import ast
    from pathlib import Path

    import granulargas

    classes = {"Free", "WhiteNoise", "Langevin"}
    kinds = set(forcing.kinds())
    root = Path(granulargas.__file__).parent
    hits = []
    for path in root.rglob("*.py"):
        if path.name == "forcing.py" and path.parent == root:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") in (
                "isinstance", "issubclass"
            ):  # fmt: skip
                names = {getattr(n, "attr", getattr(n, "id", "")) for n in ast.walk(node.args[1])}
                if names & classes:
                    hits.append(f"{path.name}:{node.lineno}")
            if isinstance(node, ast.Compare):
                consts = {c.value for c in ast.walk(node) if isinstance(c, ast.Constant)}
                names = {getattr(n, "attr", getattr(n, "id", "")) for n in ast.walk(node)}
                if consts & kinds or names & classes:
                    hits.append(f"{path.name}:{node.lineno}")
    assert not hits, hits
