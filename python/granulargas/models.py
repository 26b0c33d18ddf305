"""Restitution models: the laws ε(v_imp) that the kinetic theory and the engines share, in the
paper's reduced units (m = 1, T0 = 1: a velocity is measured in units of (T0/m)^{1/2}), so
that for viscoelastic spheres β = δ v_imp^{1/5}.

:class:`Viscoelastic` (ε of viscoelastic spheres, eq. ``epsilon``, by series, Padé or the
exact collision) and :class:`Constant` (a constant ε). This module is also the one place
where a model becomes something else and comes back:

* :meth:`Constant.to_dict` / :meth:`Viscoelastic.to_dict` and :func:`from_dict`: the
  parameters as plain data (result attributes, sweep members, report runs);
* :func:`core_args`, :func:`to_core` and :func:`from_core`: the arguments of the Rust core
  (``granulargas._core``) and the form they take in checkpoints.

Layer 1 (mechanics), above :mod:`granulargas.restitution` and :mod:`granulargas.contact`:
imports only those and the foundation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granulargas import _core, checks
from granulargas.contact import Contact
from granulargas.restitution import MODEL_METHODS


@dataclass(frozen=True)
class Constant:
    """Constant restitution coefficient ``epsilon`` in (0, 1]."""

    epsilon: float

    def __post_init__(self):
        eps = checks.scalar("epsilon", self.epsilon, low=0.0, high=1.0, low_open=True)
        object.__setattr__(self, "epsilon", eps)

    def __call__(self, v_imp):
        """ε at impact velocities ``v_imp`` (reduced units, >= 0; any shape)."""
        v = checks.array("v_imp", v_imp)
        return checks.shaped_like(
            _core.model_epsilon("constant", float(self.epsilon), np.asarray(v, order="C")),
            v_imp,
        )

    def to_dict(self) -> dict:
        """The model's parameters, for result attributes."""
        return {"restitution": "constant", "epsilon": float(self.epsilon)}


@dataclass(frozen=True)
class Viscoelastic:
    """Viscoelastic spheres in reduced units: ε(v_imp) = ε(β = δ v_imp^{1/5}).

    Calling the model refuses impacts with β > 100
    (:data:`granulargas.restitution.BETA_LIMIT`), and with the series beyond β = 5/(6 C1) ≈ 0.72
    (:data:`granulargas.restitution.SERIES_BETA_MAX`), where the series is no restitution
    coefficient.

    Parameters
    ----------
    delta : float
        δ = A κ^{2/5} (T0/m)^{1/10} >= 0 (dimensionless; the paper's δ with m = 1).
    method : {"series", "pade", "exact"}
        "exact" evaluates the fast table of the exact ε (bound
        :func:`granulargas.restitution.table_info`), as the engines do.
    end : {"force", "overlap"}
    """

    delta: float
    method: str = "exact"
    end: str = "force"

    def __post_init__(self):
        object.__setattr__(self, "delta", checks.scalar("delta", self.delta, low=0.0))
        checks.choice("method", self.method, MODEL_METHODS)
        checks.choice("end", self.end, checks.ALLOWED_ENDS)

    @classmethod
    def from_contact(cls, contact, T0: float, method: str = "exact", end: str = "force"):
        """The model of a monodisperse gas of ``contact``'s spheres at initial temperature
        ``T0`` [J]: δ = A κ^{2/5} (T0/m)^{1/10} with m the particle mass [kg]."""
        if not isinstance(contact, Contact):
            raise ValueError("contact must be a granulargas.contact.Contact")
        T0 = checks.scalar("T0", T0, low=0.0, low_open=True)
        if contact.radius1 != contact.radius2:
            raise ValueError(
                "radius1 and radius2 must be equal: a viscoelastic gas model is monodisperse"
            )
        delta = contact.A * contact.kappa**0.4 * (T0 / contact.mass1) ** 0.1
        return cls(
            checks.finite("delta", float(delta), "T0 or the contact", positive=False), method, end
        )

    def beta(self, v_imp):
        """β = δ v_imp^{1/5} (v_imp in reduced units, >= 0)."""
        v = checks.array("v_imp", v_imp)
        return checks.shaped_like(self.delta * v**0.2, v_imp)

    def __call__(self, v_imp):
        """ε at impact velocities ``v_imp`` (reduced units, >= 0; any shape)."""
        v = checks.array("v_imp", v_imp)
        out = _core.model_epsilon(
            "viscoelastic", float(self.delta), np.asarray(v, order="C"), self.method, self.end
        )
        return checks.shaped_like(out, v_imp)

    def to_dict(self) -> dict:
        """The model's parameters, for result attributes."""
        return {
            "restitution": "viscoelastic",
            "delta": float(self.delta),
            "method": self.method,
            "end": self.end,
        }


def core_args(restitution) -> tuple[str, float, str, str]:
    """``(kind, parameter, method, end)``: the model as the Rust core takes it (``method`` and
    ``end`` are ``"exact"`` and ``"force"`` for a constant ε, where they mean nothing)."""
    if isinstance(restitution, Constant):
        return ("constant", float(restitution.epsilon), "exact", "force")
    if isinstance(restitution, Viscoelastic):
        return ("viscoelastic", float(restitution.delta), restitution.method, restitution.end)
    raise ValueError(
        "restitution must be a granulargas.Constant or granulargas.Viscoelastic, "
        f"got {type(restitution).__name__}"
    )


def to_core(restitution) -> dict:
    """The model as a checkpoint stores it: ``{"kind", "param"}`` (+ ``"method"``, ``"end"``
    for a viscoelastic model)."""
    kind, param, method, end = core_args(restitution)
    d = {"kind": kind, "param": param}
    if kind == "viscoelastic":
        d.update(method=method, end=end)
    return d


def from_core(d: dict):
    """The model of :func:`to_core`'s dict."""
    if d["kind"] == "constant":
        return Constant(d["param"])
    return Viscoelastic(d["param"], d["method"], d["end"])


def from_dict(d: dict):
    """The model of a parameter dict: :meth:`Constant.to_dict` / :meth:`Viscoelastic.to_dict`
    (with ``"restitution"``), or without that key ``{"epsilon": ε}`` or ``{"delta": δ}``
    (+ optional ``"method"``, ``"end"``)."""
    if ("delta" in d) == ("epsilon" in d):
        raise ValueError(
            "a restitution model needs exactly one of 'delta' (viscoelastic) and "
            f"'epsilon' (constant), got keys {sorted(d)}"
        )
    kind = d.get("restitution", "viscoelastic" if "delta" in d else "constant")
    if kind in ("constant", "viscoelastic") and ("delta" in d) != (kind == "viscoelastic"):
        raise ValueError(
            f"restitution = {kind!r} takes {'delta' if kind == 'viscoelastic' else 'epsilon'}, "
            f"got keys {sorted(d)}"
        )
    if kind == "constant":
        return Constant(d["epsilon"])
    if kind == "viscoelastic":
        return Viscoelastic(d["delta"], d.get("method", "exact"), d.get("end", "force"))
    raise ValueError(f"restitution must be 'constant' or 'viscoelastic', got {kind!r}")
