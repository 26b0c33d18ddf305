"""Statistics across the members of an ensemble, shared by the DSMC and EDMD analyses.

A measured number is the mean over independent ensemble members with the standard error of
that mean (:class:`Measured`, :func:`across_members`); never from correlated snapshots of one
run. Windows in time (:func:`window`), ratios (:func:`ratio_series`, :func:`ratio`,
:func:`ratio_of_means`), straight-line fits per member (:func:`fit_slopes`), the time of Haff's
law at a number of collisions (:func:`haff_time`); the keyed collection of the runs of an
analysis (:class:`Runs`, looked up by the exact parameter each run was made with) and the JSON
form of a result (:func:`jsonable`, :func:`fields_dict`); and the figure helpers
(:func:`pyplot`, :func:`axes`, :func:`finish_figure`).

Layer 4 (analysis): imports only the foundation.
"""

import dataclasses
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from granulargas import checks


@dataclass
class Measured:
    """A measured value with its standard error."""

    value: float
    stderr: float
    #: independent runs behind the standard error (None: not known)
    runs: int | None = None

    def z(self, predicted: float) -> float:
        """(measured − predicted)/stderr."""
        return (self.value - predicted) / self.stderr if self.stderr > 0 else math.inf

    def __format__(self, spec):
        return f"{format(self.value, spec)} ± {format(self.stderr, spec)}"


def across_members(per_member) -> Measured:
    x = np.asarray(per_member, dtype=float)
    return Measured(float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size)), int(x.size))


def z_limit(ensemble, points=1, p=1e-3) -> float:
    """Tolerance in standard errors of the mean over ``ensemble`` members for ``points``
    comparisons at a total false-alarm probability ``p``: the Student-t quantile (the
    standard error is itself estimated from the members) with a Bonferroni correction."""
    from scipy.stats import t

    return float(t.ppf(1.0 - p / (2.0 * points), ensemble - 1))


def haff_time(epsilon: float, collisions: float) -> float:
    """The time (τ_c(0)) at which Haff's law (a2 = 0) has ``collisions`` per particle:
    u = (1 + t/τ_H)^{-2}, 𝒩 = τ_H ln(1 + t/τ_H), τ_H^{-1} = (1 − ε²)/6 (eq. ``Haff``;
    constant-ε limit of γ0)."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    tau = 6.0 / (1.0 - eps * eps)
    return tau * math.expm1(collisions / tau)


def member_values(ds, name) -> np.ndarray:
    key = f"{name}_member"
    return ds[key].values if key in ds else ds[name].values[None, :]


def window(ds, name, keep) -> Measured:
    """Per member the mean of ``name`` over the times ``keep``, then the mean and standard
    error over the members."""
    return across_members(member_values(ds, name)[:, keep].mean(axis=1))


def ratio_series(num, num_err, den, den_err=None):
    """num/den − 1 and its standard error (errors of independent estimates in quadrature)."""
    r = num / den
    rel = (num_err / num) ** 2 + (0.0 if den_err is None else (den_err / den) ** 2)
    return r - 1.0, np.abs(r) * np.sqrt(rel)


def ratio(a: Measured, b: Measured) -> Measured:
    """a/b of two independent measurements, with the standard error from the two relative
    errors in quadrature (its ``runs`` left unknown: the two may have different numbers)."""
    r = a.value / b.value
    return Measured(r, abs(r) * math.hypot(a.stderr / a.value, b.stderr / b.value))


def ratio_of_means(x, y) -> Measured:
    """mean(x)/mean(y) of two independent sets of members (:func:`ratio` of their
    :func:`across_members`)."""
    return ratio(across_members(x), across_members(y))


def fit_slopes(x, y) -> np.ndarray:
    """Least-squares slope of each row of y against x."""
    x = np.asarray(x, dtype=float)
    y = np.atleast_2d(np.asarray(y, dtype=float))
    xc = x - x.mean()
    return (y - y.mean(axis=1, keepdims=True)) @ xc / (xc @ xc)


R = TypeVar("R")


class Runs(Generic[R]):
    """The runs of one analysis in the order they were made, keyed by the parameter each was
    made with (``key``: the name of that attribute of a run, e.g. "delta" or "epsilon").

    A run is looked up by that exact parameter, never by a computed value:
    ``runs.at(delta=0.1)``; a key that no run has raises KeyError naming the keys there are.
    Iterating gives the runs in order; ``runs.first`` is the first."""

    def __init__(self, key: str, runs: Iterable[R]):
        self.key = str(key)
        self._runs: dict = {}
        for run in runs:
            k = getattr(run, self.key)
            if k in self._runs:
                raise ValueError(f"runs: two runs with {self.key} = {k!r}")
            self._runs[k] = run

    def at(self, **key) -> R:
        """The run made with ``key`` (one keyword: the collection's key, e.g. ``delta=0.1``)."""
        if list(key) != [self.key]:
            raise TypeError(f"at() takes the one keyword {self.key}=, got {sorted(key)}")
        value = key[self.key]
        try:
            return self._runs[value]
        except KeyError:
            raise KeyError(
                f"no run with {self.key} = {value!r}; the runs have {self.key} = "
                f"{', '.join(repr(k) for k in self._runs)}"
            ) from None

    def keys(self) -> list:
        """The parameters of the runs, in order."""
        return list(self._runs)

    @property
    def first(self) -> R:
        """The first run."""
        if not self._runs:
            raise IndexError("runs: the collection is empty")
        return next(iter(self._runs.values()))

    def __iter__(self) -> Iterator[R]:
        return iter(self._runs.values())

    def __len__(self) -> int:
        return len(self._runs)

    def __contains__(self, value) -> bool:
        return value in self._runs

    def __add__(self, other: "Runs[R]") -> "Runs[R]":
        """The runs of both (keys must differ), ``self``'s first."""
        if not isinstance(other, Runs) or other.key != self.key:
            return NotImplemented
        return Runs(self.key, [*self, *other])

    def __repr__(self) -> str:
        return f"Runs({self.key}={self.keys()})"


def jsonable(x, leave_out=()):
    """``x`` for a JSON file: a :class:`Measured` as {value, stderr}; an object with a
    ``to_dict`` method as that; another dataclass as its fields in order, without the names in
    ``leave_out`` (the bulky ones: datasets, solutions, arrays); dicts, lists and tuples item by
    item (tuples as lists); numpy scalars as Python numbers; anything else as it is."""
    if isinstance(x, Measured):
        return {"value": x.value, "stderr": x.stderr}
    if hasattr(x, "to_dict"):
        return x.to_dict()
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return fields_dict(x, leave_out)
    if isinstance(x, dict):
        return {k: jsonable(y, leave_out) for k, y in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(y, leave_out) for y in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x


def fields_dict(obj, leave_out=()) -> dict:
    """The fields of the dataclass instance ``obj`` in order, each :func:`jsonable`, without
    the names in ``leave_out``: what a result's ``to_dict`` starts from."""
    return {
        f.name: jsonable(getattr(obj, f.name), leave_out)
        for f in dataclasses.fields(obj)
        if f.name not in leave_out
    }


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def axes(ax=None, figsize=(5.5, 4.0)):
    """``ax``, or the axes of a new figure of ``figsize`` (inches) when None: what every
    panel method of the analyses draws on (it returns the Axes)."""
    if ax is None:
        _, ax = pyplot().subplots(figsize=figsize)
    return ax


def finish_figure(fig, path):
    """Lay out ``fig``; save it to ``path`` and close it, or return it when ``path`` is None
    (the report saves it in its own formats)."""
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=130)
    pyplot().close(fig)
    return None
