"""Memory effects of a driven granular gas in DSMC, beside the kinetic theory of
:mod:`granulargas.analysis.memory`: the Mpemba crossing and the Kovacs hump.

Units as everywhere: m = 1, T0 = 1, u = T/T0, time in τ_c(0), a drive's noise ξ0² in
(T0/m)/τ_c(0) and its friction γ in 1/τ_c(0).

The Mpemba crossing (:func:`mpemba_run`, :func:`mpemba_crossing`)
-----------------------------------------------------------------
Two DSMC ensembles, A (hot) and B (cold), each member sampled from the Sonine state
(u, a2) of its gas (:class:`granulargas.engines.initial.Sonine`), relax under one drive. The
crossing time is the first sign change of the ensemble-mean u_A − u_B after t = 0, linearly
interpolated between the two output times around it; its error is the standard deviation of
the same over bootstrap resamples of the members (A's and B's resampled independently), with
the fraction of resamples that cross. The theory's crossing is :func:`memory.mpemba` of the
same initial states, at Sonine orders 2 and 3.

The Kovacs hump (:func:`kovacs_run`, :func:`kovacs_hump`)
---------------------------------------------------------
Per member: from the Sonine state of the theory's steady state of ``drive_0`` (order 2), a
DSMC run at ``drive_0`` relaxes for ``t_relax`` and is then averaged over ``t_average``
(``points`` snapshots): u_st0 of the member. The target is u_st2 = u_st0 · r, r the theory's
ratio u_st2/u_st0 (exact for a constant ε under white noise: T_st ∝ (ξ0²)^{2/3}, whatever the
shape, so the DSMC's own steady temperature is the target, not the truncated theory's). Every
member then continues, from its last velocities
(:class:`~granulargas.engines.initial.FinalState`), at ``drive_1``, all in step, until the
ensemble mean of u/u_st2 reaches 1 (a secant search on the mean; its last residual is
recorded), and then at ``drive_2``, observed at ``times`` after the switch. The hump is
(u − u_st2)/u_st2 per member, then mean and standard error across members.
Its measure is its mean over the window [t_h/2, 2 t_h] around
the theory's hump time t_h (a window average: the per-member noise of u, ~(2/(3N))^{1/2}, is
larger than the hump of ~1e-3 at ε = 0.3), against the theory's mean over the same times;
the extremum of the ensemble mean is given too (biased away from zero by the noise).

Layer 4 (analysis): imports the foundation, the mechanics, the engines and the theory.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from granulargas import checks, forcing, io
from granulargas.analysis import memory
from granulargas.analysis.common import axes
from granulargas.engines import driver, dsmc, initial
from granulargas.theory import kinetics

#: The Sonine orders of the theory the DSMC is compared with.
ORDERS = (2, 3)
#: Secant steps of the Kovacs switch; it stops once |⟨u⟩/u_st2 − 1| < :data:`SWITCH_RTOL`.
SWITCH_STEPS = 12
#: The residual |⟨u⟩/u_st2 − 1| at which the Kovacs switch stops its secant search.
SWITCH_RTOL = 1e-6


def _state(name, value) -> tuple[float, float]:
    u, a2 = value
    return (checks.scalar(f"{name}[0] (u)", u, low=0.0, low_open=True),
            checks.scalar(f"{name}[1] (a2)", a2, low=-1.0, high=1.0))  # fmt: skip


def _ensemble(law, drive, state, times, n, ensemble, seed, threads) -> dict:
    ds = dsmc.simulate(n, law, times, seed=seed, ensemble=ensemble, drive=drive,
                       initial=initial.Sonine(state[1], 0.0, u=state[0]), threads=threads,
                       progress=False)  # fmt: skip
    return {k: ds[f"{k}_member"].values for k in ("u", "a2")}


def mpemba_run(law, drive, hot, cold, times, n: int, ensemble: int, seed: int = 0,
               threads=None):  # fmt: skip
    """The DSMC of the Mpemba protocol: ``ensemble`` members of ``n`` particles each from the
    Sonine states ``hot`` and ``cold`` = (u [T0], a2), under ``drive``, observed at ``times``
    [τ_c(0)] (from 0). Returns an ``xarray.Dataset`` on (member, t): ``u_hot``, ``u_cold``
    [T0], ``a2_hot``, ``a2_cold``; attributes: the states, n, ensemble, seed, the law and
    drive (JSON) and provenance."""
    import xarray as xr

    d = forcing.as_drive(drive)
    xa, xb = _state("hot", hot), _state("cold", cold)
    t = kinetics.time_grid(times)
    a = _ensemble(law, d, xa, t, n, ensemble, seed, threads)
    b = _ensemble(law, d, xb, t, n, ensemble, seed + 1, threads)
    dims = ("member", "t")
    data = {f"{k}_{g}": (dims, v[k], {"units": "T0" if k == "u" else "1"})
            for g, v in (("hot", a), ("cold", b)) for k in ("u", "a2")}  # fmt: skip
    attrs = {"hot": list(xa), "cold": list(xb), "n": int(n), "ensemble": int(ensemble),
             "seed": int(seed), "law": json.dumps(law.to_dict()), "drive": json.dumps(d.to_dict()),
             **io.provenance()}  # fmt: skip
    return xr.Dataset(data, coords={"t": ("t", t, {"units": "tau_c(0)"})}, attrs=attrs)


def first_crossing(t, diff) -> float:
    """The first sign change of ``diff`` (1-D, on ``t`` [τ_c(0)]) after its first entry,
    linearly interpolated [τ_c(0)]; nan where it keeps the first entry's sign."""
    d = np.asarray(diff, dtype=float)
    s0 = np.sign(d[0])
    bad = np.flatnonzero(np.sign(d[1:]) != s0)
    if s0 == 0.0 or bad.size == 0:
        return math.nan
    j = int(bad[0]) + 1
    return float(t[j - 1] + (t[j] - t[j - 1]) * d[j - 1] / (d[j - 1] - d[j]))


@dataclass(frozen=True, eq=False)
class MpembaDSMC:
    """The Mpemba crossing in DSMC against the theory (:func:`mpemba_crossing`). Times in
    τ_c(0), u in T0."""

    #: the crossing of the ensemble means, its bootstrap standard error, and the fraction of
    #: bootstrap resamples that cross
    t_dsmc: float
    t_dsmc_stderr: float
    crossed_fraction: float
    #: the theory (:class:`granulargas.analysis.memory.MpembaResult`) by Sonine order
    theory: dict = field(repr=False)
    #: the DSMC (:func:`mpemba_run`)
    dataset: object = field(repr=False)

    def t_theory(self, order: int) -> float:
        """The theory's first crossing at ``order`` [τ_c(0)] (nan where none)."""
        return self.theory[order].crossing_time

    def z(self, order: int) -> float:
        """(t_dsmc − t_theory)/stderr."""
        return (self.t_dsmc - self.t_theory(order)) / self.t_dsmc_stderr

    def plot(self, ax=None):
        """u_A − u_B against t: DSMC means with standard errors (points) and the theory of
        each order (lines), the crossings marked. Returns the Axes."""
        ax = axes(ax)
        ds = self.dataset
        t = ds.t.values
        d = ds.u_hot.values - ds.u_cold.values
        m = d.shape[0]
        err = np.hypot(ds.u_hot.values.std(axis=0, ddof=1), ds.u_cold.values.std(axis=0, ddof=1))
        ax.errorbar(t, d.mean(axis=0), yerr=err / math.sqrt(m), fmt="o", ms=3, color="k",
                    label="DSMC")  # fmt: skip
        for k, (order, r) in enumerate(sorted(self.theory.items())):
            keep = r.t <= t[-1]
            ax.plot(r.t[keep], (r.u_hot - r.u_cold)[keep], ("-", "--")[k % 2],
                    label=f"theory, order {order}")  # fmt: skip
        ax.errorbar([self.t_dsmc], [0.0], xerr=[self.t_dsmc_stderr], fmt="s", color="C3",
                    ms=5, label="DSMC crossing")  # fmt: skip
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_xlabel("t / τ_c(0)")
        ax.set_ylabel("u_A − u_B")
        ax.legend(fontsize=7, frameon=False)
        return ax


def mpemba_crossing(ds, law, drive, resamples: int = 400, seed: int = 0) -> MpembaDSMC:
    """The crossing of a :func:`mpemba_run` Dataset ``ds`` (module docstring), with its
    ``resamples`` bootstrap resamples (generator ``seed``), against :func:`memory.mpemba` of
    orders :data:`ORDERS` (its time grid: 0 and 400 points to 5 times the Dataset's last
    time)."""
    d = forcing.as_drive(drive)
    t = ds.t.values
    ua, ub = ds.u_hot.values, ds.u_cold.values
    tc = first_crossing(t, ua.mean(axis=0) - ub.mean(axis=0))
    rng = np.random.default_rng(seed)
    m = ua.shape[0]
    boot = np.array([first_crossing(t, ua[rng.integers(0, m, m)].mean(axis=0)
                                    - ub[rng.integers(0, m, m)].mean(axis=0))
                     for _ in range(checks.integer("resamples", resamples, low=10))])  # fmt: skip
    ok = np.isfinite(boot)
    grid = np.concatenate([[0.0], np.linspace(t[-1] / 400, 5.0 * t[-1], 400)])
    # (a netCDF file keeps the states as arrays, or as a string of a JSON list)
    hot, cold = (tuple(float(x) for x in np.ravel(json.loads(v) if isinstance(v, str) else v))
                 for v in (ds.attrs["hot"], ds.attrs["cold"]))  # fmt: skip
    theory = {k: memory.mpemba(law, d, hot, cold, grid, order=k) for k in ORDERS}
    return MpembaDSMC(
        t_dsmc=tc,
        t_dsmc_stderr=float(boot[ok].std(ddof=1)) if ok.sum() > 1 else math.nan,
        crossed_fraction=float(ok.mean()),
        theory=theory,
        dataset=ds,
    )


def _switch(sims, target, t_guess) -> tuple[float, float]:
    """Advance every simulation of ``sims`` in step until the mean of u/``target`` (per
    member) reaches 1 by a secant search from ``t_guess``; (the switch time, the last
    residual ⟨u/target⟩ − 1)."""

    def residual():
        return float(np.mean([s.u / g for s, g in zip(sims, target, strict=True)]) - 1.0)

    t0 = sims[0].t
    r0 = residual()
    t1 = t0 + 0.9 * t_guess
    for s in sims:
        s.advance(t1)
    r1 = residual()
    for _ in range(SWITCH_STEPS):
        if abs(r1) < SWITCH_RTOL or r1 * r0 < 0.0:
            break
        slope = (r1 - r0) / (t1 - t0)
        step = -r1 / slope if slope != 0.0 else 0.0
        nxt = t1 + max(step, 0.0)
        if not nxt > t1:
            break
        for s in sims:
            s.advance(nxt)
        t0, r0, t1, r1 = t1, r1, nxt, residual()
    return t1, r1


def kovacs_run(law, drive_0, drive_1, drive_2, times, n: int, ensemble: int, seed: int = 0,
               t_relax: float = 5.0, t_average: float = 10.0, points: int = 20,
               threads=None):  # fmt: skip
    """The DSMC of the Kovacs protocol (module docstring): ``ensemble`` members of ``n``
    particles; ``times`` [τ_c(0)] after the switch to ``drive_2`` (> 0). Returns an
    ``xarray.Dataset``: ``u`` on (member, t) [T0] after the switch, ``u_st0`` and ``u_st2``
    on member [T0]; attributes: ``t_wait`` (the time at ``drive_1`` [τ_c(0)]), ``residual``
    (⟨u/u_st2⟩ − 1 at the switch), ``ratio`` (the theory's u_st2/u_st0), the sizes, the
    drives (JSON) and provenance."""
    import xarray as xr

    d0, d1, d2 = (forcing.as_drive(x) for x in (drive_0, drive_1, drive_2))
    theory = memory.kovacs(law, d0, d1, d2, order=2)
    s0, ratio = theory.steady_0, theory.steady_2.u / theory.steady_0.u
    t_after = checks.array("times", times, ndim=1, min_value=0.0)
    n = checks.integer("n", n, low=2)
    ensemble = checks.integer("ensemble", ensemble, low=2)
    window = np.linspace(t_relax, t_relax + t_average, points + 1)
    stage0 = initial.Sonine(s0.a2, 0.0, u=s0.u)
    sims, u_st0 = [], []
    for m in range(ensemble):
        sim = dsmc.Simulation(n, law, driver.member_seed(seed, m), drive=d0, initial=stage0,
                              threads=threads)  # fmt: skip
        us = []
        for tk in window:
            sim.advance(tk)
            us.append(sim.u)
        u_st0.append(float(np.mean(us)))
        sims.append(
            dsmc.Simulation(
                n,
                law,
                driver.member_seed(seed + 1, m),
                drive=d1,
                initial=initial.FinalState.of(sim),
                threads=threads,
            )
        )
    target = np.array(u_st0) * ratio
    t_wait, residual = _switch(sims, target, theory.t_wait)
    u = np.empty((ensemble, t_after.size))
    for m, sim in enumerate(sims):
        after = dsmc.Simulation(n, law, driver.member_seed(seed + 2, m), drive=d2,
                                initial=initial.FinalState.of(sim), threads=threads)  # fmt: skip
        for k, tk in enumerate(t_after):
            after.advance(tk)
            u[m, k] = after.u
    attrs = {"t_wait": t_wait, "residual": residual, "ratio": ratio, "n": n,
             "ensemble": ensemble, "seed": int(seed), "t_relax": float(t_relax),
             "t_average": float(t_average), "law": json.dumps(law.to_dict()),
             **{f"drive_{k}": json.dumps(x.to_dict()) for k, x in enumerate((d0, d1, d2))},
             **io.provenance()}  # fmt: skip
    return xr.Dataset(
        {"u": (("member", "t"), u, {"units": "T0", "long_name": "u after the switch"}),
         "u_st0": ("member", np.array(u_st0), {"units": "T0"}),
         "u_st2": ("member", target, {"units": "T0"})},
        coords={"t": ("t", t_after, {"units": "tau_c(0)", "long_name": "t - t_w"})},
        attrs=attrs,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class KovacsDSMC:
    """The Kovacs hump in DSMC against the theory (:func:`kovacs_hump`); heights are relative,
    (u − u_st2)/u_st2, times after the switch in τ_c(0)."""

    #: the window [τ_c(0)] and the hump's mean over it: DSMC (mean, standard error) and theory
    window: tuple
    window_dsmc: float
    window_stderr: float
    window_theory: float
    #: the extremum of the DSMC ensemble mean (its value, standard error and time)
    peak_dsmc: float
    peak_stderr: float
    peak_time: float
    #: the theory (:class:`granulargas.analysis.memory.KovacsResult`, order 2)
    theory: object = field(repr=False)
    #: the DSMC (:func:`kovacs_run`)
    dataset: object = field(repr=False)

    @property
    def z(self) -> float:
        """(window_dsmc − window_theory)/window_stderr."""
        return (self.window_dsmc - self.window_theory) / self.window_stderr

    @property
    def resolved(self) -> float:
        """The DSMC window mean in its standard errors (its distance from no hump)."""
        return self.window_dsmc / self.window_stderr

    def relative(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, standard error) of (u − u_st2)/u_st2 across the members, on the Dataset's t."""
        ds = self.dataset
        rel = ds.u.values / ds.u_st2.values[:, None] - 1.0
        return rel.mean(axis=0), rel.std(axis=0, ddof=1) / math.sqrt(rel.shape[0])

    def plot(self, ax=None):
        """(u − u_st2)/u_st2 after the switch (log time): DSMC with standard errors, the
        theory (line), the window shaded. Returns the Axes."""
        ax = axes(ax)
        t = self.dataset.t.values
        mean, err = self.relative()
        ax.errorbar(t, mean, yerr=err, fmt="o", ms=3, color="k", label="DSMC")
        th = self.theory
        keep = (th.t > 0) & (th.t <= t[-1])
        ax.plot(th.t[keep], th.u[keep] / th.steady_2.u - 1.0, "-", label="theory, order 2")
        ax.axvspan(*self.window, color="0.85", lw=0)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel("t − t_w / τ_c(0)")
        ax.set_ylabel("(T − T_st2)/T_st2")
        ax.legend(fontsize=7, frameon=False)
        return ax


def kovacs_hump(ds, law, drive_0, drive_1, drive_2) -> KovacsDSMC:
    """The hump of a :func:`kovacs_run` Dataset ``ds`` against :func:`memory.kovacs` (order 2)
    on the same times (module docstring)."""
    d0, d1, d2 = (forcing.as_drive(x) for x in (drive_0, drive_1, drive_2))
    t = ds.t.values
    th = memory.kovacs(law, d0, d1, d2, np.concatenate([[0.0], t[t > 0]]), order=2)
    lo, hi = 0.5 * th.time, 2.0 * th.time
    keep = (t >= lo) & (t <= hi)
    if keep.sum() < 2:
        raise ValueError(f"times: fewer than 2 in the window [{lo:g}, {hi:g}] τ_c(0)")
    rel = ds.u.values / ds.u_st2.values[:, None] - 1.0
    per = rel[:, keep].mean(axis=1)
    rel_th = np.interp(t, th.t, th.u / th.steady_2.u - 1.0)
    mean = rel.mean(axis=0)
    err = rel.std(axis=0, ddof=1) / math.sqrt(rel.shape[0])
    i = int(np.argmax(np.abs(mean) * (t > 0)))
    return KovacsDSMC(
        window=(float(lo), float(hi)),
        window_dsmc=float(per.mean()),
        window_stderr=float(per.std(ddof=1) / math.sqrt(per.size)),
        window_theory=float(rel_th[keep].mean()),
        peak_dsmc=float(mean[i]),
        peak_stderr=float(err[i]),
        peak_time=float(t[i]),
        theory=th,
        dataset=ds,
    )


__all__ = [
    "ORDERS",
    "KovacsDSMC",
    "MpembaDSMC",
    "first_crossing",
    "kovacs_hump",
    "kovacs_run",
    "mpemba_crossing",
    "mpemba_run",
]
