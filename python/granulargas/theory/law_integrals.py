"""The integrals over the normal relative velocity that the moments of the collision integral
need, for any restitution law (:class:`granulargas.models.RestitutionLaw`), and their table
along the temperature.

Integrals
---------
With g the normal relative speed of a colliding pair in thermal units (c = v/(2T/m)^{1/2}) and
u = T/T0, a law ε(v) of the impact speed v in reduced units (T0/m)^{1/2} is met at
v = g v0, v0 = (2u)^{1/2}. The moments need

    I_jm(u) = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g v0)^j dg = G_m + ΔI_jm(u),
    G_m = ∫_0^∞ g^{m+1} e^{−g²/2} dg = 2^{m/2} Γ(m/2 + 1)     (= 2^{m/2} (m/2)! for even m),
    ΔI_jm(u) = ∫_0^∞ g^{m+1} e^{−g²/2} (ε(g v0)^j − 1) dg  <= 0,

the elastic part G_m exact and only the excess ΔI by quadrature (:meth:`Integrals.excess`);
for a law with ``constant_epsilon`` ε the closed form ΔI_jm = (ε^j − 1) G_m. ε^j − 1 is
evaluated as expm1(j log1p(ε − 1)), so that a nearly elastic law loses no digits to the
subtraction.

Quadrature
----------
Composite Gauss–Legendre (up to :data:`NODES` nodes a panel) on [0, g_max] with
g_max = (m_max + 1)^{1/2} + 10, beyond which g^{m+1} e^{−g²/2} is below 1e-25 of its maximum
for every m <= m_max; panels of length at most :data:`PANEL` in g, split at the law's
breakpoints scaled to g (b/v0: a kink of ε is a panel edge, so every panel's integrand is
smooth), and graded geometrically towards g = 0 by the ratio :data:`GRADING` over
``LEVELS`` levels, where a law may be non-analytic (ε − 1 ∝ v^{1/5} for viscoelastic
spheres): a singularity g^α at an edge costs a panel [a, a/q] a relative error of order
ρ^{−2n}, ρ = (1 + q)/(1 − q) + ((1 + q)²/(1 − q)² − 1)^{1/2} (the Bernstein ellipse that
reaches the singularity; ρ ≈ 3.4, ρ^{−32} ≈ 1e-17 for q = 0.3, n = 16), and the innermost
panel [0, q^L P] holds a fraction of order (q^L P)^{2} of the integral.

Table along u
-------------
The solver needs ΔI at every step; :class:`ExcessTable` builds Chebyshev interpolants of
ΔI_jm in x = ln u lazily, one panel [x_top − (k + 1) W, x_top − k W] of width
:attr:`ExcessTable.WIDTH` at a
time where the solution goes, halving a panel while the last coefficients of any integral
exceed ``TOL`` times its largest value on the panel (or, where it is tiny,
``FLOOR`` G_m). ΔI is smooth in ln u even for a kinked law (the kink moves
with v0 through a smooth weight: ΔI(u) = v0^{-1} ∫ (v/v0)^{m+1} e^{−v²/(2v0²)} (ε(v)^j − 1) dv),
so the panels converge geometrically; ``ExcessTable.error`` is the largest a-posteriori
estimate (the tail coefficients relative to that scale) of the panels built.

Units: u = T/T0 (dimensionless), speeds in (T0/m)^{1/2}, g in thermal units.

May import: what the theory may; here checks and models.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from granulargas import checks, models

#: The relative rounding of a float64 (2^-52).
_EPS = float(np.finfo(float).eps)
#: The most Gauss–Legendre nodes a panel (``_node_counts``), and the relative error each
#: panel's rule is chosen for.
NODES = 16
TARGET = 1e-17
#: The longest panel in g (thermal units).
PANEL = 1.0
#: The ratio of successive panels graded towards g = 0, and how many levels.
GRADING = 0.3
LEVELS = 14


def law_of(name: str, law):
    """``law`` checked as a restitution law (``ValueError`` naming ``name`` otherwise)."""
    return models.check_law(name, law)


def g_max(m_max: int) -> float:
    """The upper end (m_max + 1)^{1/2} + 10 of the g quadrature (module docstring)."""
    return math.sqrt(m_max + 1.0) + 10.0


def elastic_integral(m: int) -> float:
    """G_m = ∫_0^∞ g^{m+1} e^{−g²/2} dg = 2^{m/2} Γ(m/2 + 1) (m >= 0)."""
    return 2.0 ** (m / 2.0) * math.gamma(m / 2.0 + 1.0)


@cache
def _base_edges(top: float) -> np.ndarray:
    graded = PANEL * GRADING ** np.arange(LEVELS, 0, -1)
    uniform = PANEL * np.arange(1, math.ceil(top / PANEL) + 1)
    edges = np.concatenate([[0.0], graded, uniform])
    edges.setflags(write=False)
    return edges


@cache
def _legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(n)


def _node_counts(lo: np.ndarray, hi: np.ndarray, scale: float) -> np.ndarray:
    """Gauss–Legendre nodes for each panel [lo, hi]: enough that neither an algebraic
    singularity at g = 0 (the Bernstein ellipse through it, ρ = d + (d² − 1)^{1/2} with
    d = (hi + lo)/(hi − lo): error ρ^{−2n}) nor the integrand's own variation on the scale
    1/``scale`` (an entire function: error of order (h scale/2)^{2n}/(2n)!, h = hi − lo)
    exceeds :data:`TARGET`; between 4 and :data:`NODES`. A short panel between two of a
    table's breakpoints needs a few, a graded one next to g = 0 all."""
    n = np.arange(4, NODES + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (hi + lo) / (hi - lo)
        rho = np.log(d + np.sqrt(np.maximum(d * d - 1.0, 0.0)))
        singular = np.where(rho > 0.0, np.ceil(-math.log(TARGET) / (2.0 * rho)), NODES)
    log_fact = np.array([math.lgamma(2 * k + 1) for k in n])
    step = np.log(np.maximum(0.5 * (hi - lo) * scale, 1e-300))
    smooth_err = 2 * n[None, :] * step[:, None] - log_fact[None, :]
    enough = smooth_err <= math.log(TARGET)
    smooth = np.where(enough.any(axis=1), n[np.argmax(enough, axis=1)], NODES)
    return np.clip(np.maximum(singular, smooth), 4, NODES).astype(int)


def nodes(v0: float, breakpoints, top: float, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(g, w): the composite Gauss–Legendre nodes and weights on [0, ``top``] (module
    docstring), split at ``breakpoints`` (impact speeds, reduced units) divided by the thermal
    speed ``v0``, with ``_node_counts`` nodes a panel for an integrand that varies on the
    scale 1/``scale`` in g; float64 arrays of equal length."""
    edges = _base_edges(top)
    b = np.asarray(breakpoints, dtype=float) / v0
    b = b[(b > 0.0) & (b < edges[-1])]
    if b.size:
        edges = np.union1d(edges, b)
    lo, hi = edges[:-1], edges[1:]
    counts = _node_counts(lo, hi, scale)
    gs, ws = [], []
    for n in np.unique(counts):
        pick = counts == n
        half = 0.5 * (hi[pick] - lo[pick])
        x, w = _legendre(int(n))
        gs.append(((lo[pick] + half)[:, None] + half[:, None] * x[None, :]).ravel())
        ws.append((half[:, None] * w[None, :]).ravel())
    return np.concatenate(gs), np.concatenate(ws)


def _epsilon(law, v: np.ndarray) -> np.ndarray:
    try:
        eps = np.asarray(law(v), dtype=float)
    except ValueError as exc:
        raise ValueError(
            f"restitution: the theory needs ε at every impact speed the Maxwellian weight "
            f"reaches, here up to v = {float(v.max()):.4g}, and the law refuses one: {exc}"
        ) from exc
    if (
        eps.shape != v.shape
        or not np.all(np.isfinite(eps))
        or np.any(eps <= 0.0)
        or np.any(eps > 1.0)
    ):
        raise ValueError(
            "restitution: the law must return finite ε in (0, 1], one per impact speed"
        )
    return eps


class Integrals:
    """ΔI_jm(u) of one law for a fixed set of (j, m) ``pairs`` (module docstring): the
    quadrature set up once (the powers of g, the kernel's j), evaluated per temperature."""

    def __init__(self, law, pairs):
        self.law = law_of("restitution", law)
        self.pairs = tuple(sorted({(int(j), int(m)) for j, m in pairs}))
        if any(j < 0 or m < 0 or m % 2 for j, m in self.pairs):
            raise ValueError("pairs must be (j, m) with j >= 0 and even m >= 0")
        self.j = np.array([j for j, _ in self.pairs], dtype=int)
        self.m = np.array([m for _, m in self.pairs], dtype=int)
        self.elastic = np.array([elastic_integral(m) for m in self.m])
        self.top = g_max(int(self.m.max()) if self.m.size else 0)
        # g^{m+1} e^{−g²/2} varies on the scale 1/(m + 1)^{1/2} near its maximum
        self.scale = math.sqrt(int(self.m.max()) + 1.0) + 1.0 if self.m.size else 2.0
        self.breakpoints = tuple(float(b) for b in self.law.breakpoints)
        self.constant = self.law.constant_epsilon
        self.js = np.unique(self.j[self.j > 0])
        self.ms = np.unique(self.m)
        self._jrow = np.searchsorted(self.js, self.j)
        self._mrow = np.searchsorted(self.ms, self.m)
        self._plain = None

    def excess(self, u: float) -> np.ndarray:
        """ΔI_jm at u = T/T0 > 0 for the pairs (float64, shape (len(pairs),); 0 for j = 0)."""
        return self.excess_and_noise(u)[0]

    def excess_and_noise(self, u: float) -> tuple[np.ndarray, np.ndarray]:
        """(ΔI_jm, σ_jm) at u: the integrals and the part of them that the rounding of ε
        leaves undetermined, σ = e_mach Σ_i w_i h_i j ε_i^j over the nodes with ε_i < 1 (ε
        known to a relative e_mach, an ε of exactly 1 exactly; h = g^{m+1} e^{−g²/2}); both
        float64, shape (len(pairs),)."""
        out = np.zeros(len(self.pairs))
        noise = np.zeros(len(self.pairs))
        live = self.j > 0
        if self.constant is not None:
            if self.constant < 1.0:
                out[live] = np.expm1(self.j[live] * math.log(self.constant)) * self.elastic[live]
            return out, noise
        if not live.any():
            return out, noise
        v0 = math.sqrt(2.0 * u)
        g, weights = self._weights(v0)
        log_eps = np.log1p(_epsilon(self.law, g * v0) - 1.0)
        # (ε^j − 1) per j against g^{m+1} e^{−g²/2} w per m: ΔI_jm their inner products
        powers = self.js[:, None] * log_eps[None, :]
        table = np.expm1(powers) @ weights.T
        # a node where ε is exactly 1 (an elastic range of the law) carries no rounding
        spread = (self.js[:, None] * np.where(log_eps < 0.0, np.exp(powers), 0.0)) @ weights.T
        rows, cols = self._jrow[live], self._mrow[live]
        out[live] = table[rows, cols]
        noise[live] = _EPS * spread[rows, cols]
        return out, noise

    def _weights(self, v0: float) -> tuple[np.ndarray, np.ndarray]:
        """The nodes g and g^{m+1} e^{−g²/2} w (rows m) at thermal speed v0; those of the
        plain panels are kept (no breakpoint within reach)."""
        b = np.asarray(self.breakpoints, dtype=float) / v0
        split = bool(np.any((b > 0.0) & (b < self.top)))
        if not split and self._plain is not None:
            return self._plain
        g, w = nodes(v0, self.breakpoints, self.top, self.scale)
        log_g = np.log(np.where(g > 0.0, g, 1.0))
        weights = np.exp((self.ms[:, None] + 1.0) * log_g[None, :] - 0.5 * g * g) * w[None, :]
        if not split:
            self._plain = (g, weights)
        return g, weights

    def total(self, u: float) -> np.ndarray:
        """I_jm = G_m + ΔI_jm at u (float64, shape (len(pairs),))."""
        return self.elastic + self.excess(u)


def integrals(law, pairs, v0: float = 1.0) -> dict[tuple[int, int], float]:
    """{(j, m): I_jm} = ∫_0^∞ g^{m+1} e^{−g²/2} ε(g v0)^j dg for a law and thermal speed
    ``v0`` (reduced units; u = v0²/2), by the quadrature of the module docstring."""
    v0 = checks.scalar("v0", v0, low=0.0, low_open=True)
    ints = Integrals(law, pairs)
    return dict(zip(ints.pairs, ints.total(0.5 * v0 * v0).tolist(), strict=True))


# ---------------------------------------------------------------------------------------------
# the table along ln u
# ---------------------------------------------------------------------------------------------


@cache
def _chebyshev(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points of the first kind t_i (n) and the matrix C (n, n) with
    c = C f the interpolant's coefficients of the values f at them."""
    theta = np.pi * (np.arange(n) + 0.5) / n
    k = np.arange(n)
    mat = 2.0 / n * np.cos(np.outer(k, theta))
    mat[0] *= 0.5
    return np.cos(theta), mat


class ExcessTable:
    """ΔI_jm(u) of a law (:class:`Integrals`) as Chebyshev interpolants in ln u, built lazily
    panel by panel (module docstring). Call it with u; ``error`` is the largest
    a-posteriori relative error estimate of the panels built so far.

    On a panel where an integral is negative at every node (ε < 1 somewhere within reach)
    y = ln(−ΔI) is interpolated, so that the relative error stays ~TOL also where ΔI is tiny
    (a law elastic at low speeds, ΔI ∝ e^{−v_b²/(4u)} as u → 0: the cooling rate of a nearly
    elastic gas is then right to TOL, not to TOL times its early value); where it is zero at
    every node, zero; else (the end of the quadrature's reach, v_b/v0 near g_max) ΔI itself.
    A panel is halved while the last three coefficients exceed TOL plus the noise of the
    values (:meth:`Integrals.excess_and_noise`, relative; the rounding of ε near 1 sets it for
    a nearly elastic gas), at most MAX_HALVINGS times. ``u_top``: the panels' lattice ends
    there (above it the law is met only if the solution gets there: a law refusing fast
    impacts is not asked for them)."""

    #: The width of a panel in ln u before any halving, its degree, the tolerance on the
    #: tail coefficients (relative), the most halvings, and the multiple of the values' own
    #: noise that the tail may reach.
    WIDTH = 8.0
    DEGREE = 20
    TOL = 1e-13
    MAX_HALVINGS = 10
    NOISE = 4.0

    def __init__(self, law, pairs, u_top: float = math.e):
        self.integrals = Integrals(law, pairs)
        self.pairs = self.integrals.pairs
        self.top = math.log(checks.scalar("u_top", u_top, low=0.0, low_open=True))
        self.error = 0.0
        self._panels: dict[int, list] = {}
        self._constant = None
        if self.integrals.constant is not None:
            self._constant = self.integrals.excess(1.0)
            self._constant.setflags(write=False)

    def __call__(self, u: float) -> np.ndarray:
        """ΔI at u = T/T0 > 0 (float64, shape (len(pairs),))."""
        return self.at_log(math.log(u))

    def at_log(self, x: float) -> np.ndarray:
        """ΔI at ln u = ``x``."""
        if self._constant is not None:
            return self._constant
        k = math.floor((self.top - x) / self.WIDTH)
        leaves = self._panels.get(k)
        if leaves is None:
            hi = self.top - k * self.WIDTH
            leaves = self._panels[k] = self._build(hi - self.WIDTH, hi, 0)
        for leaf in leaves:
            if x <= leaf.hi:
                break
        return leaf(x)

    def _build(self, lo: float, hi: float, depth: int) -> list:
        leaf = _Leaf(self.integrals, lo, hi, self.DEGREE, self.NOISE)
        if leaf.unexplained > self.TOL and depth < self.MAX_HALVINGS:
            mid = 0.5 * (lo + hi)
            return self._build(lo, mid, depth + 1) + self._build(mid, hi, depth + 1)
        self.error = max(self.error, leaf.error)
        return [leaf]


class _Leaf:
    """One panel [lo, hi] of ln u of an :class:`ExcessTable`: the coefficients of ln(−ΔI)
    (``log`` pairs) and of ΔI (``lin`` pairs), the a-posteriori ``error`` (the largest of the
    last three coefficients, relative) and the part of it the noise of the values does not
    explain (``unexplained``)."""

    def __init__(self, integrals: Integrals, lo: float, hi: float, degree: int, noise: float):
        self.lo, self.hi = lo, hi
        n = degree + 1
        tnodes, mat = _chebyshev(n)
        xs = lo + 0.5 * (hi - lo) * (tnodes + 1.0)
        pairs = [integrals.excess_and_noise(math.exp(x)) for x in xs]
        values = np.array([p[0] for p in pairs])  # (n, pairs)
        sigma = np.array([p[1] for p in pairs])
        negative = np.all(values < 0.0, axis=0)
        zero = np.all(values == 0.0, axis=0)
        self.size = values.shape[1]
        self.log = np.flatnonzero(negative)
        self.lin = np.flatnonzero(~negative & ~zero)
        errors, excess = [0.0], [0.0]
        if self.log.size:
            y = np.log(-values[:, self.log])
            self.log_coef = mat @ y
            floor = noise * (np.max(sigma[:, self.log] / -values[:, self.log], axis=0)
                             + _EPS * np.max(np.abs(y), axis=0))  # fmt: skip
            tail = np.max(np.abs(self.log_coef[-3:]), axis=0)
            errors.append(float(np.max(tail)))
            excess.append(float(np.max(tail - floor)))
        if self.lin.size:
            v = values[:, self.lin]
            self.lin_coef = mat @ v
            scale = np.maximum(np.max(np.abs(v), axis=0), _EPS * integrals.elastic[self.lin])
            floor = noise * np.max(sigma[:, self.lin], axis=0)
            tail = np.max(np.abs(self.lin_coef[-3:]), axis=0)
            errors.append(float(np.max(tail / scale)))
            excess.append(float(np.max((tail - floor) / scale)))
        #: the tail relative to the values (ln(−ΔI) absolute), and what of it the values'
        #: noise does not explain
        self.error = max(errors)
        self.unexplained = max(excess)

    def __call__(self, x: float) -> np.ndarray:
        t = 2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0
        out = np.zeros(self.size)
        if self.log.size:
            out[self.log] = -np.exp(_clenshaw(t, self.log_coef))
        if self.lin.size:
            out[self.lin] = _clenshaw(t, self.lin_coef)
        return out


def _clenshaw(t: float, coef: np.ndarray) -> np.ndarray:
    """Σ_k c_k T_k(t) for coefficient rows ``coef`` (n, pairs): the T_k(t) by their
    recurrence in scalars, then one product."""
    n = coef.shape[0]
    tk = [1.0, t]
    t2 = 2.0 * t
    for _ in range(n - 2):
        tk.append(t2 * tk[-1] - tk[-2])
    return np.asarray(tk[:n]) @ coef


__all__ = [
    "GRADING",
    "LEVELS",
    "NODES",
    "PANEL",
    "TARGET",
    "ExcessTable",
    "Integrals",
    "elastic_integral",
    "g_max",
    "integrals",
    "law_of",
    "nodes",
]
