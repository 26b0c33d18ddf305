"""The restitution models' one conversion to plain data and to the core (granulargas.models)."""

import pytest

import granulargas as gg
from granulargas import models

MODELS = [
    gg.Constant(0.8),
    gg.Constant(1.0),
    gg.Viscoelastic(0.1),
    gg.Viscoelastic(0.05, method="series", end="overlap"),
    gg.Viscoelastic(0.3, method="pade"),
]


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_every_form_comes_back_to_the_same_model(model):
    assert models.from_dict(model.to_dict()) == model
    assert models.from_core(models.to_core(model)) == model
    d = model.to_dict()
    del d["restitution"]  # the short forms the report and the sweep write
    assert models.from_dict(d) == model


def test_the_core_arguments_and_the_checkpoint_form():
    assert models.core_args(gg.Constant(0.7)) == ("constant", 0.7, "exact", "force")
    assert models.core_args(gg.Viscoelastic(0.1, "series", "overlap")) == (
        "viscoelastic", 0.1, "series", "overlap",
    )  # fmt: skip
    # the form stored in checkpoints (unchanged by issue 16: old checkpoints still load)
    assert models.to_core(gg.Constant(0.7)) == {"kind": "constant", "param": 0.7}
    assert models.to_core(gg.Viscoelastic(0.1)) == {
        "kind": "viscoelastic", "param": 0.1, "method": "exact", "end": "force",
    }  # fmt: skip
    # defaults of the short form: the exact ε with the force end condition
    assert models.from_dict({"delta": 0.2}) == gg.Viscoelastic(0.2, "exact", "force")
    # other keys of a sweep member are not the model's
    assert models.from_dict({"epsilon": 0.9, "n": 10, "method": "exact"}) == gg.Constant(0.9)


@pytest.mark.parametrize(
    ("d", "message"),
    [
        ({}, "exactly one of 'delta'"),
        ({"delta": 0.1, "epsilon": 0.9}, "exactly one of 'delta'"),
        ({"restitution": "hertz", "delta": 0.1}, "'constant' or 'viscoelastic'"),
        ({"restitution": "constant"}, "exactly one of 'delta'"),
        ({"restitution": "constant", "delta": 0.1}, "restitution = 'constant' takes epsilon"),
        ({"restitution": "viscoelastic", "epsilon": 0.9}, "'viscoelastic' takes delta"),
        ({"epsilon": 1.5}, "epsilon = 1.5 is out of range"),
        ({"delta": 0.1, "method": "table"}, "method"),
    ],
)
def test_bad_parameter_dicts_name_what_is_wrong(d, message):
    with pytest.raises(ValueError, match=message):
        models.from_dict(d)


def test_anything_else_is_refused_by_name():
    with pytest.raises(ValueError, match=r"granulargas\.Constant or granulargas\.Viscoelastic"):
        models.core_args(0.9)
