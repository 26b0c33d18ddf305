"""Any restitution law: DSMC against the kinetic theory, as functions of the number of
collisions per particle 𝒩.

:func:`compare` runs an ensemble (or takes one) and returns a :class:`LawComparison`: the
measured u = T/T0 and a2 at common values of 𝒩, with their standard errors over the members,
beside the theory of Sonine order 2 and of a higher order at the same 𝒩, and z per point.
Comparing at equal 𝒩 rather than equal t takes out the time scale (the collision frequency,
which the Sonine truncation also shifts) and compares the state the gas has reached after the
same number of collisions.

Per member, ln u and a2 are interpolated linearly in 𝒩 onto the grid (the members' 𝒩 at a
given t differ by a fraction of a per cent), then averaged; the standard error is that of the
members' mean. The theory's u(𝒩), a2(𝒩) are interpolated from its dense solution.

Layer 4 (analysis): imports the layers below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granulargas import checks, models
from granulargas.analysis.common import Measured, across_members, member_values, z_limit
from granulargas.engines import driver, dsmc
from granulargas.theory import kinetics

#: An illustrative table of the kind drop tests give (not a measurement): ε falls from elastic
#: at low speed to 0.6 at five thermal speeds; the report and ``validate laws`` run it.
MEASURED_STYLE = models.Tabulated(
    [0.0, 0.1, 0.3, 0.6, 1.0, 1.5, 2.5, 5.0], [1.0, 0.99, 0.95, 0.88, 0.8, 0.73, 0.66, 0.6]
)

#: Points of the theory's dense solution per decade of t (its 𝒩 grid for interpolation).
DENSE_PER_DECADE = 60


def time_for_collisions(law, collisions: float, *, order: int = 2) -> float:
    """The time (τ_c(0)) at which the kinetic theory of ``order`` reaches ``collisions`` per
    particle, by interpolation of its dense solution in ln t."""
    coll = checks.scalar("collisions", collisions, low=0.0, low_open=True)
    t = np.concatenate([[0.0], np.logspace(-3, math.log10(kinetics.T_MAX), 33 * 60)])
    sol = kinetics.solve(law, t, order=order)
    n = sol.collisions_per_particle
    if n[-1] < coll:
        raise ValueError(
            f"collisions = {coll:g} is out of range: the homogeneous gas has {n[-1]:.4g} per "
            f"particle by t = {kinetics.T_MAX:g}"
        )
    i = int(np.searchsorted(n, coll))
    lo, hi = math.log(t[max(i - 1, 1)]), math.log(t[i])
    frac = (coll - n[i - 1]) / (n[i] - n[i - 1])
    return float(math.exp(lo + frac * (hi - lo)))


@dataclass
class LawComparison:
    """DSMC of one law against the kinetic theory at common 𝒩 (all arrays shape (k,),
    float64): ``collisions`` 𝒩; ``u``, ``u_stderr``, ``a2``, ``a2_stderr`` measured;
    ``u_theory``, ``a2_theory`` per Sonine order (dict order → array); ``z_u``, ``z_a2`` per
    order; ``z_limit`` the tolerance for all points at once (Student's t with a Bonferroni
    correction, :func:`granulargas.analysis.common.z_limit`)."""

    law: models.RestitutionLaw
    dataset: object = field(repr=False)
    solutions: dict = field(repr=False)
    collisions: np.ndarray
    u: np.ndarray
    u_stderr: np.ndarray
    a2: np.ndarray
    a2_stderr: np.ndarray
    u_theory: dict
    a2_theory: dict
    z_u: dict
    z_a2: dict
    z_limit: float
    runs: int

    def worst(self, order: int) -> dict:
        """The largest |z| of u and of a2 against the theory of ``order``, where they are."""
        out = {}
        for name, z in (("u", self.z_u[order]), ("a2", self.z_a2[order])):
            i = int(np.nanargmax(np.abs(z)))
            out[name] = {"z": float(z[i]), "collisions": float(self.collisions[i])}
        return out

    def agrees(self, order: int, upto: float | None = None) -> bool:
        """Whether u and a2 agree with the theory of ``order`` within :attr:`z_limit` at every
        point (up to 𝒩 = ``upto``)."""
        keep = slice(None) if upto is None else self.collisions <= upto
        return bool(
            np.all(np.abs(self.z_u[order][keep]) <= self.z_limit)
            and np.all(np.abs(self.z_a2[order][keep]) <= self.z_limit)
        )

    def a2_at(self, collisions: float) -> Measured:
        """The measured a2 at the grid point nearest ``collisions``."""
        i = int(np.argmin(np.abs(self.collisions - collisions)))
        return Measured(float(self.a2[i]), float(self.a2_stderr[i]), self.runs)

    def plot(self, ax=None, quantity: str = "a2"):
        """``quantity`` ("u" or "a2") against 𝒩, DSMC with its error bars and each order of
        the theory; returns the Axes."""
        checks.choice("quantity", quantity, ("u", "a2"))
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(5, 3.6))
        y, err = (self.u, self.u_stderr) if quantity == "u" else (self.a2, self.a2_stderr)
        theory = self.u_theory if quantity == "u" else self.a2_theory
        ax.errorbar(self.collisions, y, yerr=err, fmt="o", ms=3, color="k", label="DSMC")
        styles = ("-", "--", ":", "-.")
        for k, (order, values) in enumerate(sorted(theory.items())):
            ax.plot(self.collisions, values, styles[k % 4], label=f"theory, order {order}")
        ax.set_xlabel(r"collisions per particle $\mathcal{N}$")
        ax.set_ylabel("u = T/T0" if quantity == "u" else "a2")
        if quantity == "u":
            ax.set_yscale("log")
        ax.legend(frameon=False)
        return ax


def _on_grid(coll_m, values_m, grid, log=False):
    """Each member's values interpolated in 𝒩 onto ``grid`` (members × grid)."""
    out = np.empty((coll_m.shape[0], grid.size))
    for m in range(coll_m.shape[0]):
        y = np.log(values_m[m]) if log else values_m[m]
        out[m] = np.interp(grid, coll_m[m], y)
    return np.exp(out) if log else out


def against_theory(law, ds, *, orders=(2, 3), points: int | None = None) -> LawComparison:
    """The comparison of a DSMC result ``ds`` of ``law`` (ensemble >= 2) with the kinetic
    theory of each of ``orders``, on the grid of the members' mean 𝒩 at the output times
    after t = 0 (or ``points`` evenly spaced values of 𝒩 up to the smallest final 𝒩)."""
    models.check_law("law", law)
    coll_m = member_values(ds, "collisions_per_particle")
    if coll_m.shape[0] < 2:
        raise ValueError("ds must hold an ensemble of at least 2 members (ensemble >= 2)")
    u_m = member_values(ds, "u")
    a2_m = member_values(ds, "a2")
    top = float(coll_m[:, -1].min())
    if points is None:
        grid = coll_m.mean(axis=0)[1:]
        grid = grid[grid <= top]
    else:
        grid = np.linspace(top / points, top, checks.integer("points", points, low=2))
    u_g = _on_grid(coll_m, u_m, grid, log=True)
    a2_g = _on_grid(coll_m, a2_m, grid)
    u = [across_members(u_g[:, k]) for k in range(grid.size)]
    a2 = [across_members(a2_g[:, k]) for k in range(grid.size)]
    t_max = float(ds.t.values[-1])
    decades = 3.0 + math.log10(2.0 * t_max)
    dense = np.concatenate(
        [[0.0], np.logspace(-3, math.log10(2.0 * t_max), int(DENSE_PER_DECADE * decades))]
    )
    solutions, u_th, a2_th, z_u, z_a2 = {}, {}, {}, {}, {}
    u_val = np.array([m.value for m in u])
    u_err = np.array([m.stderr for m in u])
    a2_val = np.array([m.value for m in a2])
    a2_err = np.array([m.stderr for m in a2])
    for order in orders:
        sol = kinetics.solve(law, dense, order=order)
        solutions[order] = sol
        n = sol.collisions_per_particle
        u_th[order] = np.exp(np.interp(grid, n, np.log(sol.u)))
        a2_th[order] = np.interp(grid, n, sol.a2)
        z_u[order] = (u_val - u_th[order]) / u_err
        z_a2[order] = (a2_val - a2_th[order]) / a2_err
    runs = int(coll_m.shape[0])
    return LawComparison(
        law=law,
        dataset=ds,
        solutions=solutions,
        collisions=grid,
        u=u_val,
        u_stderr=u_err,
        a2=a2_val,
        a2_stderr=a2_err,
        u_theory=u_th,
        a2_theory=a2_th,
        z_u=z_u,
        z_a2=z_a2,
        z_limit=z_limit(runs, points=2 * grid.size),
        runs=runs,
    )


def compare(law, *, n=100_000, ensemble=8, collisions=80.0, points=40, seed=1, orders=(2, 3),
            progress=False) -> LawComparison:  # fmt: skip
    """DSMC of ``law`` from a Maxwellian (``n`` particles, ``ensemble`` members, seed) to the
    time at which the theory reaches ``collisions`` per particle, on ``points`` log-spaced
    output times, against the kinetic theory (:func:`against_theory`)."""
    t_max = time_for_collisions(law, collisions)
    times = driver.log_times(t_max, points, t_min=min(0.05, t_max / 20))
    ds = dsmc.simulate(n, law, times, seed=seed, ensemble=ensemble, progress=progress)
    return against_theory(law, ds, orders=orders)


@dataclass
class EngineComparison:
    """EDMD against DSMC of one law at common 𝒩 (arrays shape (k,)): the measured u and a2 of
    each engine with their standard errors, and z = (EDMD − DSMC)/(σ_EDMD² + σ_DSMC²)^{1/2}."""

    law: models.RestitutionLaw
    packing_fraction: float
    collisions: np.ndarray
    edmd: dict
    dsmc: dict
    z: dict
    z_limit: float
    datasets: dict = field(repr=False)

    def agrees(self) -> bool:
        """|z| of u and a2 within :attr:`z_limit` at every point."""
        return bool(all(np.all(np.abs(z) <= self.z_limit) for z in self.z.values()))


def _measured_on(ds, grid):
    coll = member_values(ds, "collisions_per_particle")
    out = {}
    for name, log in (("u", True), ("a2", False)):
        rows = _on_grid(coll, member_values(ds, name), grid, log=log)
        m = [across_members(rows[:, k]) for k in range(grid.size)]
        out[name] = np.array([x.value for x in m])
        out[f"{name}_stderr"] = np.array([x.stderr for x in m])
    return out


def engines_agree(law, *, n_edmd=2_000, n_dsmc=20_000, ensemble=8, packing_fraction=0.01,
                  collisions=10.0, points=6, seed=1) -> EngineComparison:  # fmt: skip
    """EDMD (``n_edmd`` particles at ``packing_fraction``) and DSMC (``n_dsmc``) of ``law``,
    ``ensemble`` runs each, to the theory's time of ``collisions`` per particle, compared at
    ``points`` values of 𝒩 (at equal 𝒩 the dense gas's Enskog factor of the collision rate
    drops out; at low density its effect on the distribution is of order φ)."""
    from granulargas.engines import edmd

    t_max = time_for_collisions(law, collisions)
    times = driver.log_times(t_max, 12, t_min=t_max / 30)
    md = edmd.simulate(n_edmd, packing_fraction, law, times, seed=seed, ensemble=ensemble)
    ref = dsmc.simulate(n_dsmc, law, times, seed=seed + 1, ensemble=ensemble)
    top = min(
        member_values(md, "collisions_per_particle")[:, -1].min(),
        member_values(ref, "collisions_per_particle")[:, -1].min(),
    )
    grid = np.linspace(top / points, top, checks.integer("points", points, low=2))
    a, b = _measured_on(md, grid), _measured_on(ref, grid)
    z = {
        name: (a[name] - b[name]) / np.hypot(a[f"{name}_stderr"], b[f"{name}_stderr"])
        for name in ("u", "a2")
    }
    return EngineComparison(
        law=law,
        packing_fraction=float(packing_fraction),
        collisions=grid,
        edmd=a,
        dsmc=b,
        z=z,
        z_limit=z_limit(ensemble, points=2 * grid.size),
        datasets={"edmd": md, "dsmc": ref},
    )
