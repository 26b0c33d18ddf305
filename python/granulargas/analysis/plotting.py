"""Figures. Each function draws on ``ax`` (a new figure when None) and returns the Axes."""

from __future__ import annotations

import numpy as np

from granulargas import contact as _contact
from granulargas import restitution

#: Line styles shared by the figures: method → (label, matplotlib style kwargs).
STYLES = {
    "exact_force": ("exact, end = force", {"color": "k", "lw": 2.0}),
    "exact_overlap": ("exact, end = overlap", {"color": "C0", "lw": 1.5, "ls": "--"}),
    "pade": ("Padé (Müller & Pöschel 2011)", {"color": "C1", "lw": 1.2, "ls": "-."}),
    "series": ("series 1 − C₁β + C₂β² (paper)", {"color": "C3", "lw": 1.2, "ls": ":"}),
}


#: Legend font size (points) of the report's figures: legible when a figure 16 inches wide is
#: shown at the width of the report's page.
LEGEND_FONTSIZE = 10


def style_handle(label: str, **style):
    """A legend entry for a line or marker style (not drawn in the axes): ``style`` as for
    ``ax.plot`` (``color``, ``ls``, ``marker``, ``mfc``, ``lw``)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], label=label, **{"color": "0.25", **style})


def legend(ax, *extra, **options):
    """``ax``'s legend: its labelled artists, then ``extra`` entries (:func:`style_handle`),
    at :data:`LEGEND_FONTSIZE` without a frame unless ``options`` say otherwise."""
    handles, _ = ax.get_legend_handles_labels()
    return ax.legend(
        handles=[*handles, *extra],
        **{"frameon": False, "framealpha": 1.0, "fontsize": LEGEND_FONTSIZE, **options},
    )


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5.5, 4.0))
    return ax


def plot_restitution(beta=None, ax=None):
    """ε(β) by every method, β on a log axis. ``beta``: 1-D array (default 1e-4 … 16)."""
    ax = _axes(ax)
    b = np.logspace(-4, np.log10(16.0), 300) if beta is None else np.asarray(beta)
    curves = {
        "exact_force": restitution.epsilon(b, "exact", "force"),
        "exact_overlap": restitution.epsilon(b, "exact", "overlap"),
        "pade": restitution.epsilon(b, "pade"),
        "series": restitution.epsilon(b, "series"),
    }
    for key, y in curves.items():
        label, style = STYLES[key]
        mask = (y > 0) & (y <= 1.05) if key == "series" else slice(None)
        ax.plot(b[mask], y[mask], label=label, **style)
    ax.set_xscale("log")
    ax.set_xlabel(r"$\beta = A\,\kappa^{2/5} v_{\rm imp}^{1/5}$")
    ax.set_ylabel(r"$\epsilon$")
    ax.set_ylim(0.0, 1.02)
    legend(ax)
    return ax


def plot_restitution_error(beta=None, ax=None):
    """|ε_method − ε_exact,force| against β (log-log), with the leading orders derived in
    :mod:`granulargas.restitution`: (4/15) β^{5/2} and |h3| β³."""
    ax = _axes(ax)
    b = np.logspace(-4, np.log10(16.0), 300) if beta is None else np.asarray(beta)
    ref = restitution.epsilon(b, "exact", "force")
    for key in ("exact_overlap", "pade", "series"):
        y = (
            restitution.epsilon(b, "exact", "overlap")
            if key == "exact_overlap"
            else restitution.epsilon(b, key)
        )
        label, style = STYLES[key]
        ax.plot(b, np.abs(y - ref), label=label, **style)
    ax.plot(b, 4.0 / 15.0 * b**2.5, color="0.6", lw=0.8, label=r"$(4/15)\,\beta^{5/2}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(1e-17, 10.0)
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"$|\epsilon - \epsilon_{\rm exact,\,force}|$")
    legend(ax)
    return ax


def plot_scaling(laws=None, ax=None):
    """The dimensional argument: ε of power-law contacts against the group Π for velocities
    over four decades and two parameter sets each; the points of one law fall on one curve."""
    ax = _axes(ax)
    if laws is None:
        laws = [(1.5, 1.0, 0.5), (1.0, 1.0, 0.0), (1.5, 1.0, 0.25), (2.0, 1.5, 0.5)]
    v = np.logspace(-2, 2, 9)
    params = [(1.0, 0.2, 1.0), (3.0, 0.05, 0.5)]
    for i, (a, b, g) in enumerate(laws):
        e = _contact.scaling_exponent(a, b, g)
        for j, (k, c, m) in enumerate(params):
            law = _contact.PowerLawContact(a, b, g, k=k, c=c, mass=m)
            pi = np.array([law.dimensionless_group(x) for x in v])
            eps = np.array([law.epsilon(x) for x in v])
            ax.plot(
                pi,
                eps,
                marker="os"[j],
                ls="",
                color=f"C{i}",
                mfc="none" if j else None,
                label=rf"$\alpha={a},\ \beta={b},\ \gamma={g}$: exponent {e:.3g}"
                if j == 0
                else None,
            )
    ax.set_xscale("log")
    ax.set_xlabel(
        r"$\Pi = (c/k)(m/k)^{(\gamma-\alpha)/(1+\alpha)}\,v^{2(\gamma-\alpha)/(1+\alpha)+\beta}$"
    )
    ax.set_ylabel(r"$\epsilon$")
    legend(
        ax,
        *(
            style_handle(
                f"k = {k:g}, c = {c:g}, m = {m:g}", marker="os"[j], ls="", mfc="none" if j else None
            )
            for j, (k, c, m) in enumerate(params)
        ),
        title=r"colour: contact law; marker: parameters ($v = 10^{-2} \ldots 10^{2}$)",
        title_fontsize=9,
        fontsize=9,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
    )
    return ax


# ---------------------------------------------------------------------------------------------
# kinetic theory (section 3)
# ---------------------------------------------------------------------------------------------


def _solution_label(solution) -> str:
    if solution.delta is not None:
        return rf"$\delta = {solution.delta:g}$"
    if solution.epsilon is not None:
        return rf"$\epsilon = {solution.epsilon:g}$"
    return solution.law.label()


def plot_a2(
    solution, ax=None, scale: float = 1.0, logx: bool = False, negative: bool = False, **style
):
    """a2(t) × ``scale`` of a :class:`~granulargas.theory.kinetics.KineticSolution` (``negative``:
    −a2 on log-log axes)."""
    ax = _axes(ax)
    t = solution.t
    y = -solution.a2 if negative else solution.a2 * scale
    mask = t > 0 if (logx or negative) else slice(None)
    label = style.pop("label", None) or _solution_label(solution)
    ax.plot(t[mask], y[mask], label=label, **style)
    if logx or negative:
        ax.set_xscale("log")
    if negative:
        ax.set_yscale("log")
    ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
    ax.set_ylabel(
        r"$-a_2$" if negative else (rf"$a_2 \times {scale:g}$" if scale != 1 else r"$a_2$")
    )
    return ax


def plot_u(solution, ax=None, logx: bool = False, **style):
    """u(t) = T/T0 of a kinetic solution."""
    ax = _axes(ax)
    t = solution.t
    mask = t > 0 if logx else slice(None)
    label = style.pop("label", None) or _solution_label(solution)
    ax.plot(t[mask], solution.u[mask], label=label, **style)
    if logx:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(r"$t\ /\ \tau_c(0)$")
    ax.set_ylabel(r"$u = T/T_0$")
    return ax
