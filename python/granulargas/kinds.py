"""A registry of the kinds of one protocol: the restitution laws (:mod:`granulargas.models`), the
drives (:mod:`granulargas.forcing`) and the initial states (:mod:`granulargas.engines.initial`)
each have one, so that a subclass that sets ``kind`` registers itself (a user's own included)
and the protocol's ``from_dict`` rebuilds any of them from ``{key: kind, **params}``.

Layer 0 (foundation): imports nothing of the package.
"""

from __future__ import annotations

import inspect


class Registry:
    """The kinds of one protocol: kind → class.

    ``key`` is the protocol's key in its dict form (``"restitution"``, ``"drive"``,
    ``"initial"``), ``what`` its name in messages (``"law"``, ``"drive"``, ``"initial
    state"``); with ``identifier`` a kind must be a Python identifier."""

    def __init__(self, key: str, what: str, *, identifier: bool = False):
        self.key = key
        self.what = what
        self.identifier = identifier
        self._classes: dict[str, type] = {}

    def register(self, cls: type) -> None:
        """Register ``cls`` under its own ``kind`` (set in its class body; a class without
        one, such as an abstract base, is not registered). A kind taken by another class is
        refused, naming both."""
        kind = cls.__dict__.get("kind")
        if not kind:
            return
        if self.identifier and not (isinstance(kind, str) and kind.isidentifier()):
            raise ValueError(f"kind must be an identifier string, got {kind!r}")
        known = self._classes.get(kind)
        if known is not None and known.__qualname__ != cls.__qualname__:
            raise ValueError(
                f"kind = {kind!r} is taken by {known.__module__}.{known.__qualname__}; "
                f"give the {self.what} another kind"
            )
        self._classes[kind] = cls

    def names(self) -> tuple[str, ...]:
        """The registered kinds, sorted."""
        return tuple(sorted(self._classes))

    def get(self, kind: str) -> type | None:
        """The class of ``kind``, or None."""
        return self._classes.get(kind)

    def lookup(self, kind: str) -> type:
        """The class of ``kind``; ``ValueError`` naming the known kinds."""
        cls = self._classes.get(kind)
        if cls is None:
            raise ValueError(f"{self.key} must be one of {', '.join(self.names())}, got {kind!r}")
        return cls

    def parameters(self, kind: str) -> dict[str, bool]:
        """The parameters of ``kind``'s constructor: name → whether it is required."""
        return {
            p.name: p.default is inspect.Parameter.empty
            for p in inspect.signature(self.lookup(kind)).parameters.values()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        }

    def build(self, kind: str, values: dict, *, name=str, what: str | None = None):
        """An instance of ``kind`` with the parameters ``values``; a parameter the kind does
        not take, or a required one it lacks, is refused naming it as ``name(parameter)`` and
        the kind as ``what`` (default: ``<what> 'kind'``)."""
        params = self.parameters(kind)
        what = f"{self.what} {kind!r}" if what is None else what
        unknown = [p for p in values if p not in params]
        if unknown:
            takes = ", ".join(map(name, params)) or "no parameters"
            raise ValueError(
                f"{', '.join(map(name, unknown))} does not apply to {what} (it takes {takes})"
            )
        missing = [p for p, required in params.items() if required and p not in values]
        if missing:
            raise ValueError(f"{what} needs {', '.join(map(name, missing))}")
        return self._classes[kind](**values)

    def from_dict(self, d, default: str):
        """The instance of ``{key: kind, **params}``; a missing key is ``default``."""
        if not isinstance(d, dict):
            raise ValueError(f"{self.key} must be a table (dict), got {type(d).__name__}")
        d = dict(d)
        return self.build(d.pop(self.key, default), d)
