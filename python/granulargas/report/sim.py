"""What the simulation parts of the reproduction (:func:`granulargas.report.reproduce`) share:
the verdict of a measurement against the theory (:func:`verdict`, :func:`agreement_bound`) and
the DSMC runs through the report's cache (:func:`dsmc_run`, :func:`run_params`). The parts
themselves: :mod:`granulargas.report.dsmc` (the paper's figures with DSMC on top),
:mod:`granulargas.report.edmd` (EDMD against DSMC and the kinetic theory) and
:mod:`granulargas.report.conclusion` (the paper's conclusion table with every entry measured).

Every measured number is a mean over independent ensemble members with its standard error
(:class:`granulargas.analysis.common.Measured`). A verdict compares it with the
kinetic theory's value of the *same* fit on the *same* times (the theory's local exponent at
finite t, not only its asymptote): **agrees** when |z| is within :func:`agreement_bound`
(3σ, widened by Student's t for the number of runs), **differs** otherwise. The paper's
asymptotic values are shown beside them.
"""

from __future__ import annotations

import math

from granulargas import models
from granulargas.analysis.common import Measured
from granulargas.engines import dsmc

#: Two-sided probability of a deviation beyond the agreement bound for a normal variable
#: (the 3σ level), kept for any number of runs by Student's t.
P_AGREE = math.erfc(3.0 / math.sqrt(2.0))


def agreement_bound(runs: int | None) -> float:
    """The |z| below which a measurement agrees with a prediction: 3 for a normal mean (runs
    unknown), else the same two-sided probability for Student's t with runs − 1 degrees of
    freedom (a standard error from 8 runs is itself uncertain: 4.5 instead of 3)."""
    from scipy import stats

    if runs is None or runs < 2:
        return 3.0
    return float(stats.t.isf(P_AGREE / 2.0, runs - 1))


def verdict(measured: Measured, predicted: float) -> str:
    """``**agrees**`` when |measured − predicted| is within :func:`agreement_bound` standard
    errors, else ``**differs**``; with z and the bound."""
    z = measured.z(predicted)
    bound = agreement_bound(measured.runs)
    word = "**agrees**" if abs(z) <= bound else "**differs**"
    return f"{word} (z = {z:+.1f}, bound {bound:.1f})"


def run_params(engine, model_params, n, ensemble, times, seed, phi, **options) -> dict:
    """What a cached run is keyed by (:func:`granulargas.report.context.cache_key`): the
    engine, the restitution model's parameters, the particles, members, observation times
    (τ_c(0)), seed, packing fraction and the engine's ``options``."""
    return {
        "engine": engine, **model_params, "n": n, "ensemble": ensemble, "times": times,
        "seed": seed, "packing_fraction": phi, **options,
    }  # fmt: skip


def dsmc_run(ctx, model_params: dict, n, ensemble, times, seed, phi=0.1, name="dsmc"):
    """A DSMC ensemble through the cache (``model_params``: ``{"delta": δ}`` or
    ``{"epsilon": ε}``)."""
    params = run_params("dsmc", model_params, n, ensemble, times, seed, phi)
    model = models.from_dict(model_params)

    def compute():
        return dsmc.simulate(
            n, model, times, seed=seed, ensemble=ensemble, packing_fraction=phi,
            progress=ctx.bar,
        )  # fmt: skip

    return ctx.dataset(name, params, compute)
