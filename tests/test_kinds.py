"""The registry of a protocol's kinds (:mod:`granulargas.kinds`), which the restitution laws,
the drives and the initial states share."""

import pytest

from granulargas.kinds import Registry


def _fresh():
    reg = Registry("shape", "shape")

    class Base:
        def __init_subclass__(cls, **kwargs):
            super().__init_subclass__(**kwargs)
            reg.register(cls)

    class Ball(Base):
        kind = "ball"

        def __init__(self, radius, colour="red"):
            self.radius, self.colour = radius, colour

    return reg, Base, Ball


def test_a_subclass_registers_itself_and_is_rebuilt_from_its_dict():
    reg, base, ball = _fresh()
    assert reg.names() == ("ball",) and reg.get("ball") is ball and reg.get("cube") is None
    assert reg.parameters("ball") == {"radius": True, "colour": False}
    b = reg.from_dict({"shape": "ball", "radius": 2.0}, "ball")
    assert (type(b), b.radius, b.colour) == (ball, 2.0, "red")

    class Abstract(base):  # no kind: not registered
        pass

    assert reg.names() == ("ball",)


def test_refusals_name_what_is_wrong():
    reg, base, _ = _fresh()
    with pytest.raises(ValueError, match="shape must be one of ball, got 'cube'"):
        reg.lookup("cube")
    with pytest.raises(ValueError, match=r"size does not apply to shape 'ball' \(it takes"):
        reg.build("ball", {"radius": 1, "size": 2})
    with pytest.raises(ValueError, match="--ball needs --radius"):
        reg.build("ball", {}, name=lambda p: f"--{p}", what="--ball")
    with pytest.raises(ValueError, match="shape must be a table"):
        reg.from_dict([1], "ball")
    with pytest.raises(ValueError, match="kind = 'ball' is taken by"):

        class Other(base):
            kind = "ball"

    strict = Registry("law", "law", identifier=True)
    with pytest.raises(ValueError, match="identifier"):
        strict.register(type("Bad", (), {"kind": "white-noise"}))
