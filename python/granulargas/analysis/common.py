"""Statistics across the members of an ensemble, shared by the DSMC and EDMD analyses.

A measured number is the mean over independent ensemble members with the standard error of
that mean (:class:`Measured`, :func:`across_members`); never from correlated snapshots of one
run. Windows in time (:func:`window`), ratios (:func:`ratio_series`, :func:`ratio`,
:func:`ratio_of_means`), straight-line fits per member (:func:`fit_slopes`), the time of Haff's
law at a number of collisions (:func:`haff_time`), and the figure helpers
(:func:`pyplot`, :func:`finish_figure`).

Layer 4 (analysis): imports only the foundation.
"""

import math
from dataclasses import dataclass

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


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish_figure(fig, path):
    """Lay out ``fig``; save it to ``path`` and close it, or return it when ``path`` is None
    (the report saves it in its own formats)."""
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=130)
    pyplot().close(fig)
    return None
