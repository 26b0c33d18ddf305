"""The onsets of the inhomogeneous cooling state in an EDMD ensemble (run with
``structure``) and whether its structures dissolve again.

* :func:`crossover` (:class:`Crossover`): the first time a collective variable reaches a
  stated factor, per ensemble member (:func:`crossing`), with 𝒩_c and 𝒯_c = T0/T there and
  their standard errors over the members; the project's two onsets, :func:`shear_onset`
  (:data:`SHEAR_ONSET`: vortices) and :func:`density_onset` (:data:`DENSITY_ONSET`:
  clusters); :func:`log_ratio` compares the 𝒯_c of two ensembles.
* :func:`transient` (:class:`Transient`): the rise and fall of a clustering indicator, and
  whether a member's structures dissolve for good.

Layer 4 (analysis): imports the layers below (foundation, theory).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granulargas import checks
from granulargas.analysis.common import Measured, across_members, member_values
from granulargas.theory import dense


def grid_index(ds, edge: float) -> int:
    """The index on ``ds``'s ``grid`` of the cells whose edge (``cell_edge``, σ) is nearest
    ``edge`` (σ)."""
    return int(np.argmin(np.abs(ds.cell_edge.values - edge)))


def _measured(vals) -> Measured:
    """The mean of ``vals`` over the members with its standard error (NaN with fewer than
    two; the mean NaN with none)."""
    if len(vals) >= 2:
        return across_members(vals)
    return Measured(vals[0] if vals else math.nan, math.nan, len(vals))


# -- the crossover ----------------------------------------------------------------------------


@dataclass
class Crossover:
    """The crossover of an ensemble: the time ``t`` (τ_c(0)), the collisions per particle
    ``collisions`` 𝒩_c and the temperature-based time ``tau_T`` 𝒯_c = T0/T at which
    ``variable`` first reaches ``factor`` (× its value at t = 0 when ``relative``), each a
    mean over the members that crossed with its standard error; ``crossed``: how many did,
    of ``members``."""

    variable: str
    factor: float
    relative: bool
    t: Measured
    collisions: Measured
    tau_T: Measured
    crossed: int
    members: int
    per_member: dict
    #: the mean of ln 𝒯_c over the members (𝒯 spans decades: its geometric mean and the
    #: factor e^{±stderr} describe it better than the arithmetic mean)
    ln_tau_T: Measured | None = None

    def to_dict(self) -> dict:
        out = {"variable": self.variable, "factor": self.factor, "relative": self.relative,
               "crossed": self.crossed, "members": self.members}  # fmt: skip
        for k in ("t", "collisions", "tau_T", "ln_tau_T"):
            m = getattr(self, k)
            out[k], out[f"{k}_stderr"] = m.value, m.stderr
        return out


def crossing(t, y, level) -> float:
    """The first time where the series ``y`` (on the times ``t``) reaches ``level``: the
    crossing of the segment between the last time below and the first at or above, linear
    in ln y against t; NaN if it never does (or is there at the first time: 0 is returned
    then only if ``t[0]`` is the crossing)."""
    t = checks.array("t", t, min_value=None, ndim=1)
    y = np.asarray(y, dtype=float)
    level = checks.scalar("level", level, low=0.0, low_open=True)
    above = np.flatnonzero(y >= level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    if not (y0 > 0 and y1 > 0):
        return float(t[i])
    f = (math.log(level) - math.log(y0)) / (math.log(y1) - math.log(y0))
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def crossover(ds, variable: str = "e_transverse", factor: float = 10.0, *, shell: int = 1,
              reference=1.0) -> Crossover:  # fmt: skip
    """The crossover of an EDMD ensemble ``ds`` (with ``structure``): per member, the first
    time at which ``variable`` (on the shell |n|² = ``shell`` for shell variables) reaches
    ``factor`` × ``reference`` (a number, or ``"initial"``: the member's value at the first
    time); 𝒩_c and 𝒯_c = 1/u at that time by linear interpolation of 𝒩 and ln u in t. The
    project's definitions (:data:`SHEAR_ONSET`, :data:`DENSITY_ONSET`): the transverse flow
    energy at the smallest wave number reaches 10 times equipartition (the default), and
    S(2π/L) reaches 10 times Carnahan–Starling's S(0)."""
    factor = checks.scalar("factor", factor, low=1.0, low_open=True)
    relative = isinstance(reference, str)
    if relative:
        checks.choice("reference", reference, ("initial",))
    else:
        reference = checks.scalar("reference", reference, low=0.0, low_open=True)
    if variable not in ds:
        raise ValueError(f"variable {variable!r} is not in the dataset (run with structure)")
    x = member_values(ds, variable)
    if "shell" in ds[variable].dims:
        n2 = ds.n2.values
        if shell not in n2:
            raise ValueError(f"shell = {shell} is out of range; allowed: one of {list(n2)}")
        x = x[..., int(np.flatnonzero(n2 == shell)[0])]
    elif x.ndim != 2:
        raise ValueError(f"variable {variable!r} must be on (t,) or (t, shell)")
    t = ds.t.values
    coll = member_values(ds, "collisions_per_particle")
    lnu = np.log(member_values(ds, "u"))
    tc, nc, tt = [], [], []
    for m in range(x.shape[0]):
        level = factor * (x[m, 0] if relative else reference)
        tm = crossing(t, x[m], level)
        if math.isnan(tm):
            continue
        tc.append(tm)
        nc.append(float(np.interp(tm, t, coll[m])))
        tt.append(float(math.exp(-np.interp(tm, t, lnu[m]))))

    return Crossover(
        variable=variable, factor=factor, relative=relative, t=_measured(tc),
        collisions=_measured(nc), tau_T=_measured(tt), crossed=len(tc), members=x.shape[0],
        per_member={"t": tc, "collisions": nc, "tau_T": tt},
        ln_tau_T=_measured([math.log(x) for x in tt]),
    )  # fmt: skip


#: The onset of the shear instability: E_⊥ at the smallest wave number reaches 10 times
#: equipartition (its homogeneous value is of order 1; the linear growth is exponential in 𝒩).
SHEAR_ONSET = {"variable": "e_transverse", "factor": 10.0, "shell": 1}
#: The onset of clustering: S(2π/L) reaches 10 times Carnahan–Starling's S(0) (the value of a
#: homogeneous fluid at k → 0).
DENSITY_ONSET = {"variable": "s_k", "factor": 10.0, "shell": 1}


def density_onset(ds) -> Crossover:
    """:data:`DENSITY_ONSET` of an EDMD ensemble (the reference S_CS(0) at its φ)."""
    s0 = dense.s0_carnahan_starling(float(ds.attrs["packing_fraction"]))
    return crossover(ds, **DENSITY_ONSET, reference=s0)


def shear_onset(ds) -> Crossover:
    """:data:`SHEAR_ONSET` of an EDMD ensemble."""
    return crossover(ds, **SHEAR_ONSET)


# -- the dissolution --------------------------------------------------------------------------


@dataclass
class Transient:
    """The rise and fall of a clustering indicator over an ensemble: per member the time of
    its maximum and the time from which its excess over the initial value stays at or below
    ``fraction`` of the excess at the maximum to the end of the run, over at least the last
    two output times (NaN if there is none: a fall that rises again is no dissolution).
    ``peak``, ``t_peak``, ``t_end``, ``collisions_end``, ``tau_T_end``: means with standard
    errors over the members (``t_end`` … over those that fell, ``fell`` of ``members``)."""

    variable: str
    fraction: float
    peak: Measured
    t_peak: Measured
    t_end: Measured
    collisions_end: Measured
    tau_T_end: Measured
    fell: int
    members: int
    #: members whose peak reached ``level`` (the others formed no structure to dissolve)
    formed: int = 0
    level: float = 0.0


def transient(ds, variable: str = "density_variance_grid", *, grid_edge: float = 4.0,
              shell: int = 1, fraction: float = 0.5, level: float = 0.0) -> Transient:  # fmt: skip
    """Whether the structures dissolve again (:class:`Transient`) in ``variable``: a grid
    variable on the grid whose cell edge is nearest ``grid_edge`` (σ), or a shell variable on
    the shell |n|² = ``shell``. The maximum is taken after a running median of three times
    (one noisy point makes no peak); only members whose maximum reaches ``level`` formed a
    structure, and only they can dissolve it. A member dissolved it where the (smoothed)
    excess has fallen to ``fraction`` of the peak's and stays there for the rest of the run
    (its last two output times at least): the first fall is not counted if the excess rises
    above it again."""
    level = checks.scalar("level", level, low=0.0)
    fraction = checks.scalar("fraction", fraction, low=0.0, high=1.0, low_open=True,
                             high_open=True)  # fmt: skip
    if variable not in ds:
        raise ValueError(f"variable {variable!r} is not in the dataset (run with structure)")
    x = member_values(ds, variable)
    dims = ds[variable].dims
    if "grid" in dims:
        x = x[..., grid_index(ds, grid_edge)]
    elif "shell" in dims:
        n2 = ds.n2.values
        if shell not in n2:
            raise ValueError(f"shell = {shell} is out of range; allowed: one of {list(n2)}")
        x = x[..., int(np.flatnonzero(n2 == shell)[0])]
    t = ds.t.values
    coll = member_values(ds, "collisions_per_particle")
    lnu = np.log(member_values(ds, "u"))
    peaks, tp, te, ne, tte = [], [], [], [], []
    formed = 0
    for m in range(x.shape[0]):
        y = np.asarray(x[m], dtype=float)
        smooth = y.copy()
        smooth[1:-1] = np.median(np.stack([y[:-2], y[1:-1], y[2:]]), axis=0)
        i = int(np.argmax(smooth))
        excess = smooth[i] - smooth[0]
        peaks.append(float(smooth[i]))
        tp.append(float(t[i]))
        if smooth[i] < level or not excess > 0:
            continue
        formed += 1
        # the dissolved stretch: from after the last time above the threshold to the end
        above = np.flatnonzero(smooth[i:] - smooth[0] > fraction * excess)
        k = i + int(above[-1]) + 1
        if k <= len(smooth) - 2:
            te.append(float(t[k]))
            ne.append(float(coll[m, k]))
            tte.append(float(math.exp(-lnu[m, k])))

    return Transient(
        variable=variable, fraction=fraction, peak=_measured(peaks), t_peak=_measured(tp),
        t_end=_measured(te), collisions_end=_measured(ne), tau_T_end=_measured(tte),
        fell=len(te), members=x.shape[0], formed=formed, level=level,
    )  # fmt: skip


def log_ratio(a: Crossover, b: Crossover) -> Measured:
    """ln(𝒯_c of ``a`` / 𝒯_c of ``b``) of two independent ensembles, from their means of
    ln 𝒯_c, with the standard errors in quadrature (the runs: the fewer that crossed)."""
    return Measured(
        a.ln_tau_T.value - b.ln_tau_T.value,
        math.hypot(a.ln_tau_T.stderr, b.ln_tau_T.stderr),
        min(a.crossed, b.crossed),
    )
