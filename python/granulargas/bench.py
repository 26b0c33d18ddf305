"""Benchmarks (throughput, measured; never asserted in tests)."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass

from granulargas import _core, checks, io, models


def machine() -> dict:
    """A short description of the machine a figure was measured on."""
    return {
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def restitution(n: int = 10_000_000, n_integrator: int = 20_000, end: str = "force") -> dict:
    """Evaluations per second of the fast ε table (one core, β spread over [0, 1]) and of the
    exact integrator, and of a viscoelastic model (δ = 0.1; v_imp^{1/5}, checks and table: the
    cost per collision in an engine). Keys: ``evaluations_per_second`` (table),
    ``model_evaluations_per_second``,
    ``integrator_evaluations_per_second``, counts, machine and provenance."""
    n = int(checks.scalar("n", n, low=1))
    n_integrator = int(checks.scalar("n_integrator", n_integrator, low=1))
    checks.choice("end", end, checks.ALLOWED_ENDS)
    _core.table_info(end)  # build the table outside the timed loop
    n_tab, t_tab, _ = _core.bench_restitution("table", n, end, 1.0)
    n_mod, t_mod, _ = _core.bench_restitution("model", n, end, 1.0)
    n_int, t_int, _ = _core.bench_restitution("integrator", n_integrator, end, 1.0)
    return {
        "benchmark": "restitution",
        "end": end,
        "evaluations": n_tab,
        "evaluations_per_second": n_tab / t_tab,
        "model_evaluations_per_second": n_mod / t_mod,
        "integrator_evaluations": n_int,
        "integrator_evaluations_per_second": n_int / t_int,
        **machine(),
        **io.provenance(),
    }


def kinetics(deltas=(1e-4, 1e-2, 0.1, 0.3), n_times: int = 400, repeat: int = 3) -> dict:
    """Wall time of :func:`granulargas.theory.kinetics.solve` over t = 0 … 1e8 τ_c(0) (``n_times``
    log-spaced outputs), best of ``repeat``, for the paper's and the full model."""
    import time

    import numpy as np

    from granulargas.theory import kinetics as _kinetics

    t = np.concatenate([[0.0], np.logspace(-3, 8, n_times)])
    rows = []
    for model in ("paper", "full"):
        for d in deltas:
            best = float("inf")
            for _ in range(repeat):
                start = time.perf_counter()
                _kinetics.solve(d, t, model)
                best = min(best, time.perf_counter() - start)
            rows.append({"model": model, "delta": d, "seconds": best})
    return {
        "benchmark": "kinetics",
        "t_max": 1e8,
        "n_times": n_times,
        "runs": rows,
        **machine(),
        **io.provenance(),
    }


@dataclass(frozen=True)
class TableOfViscoelastic(models.Viscoelastic):
    """``Viscoelastic(delta)`` as the engines evaluate a law that is not built in: through the
    core's table law (``_core.Law.table``), sampled from the built-in law itself, without
    breakpoints (the path of every smooth law, e.g. a power law above its v_c). For the
    benchmarks' comparison of the two paths on the same law; not a law of its own (its dict
    is the viscoelastic law's, and it is not registered)."""

    def _build_core(self):
        exact = models.Viscoelastic(self.delta, self.method, self.end).core()
        v_min, v_max = self.table_range
        return _core.Law.table(exact.epsilon, [], v_min, v_max, "hold")


#: The restitution laws of ``bench.dsmc(law=...)`` and of the EDMD cases that time a law
#: through a table: "viscoelastic" the built-in law (its own ε(v²) table); "table" the same
#: law through the core's table law (:class:`TableOfViscoelastic`); "tabulated" a
#: :class:`granulargas.models.Tabulated` law sampled from it by
#: :func:`granulargas.models.from_callable` (32 points per octave of v on [1e-4, 100], each a
#: breakpoint of the core's table, as a measured law's points are).
BENCH_LAWS = ("viscoelastic", "table", "tabulated")


def bench_law(law: str, delta: float = 0.1):
    """The restitution law named ``law`` (one of :data:`BENCH_LAWS`) for δ = ``delta``, its
    core law built (outside any timing)."""
    checks.choice("law", law, BENCH_LAWS)
    visco = models.Viscoelastic(delta)
    out = {
        "viscoelastic": lambda: visco,
        "table": lambda: TableOfViscoelastic(delta),
        "tabulated": lambda: models.from_callable(visco),
    }[law]()
    out.core()
    return out


def dsmc(
    n: int = 1_000_000,
    delta: float = 0.1,
    collisions_per_particle: float = 10.0,
    repeat: int = 3,
    threads: int | None = None,
    seed: int = 1,
    law: str = "viscoelastic",
    drive: bool = False,
    mixture: bool = False,
) -> dict:
    """Accepted collisions per second of the DSMC engine with the exact viscoelastic ε
    (δ = 0.1; ``law`` says through which path, :data:`BENCH_LAWS`: the built-in fast table by
    default), all cores unless ``threads``: one warm-up collision per particle, then
    ``repeat`` timed stretches of about ``collisions_per_particle`` each (at least 10⁷
    collisions in all, so that small N is timed over enough work). Keys:
    ``collisions_per_second`` (the best stretch; ``runs`` lists all), ``bytes_per_particle``
    (heap of the state), ``acceptance``, ``ns_per_collision_core``, and the core law's
    ``table_pieces`` and ``table_max_error`` (0 for the built-in law).

    With ``drive``, the cost of a forcing: the same gas under white noise of the strength
    that holds it at u = 1 (ξ0² = the Maxwellian cooling rate at u = 1,
    :func:`granulargas.engines.driver.maxwellian_cooling`), timed in stretches interleaved
    with the free run's (free, driven, free, …, so that a drift of the machine's speed falls
    on both); adds ``drive``, ``driven_collisions_per_second`` (best stretch), its ``runs``
    and ``driven_over_free`` (the ratio of the best stretches).

    With ``mixture``, the cost of species: a binary of the same law for every pair at the same
    N (:func:`bench_mixture`: σ1/σ2 = 2, one density, so m1/m2 = 8, x1 = 1/2), its stretches
    interleaved with the monodisperse run's in the same way; adds ``mixture`` (its dict),
    ``mixture_collisions_per_second`` (best stretch), ``mixture_runs``,
    ``mixture_acceptance`` and ``mixture_over_monodisperse``."""
    import time

    from granulargas.engines import dsmc as _dsmc

    n = checks.integer("n", n, low=2, high=2**32 - 1)
    cpp = checks.scalar("collisions_per_particle", collisions_per_particle, low=0.1, high=1e4)
    repeat = checks.integer("repeat", repeat, low=1, high=100)
    cpp = max(cpp, 2e7 / n / repeat)
    restitution = bench_law(law, delta)
    sim = _dsmc.Simulation(n, restitution, seed, threads=threads)
    sim.advance(1.0)
    c_start, k_start = sim.collisions, sim._engine.candidates
    forced = None
    if drive:
        from granulargas import forcing
        from granulargas.engines import driver

        white = forcing.WhiteNoise(driver.maxwellian_cooling(restitution)(1.0))
        forced = _dsmc.Simulation(n, restitution, seed, threads=threads, drive=white)
        forced.advance(1.0)
    mixed = None
    if mixture:
        mixed = _dsmc.Simulation(n, None, seed, threads=threads, mixture=bench_mixture(restitution))
        mixed.advance(1.0)
        cm, km = mixed.collisions, mixed._engine.candidates

    def stretch(s):
        c0, t0 = s.collisions, s.t
        start = time.perf_counter()
        s.advance(t0 + cpp / max(s.u, 1e-12) ** 0.5)
        return {"collisions": s.collisions - c0, "seconds": time.perf_counter() - start}

    runs, driven_runs, mixed_runs = [], [], []
    # the gas cools slowly at δ = 0.1 (u ≈ 0.9 after 10 τ_c(0)): advance by cpp in time
    for _ in range(repeat):
        runs.append(stretch(sim))
        if forced is not None:
            driven_runs.append(stretch(forced))
        if mixed is not None:
            mixed_runs.append(stretch(mixed))
    best = max(r["collisions"] / r["seconds"] for r in runs)
    extra = {}
    if forced is not None:
        best_driven = max(r["collisions"] / r["seconds"] for r in driven_runs)
        extra = {
            "drive": forced.drive.to_dict(),
            "driven_collisions_per_second": best_driven,
            "driven_runs": driven_runs,
            "driven_over_free": best_driven / best,
            "driven_u": forced.u,
            "driven_steps_per_collision_per_particle": forced._engine.steps
            / forced.collisions_per_particle,
        }
    if mixed is not None:
        best_mixed = max(r["collisions"] / r["seconds"] for r in mixed_runs)
        extra |= {
            "mixture": mixed.mixture.to_dict(),
            "mixture_collisions_per_second": best_mixed,
            "mixture_runs": mixed_runs,
            "mixture_acceptance": (mixed.collisions - cm) / (mixed._engine.candidates - km),
            "mixture_over_monodisperse": best_mixed / best,
        }
    total_c = sum(r["collisions"] for r in runs)
    total_s = sum(r["seconds"] for r in runs)
    cores = threads or os.cpu_count() or 1
    return {
        "benchmark": "dsmc",
        "n_particles": n,
        "delta": delta,
        "method": "exact",
        "law": law,
        "table_pieces": restitution.core().pieces,
        "table_max_error": restitution.core().max_error,
        "threads": cores,
        "collisions_per_second": best,
        "collisions_per_second_mean": total_c / total_s,
        "runs": runs,
        "ns_per_collision_core": 1e9 * cores / best,
        "acceptance": (sim.collisions - c_start) / (sim._engine.candidates - k_start),
        "bytes_per_particle": sim.bytes_per_particle,
        "collisions_per_step": _dsmc.DEFAULT_COLLISIONS_PER_STEP,
        "block_size": _dsmc.DEFAULT_BLOCK_SIZE,
        **extra,
        **machine(),
        **io.provenance(),
    }


def bench_mixture(restitution):
    """The binary of ``bench.dsmc(mixture=True)`` and ``bench.edmd(mixture=True)``:
    σ1/σ2 = 2 of one density (m1/m2 = 8), x1 = 1/2, ``restitution`` for every pair."""
    from granulargas.mixture import Mixture, Species

    return Mixture([Species(8.0, 2.0, 0.5, name="large"), Species(1.0, 1.0, 0.5, name="small")],
                   restitution)  # fmt: skip


def summaries(r: dict) -> list[str]:
    """The lines of ``granulargas bench dsmc --drive``/``--mixture`` after a result's own:
    :func:`driven_summary` and :func:`mixture_summary` where ``r`` holds them."""
    lines = []
    if "driven_collisions_per_second" in r:
        lines.append(driven_summary(r))
    if "mixture_collisions_per_second" in r:
        lines.append(mixture_summary(r))
    return lines


#: The help of ``granulargas bench dsmc --mixture`` and ``bench edmd --mixture``.
MIXTURE_HELP = (
    "dsmc, edmd: also time a binary mixture (sigma1/sigma2 = 2, m1/m2 = 8, the same law for "
    "every pair) interleaved with the monodisperse run at the same N (edmd: and phi)"
)


def mixture_summary(r: dict) -> str:
    """The line of ``granulargas bench dsmc --mixture`` (or ``edmd --mixture``) for a result
    with a mixture."""
    own = (
        f"acceptance {r['mixture_acceptance']:.3f}"
        if "mixture_acceptance" in r
        else f"{r['mixture_events_per_collision']:.2f} events/collision"
    )
    return (
        f"  mixture (sigma1/sigma2 = 2, m1/m2 = 8): {r['mixture_collisions_per_second']:.3e} "
        f"collisions/s, {own}, {r['mixture_over_monodisperse']:.3f} x the monodisperse"
    )


def edmd_options(args) -> dict:
    """The options of :func:`edmd` from ``granulargas bench edmd``'s arguments: ``state``,
    ``drive`` and ``mixture``."""
    return {"state": args.state, "drive": args.drive, "mixture": args.mixture}


#: The reference workload of ``granulargas bench edmd``: DynamO measured ~7.8e4
#: collisions/s (ε = 0.9) and Smallenburg's EDMD ~4.6e5 (elastic) on it, one core.
EDMD_REFERENCE = {"n": 97_556, "packing_fraction": 0.10, "collisions_per_particle": 20.0}
EDMD_CASES = ("elastic", "constant", "viscoelastic")
#: Further cases of :func:`edmd`: δ = 0.1 through the core's table law ("viscoelastic_table")
#: or a tabulated law sampled from it ("viscoelastic_tabulated"), see :data:`BENCH_LAWS`.
EDMD_TABLE_CASES = ("viscoelastic_table", "viscoelastic_tabulated")


#: The clustered state of ``granulargas bench edmd --state clustered``: a gas of constant
#: ε = 0.5 (the TC model with t_c = 1e-4 τ_c(0) against inelastic collapse) run for 40
#: collisions per particle, by which the shear and clustering instabilities of a box of
#: 10⁵ particles or more at φ = 0.1 (critical lengths ≈ 10 σ, the box 80 σ and more) are deep
#: in their nonlinear stage.
EDMD_CLUSTERED = {"epsilon": 0.5, "tc": 1e-4, "collisions_per_particle": 40.0}
EDMD_STATES = ("homogeneous", "clustered")


def edmd(
    case: str = "elastic",
    n: int = EDMD_REFERENCE["n"],
    packing_fraction: float = EDMD_REFERENCE["packing_fraction"],
    collisions_per_particle: float = EDMD_REFERENCE["collisions_per_particle"],
    seed: int = 1,
    state: str = "homogeneous",
    initial=None,
    drive: bool = False,
    repeat: int = 3,
    mixture: bool = False,
) -> dict:
    """Collisions per second of the EDMD engine (one core: the engine is serial): ``case``
    'elastic', 'constant' (ε = 0.9) or 'viscoelastic' (δ = 0.1, exact ε), or that law through
    a table (:data:`EDMD_TABLE_CASES`), on an equilibrated
    gas (``state`` 'homogeneous') or on the clustered state of :data:`EDMD_CLUSTERED`
    ('clustered': its positions and velocities, rescaled to T0, restarted with the case's
    restitution). Neither the melt nor the clustering is timed; then
    ``collisions_per_particle`` collisions per particle are. Keys: ``collisions_per_second``,
    ``bytes_per_particle`` (heap of the state), ``events_per_collision``,
    ``ns_per_collision``, ``init_seconds``, and the state's ``s_k_min`` (S at k = 2π/L; ≈ 1 for
    the homogeneous fluid at φ = 0.1) and ``density_variance`` (≈ 4σ cells) before the timing.
    ``initial``: the (positions, velocities) of :func:`clustered_state`, computed once for
    several cases (its melt and clustering are then not in ``init_seconds``).

    With ``drive``, the cost of a forcing: the same gas under the white noise that holds it at
    u = 1 (ξ0² = the Maxwellian cooling rate at u = 1,
    :func:`granulargas.engines.driver.maxwellian_cooling`; not for the elastic case, which
    needs none), in kicks at the default interval; the free and the driven gas are timed in
    ``repeat`` stretches each of ``collisions_per_particle``/``repeat``, interleaved (free,
    driven, free, …, so that a drift of the machine's speed falls on both). Adds ``drive``,
    ``driven_collisions_per_second`` (the best stretch; ``collisions_per_second`` is then the
    free run's best), ``driven_runs``, ``runs``, ``driven_over_free`` (the ratio of the best
    stretches), ``driven_u`` and ``kicks_per_collision_per_particle``.

    With ``mixture``, the cost of species: the binary of :func:`bench_mixture` (σ1/σ2 = 2,
    m1/m2 = 8, x1 = 1/2, the case's law for every pair) at the same N and φ, its stretches
    interleaved with the monodisperse run's in the same way (homogeneous state only); adds
    ``mixture`` (its dict), ``mixture_collisions_per_second`` (best stretch),
    ``mixture_runs``, ``mixture_events_per_collision`` and ``mixture_over_monodisperse``."""
    import time

    from granulargas.engines import edmd as _edmd

    case = checks.choice("case", case, EDMD_CASES + EDMD_TABLE_CASES)
    state = checks.choice("state", state, EDMD_STATES)
    model = {
        "elastic": lambda: models.Constant(1.0),
        "constant": lambda: models.Constant(0.9),
        "viscoelastic": lambda: models.Viscoelastic(0.1),
        "viscoelastic_table": lambda: bench_law("table", 0.1),
        "viscoelastic_tabulated": lambda: bench_law("tabulated", 0.1),
    }[case]()
    model.core()  # a table is built outside the timing
    n = checks.integer("n", n, low=2, high=2**31 - 1)
    cpp = checks.scalar("collisions_per_particle", collisions_per_particle, low=0.1, high=1e4)
    start = time.perf_counter()
    if state == "clustered":
        r, v = initial if initial is not None else clustered_state(n, packing_fraction, seed)
        sim = _edmd.Simulation(
            n, packing_fraction, model, seed, positions=r, velocities=v, equilibration=0.0
        )
    else:
        sim = _edmd.Simulation(n, packing_fraction, model, seed)
    init = time.perf_counter() - start
    before = sim.observe()
    e0 = sim._engine.events
    extra = {}
    if mixture and state == "clustered":
        raise ValueError("mixture: the homogeneous state only (a mixture melts its own lattice)")
    if drive or mixture:
        from granulargas import forcing
        from granulargas.engines import driver

        if drive and case == "elastic":
            raise ValueError("drive: the elastic case does not cool, no drive holds it at u = 1")
        repeat = checks.integer("repeat", repeat, low=1, high=100)
        if drive:
            white = forcing.WhiteNoise(driver.maxwellian_cooling(model)(1.0))
            forced = _edmd.Simulation(n, packing_fraction, model, seed, drive=white)
        if mixture:
            mix = bench_mixture(model)
            mixed = _edmd.Simulation(n, packing_fraction, None, seed, mixture=mix)
            me0 = mixed._engine.events

        def stretch(s):
            c0, k0 = s.collisions, s.kicks
            t0 = time.perf_counter()
            _advance_collisions(s, cpp / repeat)
            dt = time.perf_counter() - t0
            return {"collisions": s.collisions - c0, "seconds": dt, "kicks": s.kicks - k0}

        runs, driven_runs, mixed_runs = [], [], []
        for _ in range(repeat):
            runs.append(stretch(sim))
            if drive:
                driven_runs.append(stretch(forced))
            if mixture:
                mixed_runs.append(stretch(mixed))
        seconds = sum(r["seconds"] for r in runs)
        rate = max(r["collisions"] / r["seconds"] for r in runs)
        extra = {"runs": runs}
        if drive:
            best_driven = max(r["collisions"] / r["seconds"] for r in driven_runs)
            kicks = sum(r["kicks"] for r in driven_runs)
            extra |= {
                "drive": white.to_dict(),
                "driven_runs": driven_runs,
                "driven_collisions_per_second": best_driven,
                "driven_over_free": best_driven / rate,
                "driven_u": forced.u,
                "kicks_per_collision_per_particle": kicks
                / (2.0 * sum(r["collisions"] for r in driven_runs) / n),
            }
        if mixture:
            best_mixed = max(r["collisions"] / r["seconds"] for r in mixed_runs)
            extra |= {
                "mixture": mix.to_dict(),
                "mixture_runs": mixed_runs,
                "mixture_collisions_per_second": best_mixed,
                "mixture_events_per_collision": (mixed._engine.events - me0)
                / sum(r["collisions"] for r in mixed_runs),
                "mixture_over_monodisperse": best_mixed / rate,
            }
    else:
        start = time.perf_counter()
        _advance_collisions(sim, cpp)
        seconds = time.perf_counter() - start
        rate = sim.collisions / seconds
    collisions = sim.collisions
    return {
        "benchmark": "edmd",
        "case": case,
        "restitution": repr(model),
        "table_pieces": model.core().pieces,
        "table_max_error": model.core().max_error,
        "n_particles": n,
        "packing_fraction": packing_fraction,
        "collisions": collisions,
        "seconds": seconds,
        "collisions_per_second": rate,
        "ns_per_collision": 1e9 / rate,
        "events_per_collision": (sim._engine.events - e0) / collisions,
        "bytes_per_particle": sim.bytes_per_particle,
        "init_seconds": init,
        "state": state,
        "s_k_min": before.s_k_min,
        "density_variance": before.density_variance,
        "threads": 1,
        **extra,
        **machine(),
        **io.provenance(),
    }


def driven_summary(r: dict) -> str:
    """The line of the command ``granulargas bench dsmc|edmd --drive`` for a driven result."""
    line = (
        f"  driven ({r['drive']}): {r['driven_collisions_per_second']:.3e} collisions/s, "
        f"{r['driven_over_free']:.3f} of free cooling (interleaved)"
    )
    kicks = r.get("kicks_per_collision_per_particle")
    return line if kicks is None else f"{line}, {kicks:.2f} kicks per collision per particle"


def _advance_collisions(sim, collisions_per_particle: float) -> None:
    """Advance ``sim`` by ``collisions_per_particle`` collisions per particle."""
    n = sim.n_particles
    target = sim.collisions + collisions_per_particle * n / 2.0
    while sim.collisions < target:
        # collisions per particle per τ_c(0) ≈ √u: aim at the remaining ones
        remaining = 2.0 * (target - sim.collisions) / n
        sim.advance(sim.t + max(remaining, 1e-3) / max(sim.u, 1e-300) ** 0.5)


def clustered_state(n: int, packing_fraction: float = EDMD_REFERENCE["packing_fraction"],
                    seed: int = 1):  # fmt: skip
    """The positions and velocities of :data:`EDMD_CLUSTERED` (arrays (n, 3), σ and
    (T0/m)^{1/2} of the cooled gas)."""
    from granulargas.engines import edmd as _edmd

    prep = _edmd.Simulation(
        n, packing_fraction, models.Constant(EDMD_CLUSTERED["epsilon"]), seed,
        tc=EDMD_CLUSTERED["tc"],
    )  # fmt: skip
    _advance_collisions(prep, EDMD_CLUSTERED["collisions_per_particle"])
    return prep.positions(), prep.velocities()
