"""Memory effects, DSMC against the kinetic theory: the runs behind ``docs/validation.md``
"Memory effects: the Mpemba crossing and the Kovacs hump, theory against DSMC".

Units as everywhere: m = 1, T0 = 1, u = T/T0, time in τ_c(0), a drive's noise ξ0² in
(T0/m)/τ_c(0). Every run is one of :mod:`granulargas.analysis.memory_dsmc` (its protocols, its
bootstrap error of a crossing and its window measure of a hump), compared with
:mod:`granulargas.analysis.memory` at Sonine orders 2 and 3 (Mpemba) and 2 (Kovacs).

* Constant ε = :data:`EPSILON` under white noise, the protocols of the report's ``driven``
  part (:func:`constant_drives`, :data:`HOT`, :data:`COLD`, :data:`MPEMBA_TIMES`,
  :data:`KOVACS_TIMES`): the Mpemba crossing and the Kovacs hump.
* Viscoelastic spheres of δ = :data:`DELTA` under white noise of each of :data:`STRENGTHS`
  (ξ0²), and beside each a constant ε equal to the viscoelastic gas's ε_eff at its steady
  temperature (the constant ε of the same Maxwellian cooling, ``epsilon_effective`` of
  :class:`granulargas.theory.driven.SteadyState`), each with its own steady
  u_st (:func:`granulargas.theory.kinetics.steady_state`, order 2, quadratic): gas B starts at
  1.2 u_st with a2 = 0, gas A at 1.21 u_st with a2 = 0.5 (the protocol of ``docs/driven.md``
  "Mpemba, viscoelastic" with Δa2 = 0.5, but from a2 = 0: a Sonine initial state with a3 = 0
  needs 0 <= a2 <= 4/5, and the steady a2 is negative), observed up to
  :data:`VISCO_SPAN` times the theory's crossing of the ε_eff gas. The theory says that the
  viscoelastic gas crosses earlier; :class:`ViscoPair` gives both DSMC crossings and their
  difference with its error (the two ensembles are independent).

:func:`validation` runs all at a scale of :data:`SIZES`; :meth:`MemoryValidation.to_dict` is
``docs/validation/memory.json``.

May import every layer below (here the foundation, the mechanics' forcing and laws and the
theory) and the analyses :mod:`~granulargas.analysis.memory` and
:mod:`~granulargas.analysis.memory_dsmc`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from granulargas import checks, forcing, io, models
from granulargas.analysis import memory, memory_dsmc
from granulargas.analysis.memory_dsmc import KovacsDSMC, MpembaDSMC
from granulargas.theory import kinetics

#: The constant ε of the report's protocols.
EPSILON = 0.3
#: The steady u = T_st/T0 (of a Maxwellian) of the constant-ε Mpemba drive.
U_STEADY = 0.5
#: The constant-ε Mpemba gases (u [T0], a2): A hotter by 2 % with a2 = 0.5, B a Maxwellian.
HOT, COLD = (1.02, 0.5), (1.0, 0.0)
#: The constant-ε Mpemba observation times [τ_c(0)].
MPEMBA_TIMES = np.linspace(0.0, 2.4, 49)
#: The Kovacs observation times after the switch [τ_c(0)].
KOVACS_TIMES = np.geomspace(10**-1.5, 10.0, 20)
#: The viscoelastic runs' δ.
DELTA = 0.1
#: The viscoelastic runs' strengths ξ0² [(T0/m)/τ_c(0)].
STRENGTHS = (0.1, 1.0)
#: The initial temperatures of the viscoelastic runs' gases A and B, in units of the gas's
#: steady u_st.
VISCO_U = (1.21, 1.2)
#: The initial a2 of the viscoelastic runs' gases A and B.
VISCO_A2 = (0.5, 0.0)
#: The viscoelastic runs' last time, in units of the theory's (order 2) crossing of the ε_eff
#: gas.
VISCO_SPAN = 2.5
#: The viscoelastic runs' observation intervals (from t = 0 to the last time).
VISCO_POINTS = 50

#: The sizes by scale, (particles, runs per gas): ``mpemba`` (constant ε), ``viscoelastic``
#: (each of the four Mpemba pairs) and ``kovacs``. ``small`` (the CI test) takes about 20 s on
#: one core; ``full`` (``docs/validation.md``) about 15 minutes on one core of a shared
#: machine and 6 GB (the Kovacs runs are advanced in step, so all are held at once: about
#: 30 MB per run of 2·10⁵ particles).
SIZES = {
    "small": {"mpemba": (50_000, 8), "viscoelastic": (25_000, 8), "kovacs": (20_000, 16)},
    "full": {"mpemba": (200_000, 64), "viscoelastic": (200_000, 48),
             "kovacs": (200_000, 200)},
}  # fmt: skip
#: The bootstrap resamples of a crossing's error.
RESAMPLES = 400


def constant_drives(epsilon: float = EPSILON) -> dict:
    """The drives of the constant-ε protocols: "steady" (the Mpemba drive, steady at
    u = :data:`U_STEADY` for a Maxwellian) and the Kovacs protocol's "0" (holding u = 1), "1"
    (``None``: free cooling) and "2" (half the noise of "0")
    (:class:`granulargas.forcing.WhiteNoise`, ξ0² in (T0/m)/τ_c(0))."""
    eps = checks.scalar("epsilon", epsilon, low=0.0, high=1.0, low_open=True, high_open=True)
    xi0 = (1.0 - eps**2) / 3.0
    return {"steady": forcing.WhiteNoise(xi0 * U_STEADY**1.5), "0": forcing.WhiteNoise(xi0),
            "1": None, "2": forcing.WhiteNoise(xi0 / 2.0)}  # fmt: skip


def mpemba_dict(m: MpembaDSMC) -> dict:
    """A :class:`~granulargas.analysis.memory_dsmc.MpembaDSMC` as plain data: the DSMC
    crossing [τ_c(0)], its bootstrap error and crossing fraction, the theory's crossing and z
    by order, the initial states (u [T0], a2) and the sizes."""
    ds = m.dataset
    return {
        "t_dsmc": m.t_dsmc,
        "t_dsmc_stderr": m.t_dsmc_stderr,
        "crossed_fraction": m.crossed_fraction,
        "theory": {str(k): {"t": m.t_theory(k), "z": m.z(k)} for k in memory_dsmc.ORDERS},
        "hot": [float(x) for x in np.ravel(ds.attrs["hot"])],
        "cold": [float(x) for x in np.ravel(ds.attrs["cold"])],
        "t_max": float(ds.t.values[-1]),
        "n": int(ds.attrs["n"]),
        "ensemble": int(ds.attrs["ensemble"]),
    }


def kovacs_dict(k: KovacsDSMC) -> dict:
    """A :class:`~granulargas.analysis.memory_dsmc.KovacsDSMC` as plain data: the window
    [τ_c(0)] and the hump's mean over it (DSMC with its error, theory, z, and its distance from
    zero in errors), the extremum, the switch time t_w [τ_c(0)] of the DSMC and of the theory,
    the theory's height and time, and the sizes. Heights are (u − u_st2)/u_st2."""
    ds, th = k.dataset, k.theory
    return {
        "window": list(k.window),
        "window_dsmc": k.window_dsmc,
        "window_stderr": k.window_stderr,
        "window_theory": k.window_theory,
        "z": k.z,
        "resolved": k.resolved,
        "peak_dsmc": k.peak_dsmc,
        "peak_stderr": k.peak_stderr,
        "peak_time": k.peak_time,
        "t_wait_dsmc": float(ds.attrs["t_wait"]),
        "switch_residual": float(ds.attrs["residual"]),
        "t_wait_theory": th.t_wait,
        "height_theory": th.relative_height,
        "time_theory": th.time,
        "kind_theory": th.kind,
        "n": int(ds.attrs["n"]),
        "ensemble": int(ds.attrs["ensemble"]),
    }


@dataclass(frozen=True, eq=False)
class ViscoPair:
    """The Mpemba crossing of a viscoelastic gas and of the constant ε equal to its ε_eff, at
    one strength ξ0² [(T0/m)/τ_c(0)] (module docstring). Times in τ_c(0)."""

    strength: float
    #: ε_eff of the viscoelastic gas at its steady temperature, and the two steady u [T0]
    epsilon_effective: float
    u_steady: float
    u_steady_effective: float
    #: the crossings (:class:`~granulargas.analysis.memory_dsmc.MpembaDSMC`)
    viscoelastic: MpembaDSMC = field(repr=False)
    effective: MpembaDSMC = field(repr=False)

    @property
    def difference(self) -> float:
        """The DSMC's t_cross(ε_eff) − t_cross(viscoelastic) (> 0: the viscoelastic gas
        crosses earlier)."""
        return self.effective.t_dsmc - self.viscoelastic.t_dsmc

    @property
    def difference_stderr(self) -> float:
        """Its standard error (the two ensembles are independent)."""
        return math.hypot(self.effective.t_dsmc_stderr, self.viscoelastic.t_dsmc_stderr)

    def difference_theory(self, order: int) -> float:
        """The theory's difference at ``order``."""
        return self.effective.t_theory(order) - self.viscoelastic.t_theory(order)

    @property
    def z_earlier(self) -> float:
        """The DSMC difference in its standard errors (its distance from equal crossings)."""
        return self.difference / self.difference_stderr

    def z_difference(self, order: int) -> float:
        """(DSMC difference − theory's at ``order``)/its standard error."""
        return (self.difference - self.difference_theory(order)) / self.difference_stderr

    def to_dict(self) -> dict:
        """Plain data: the strength, ε_eff, the steady u, both crossings (:func:`mpemba_dict`)
        and the difference with its error, z from zero and against the theory by order."""
        return {
            "strength": self.strength,
            "epsilon_effective": self.epsilon_effective,
            "u_steady": self.u_steady,
            "u_steady_effective": self.u_steady_effective,
            "viscoelastic": mpemba_dict(self.viscoelastic),
            "effective": mpemba_dict(self.effective),
            "difference": self.difference,
            "difference_stderr": self.difference_stderr,
            "z_earlier": self.z_earlier,
            "difference_theory": {
                str(k): {"value": self.difference_theory(k), "z": self.z_difference(k)}
                for k in memory_dsmc.ORDERS
            },
        }


def _mpemba(law, drive, hot, cold, times, size, seed, threads) -> MpembaDSMC:
    n, ens = size
    ds = memory_dsmc.mpemba_run(law, drive, hot, cold, times, n, ens, seed=seed, threads=threads)
    return memory_dsmc.mpemba_crossing(ds, law, drive, resamples=RESAMPLES, seed=seed)


def visco_pair(strength: float, size, seed: int = 0, delta: float = DELTA,
               threads=None) -> ViscoPair:  # fmt: skip
    """The two Mpemba runs at ``strength`` ξ0² (module docstring), each ``size`` = (particles,
    runs per gas); seeds ``seed`` … ``seed`` + 3."""
    drive = forcing.WhiteNoise(checks.scalar("strength", strength, low=0.0, low_open=True))
    law = models.Viscoelastic(checks.scalar("delta", delta, low=0.0, low_open=True))
    st = kinetics.steady_state(law, drive, linear=False)
    eff = models.Constant(st.epsilon_effective)
    se = kinetics.steady_state(eff, drive, linear=False)
    s_eff = (VISCO_U[0] * se.u, VISCO_A2[0]), (VISCO_U[1] * se.u, VISCO_A2[1])
    t_eff = memory.mpemba(eff, drive, *s_eff, order=2).crossing_time
    if not math.isfinite(t_eff):
        raise ValueError(f"strength: the theory has no crossing at ξ0² = {strength!r}")
    times = np.linspace(0.0, VISCO_SPAN * t_eff, VISCO_POINTS + 1)
    out = {}
    for k, (name, lw, s) in enumerate((("viscoelastic", law, st), ("effective", eff, se))):
        hot, cold = (VISCO_U[0] * s.u, VISCO_A2[0]), (VISCO_U[1] * s.u, VISCO_A2[1])
        out[name] = _mpemba(lw, drive, hot, cold, times, size, seed + 2 * k, threads)
    return ViscoPair(strength=float(strength), epsilon_effective=float(st.epsilon_effective),
                     u_steady=float(st.u), u_steady_effective=float(se.u), **out)  # fmt: skip


@dataclass(frozen=True, eq=False)
class MemoryValidation:
    """The memory-effect validation (:func:`validation`): the constant-ε Mpemba crossing and
    Kovacs hump, and the viscoelastic Mpemba pairs keyed by strength."""

    #: the scale of :data:`SIZES` and its sizes
    scale: str
    sizes: dict
    mpemba: MpembaDSMC = field(repr=False)
    viscoelastic: dict = field(repr=False)
    kovacs: KovacsDSMC = field(repr=False)
    #: wall-clock seconds of each part and of the whole
    wall_seconds: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """``memory.json``: the protocols, the sizes, every result as plain data
        (:func:`mpemba_dict`, :func:`kovacs_dict`, :meth:`ViscoPair.to_dict`, keyed by ξ0²),
        the wall-clock times and the provenance."""
        d = constant_drives()
        return {
            "scale": self.scale,
            "sizes": {k: list(v) for k, v in self.sizes.items()},
            "protocol": {
                "epsilon": EPSILON,
                "mpemba_noise": d["steady"].noise,
                "kovacs_noise": [d["0"].noise, 0.0, d["2"].noise],
                "delta": DELTA,
                "visco_u": list(VISCO_U),
                "visco_a2": list(VISCO_A2),
                "resamples": RESAMPLES,
            },
            "mpemba": mpemba_dict(self.mpemba),
            "viscoelastic": {f"{k:g}": p.to_dict() for k, p in self.viscoelastic.items()},
            "kovacs": kovacs_dict(self.kovacs),
            "wall_seconds": dict(self.wall_seconds),
            **io.provenance(),
        }


def validation(scale: str = "small", threads=None) -> MemoryValidation:
    """The runs of ``docs/validation.md`` "Memory effects" at ``scale`` ("small" or "full",
    :data:`SIZES`); ``threads``: of every DSMC run."""
    scale = checks.choice("scale", scale, tuple(SIZES))
    size = SIZES[scale]
    law, d = models.Constant(EPSILON), constant_drives()
    wall = {}
    start = time.perf_counter()
    mp = _mpemba(law, d["steady"], HOT, COLD, MPEMBA_TIMES, size["mpemba"], 91, threads)
    wall["mpemba"] = time.perf_counter() - start
    pairs = {}
    for k, xi in enumerate(STRENGTHS):
        pairs[xi] = visco_pair(xi, size["viscoelastic"], seed=301 + 10 * k, threads=threads)
    wall["viscoelastic"] = time.perf_counter() - start - wall["mpemba"]
    n, ens = size["kovacs"]
    ds = memory_dsmc.kovacs_run(law, d["0"], d["1"], d["2"], KOVACS_TIMES, n, ens, seed=95,
                                threads=threads)  # fmt: skip
    kv = memory_dsmc.kovacs_hump(ds, law, d["0"], d["1"], d["2"])
    wall["total"] = time.perf_counter() - start
    wall["kovacs"] = wall["total"] - wall["mpemba"] - wall["viscoelastic"]
    return MemoryValidation(scale=scale, sizes=dict(size), mpemba=mp, viscoelastic=pairs,
                            kovacs=kv, wall_seconds=wall)  # fmt: skip


__all__ = [
    "COLD",
    "DELTA",
    "EPSILON",
    "HOT",
    "KOVACS_TIMES",
    "MPEMBA_TIMES",
    "RESAMPLES",
    "SIZES",
    "STRENGTHS",
    "U_STEADY",
    "VISCO_A2",
    "VISCO_POINTS",
    "VISCO_SPAN",
    "VISCO_U",
    "MemoryValidation",
    "ViscoPair",
    "constant_drives",
    "kovacs_dict",
    "mpemba_dict",
    "validation",
    "visco_pair",
]
