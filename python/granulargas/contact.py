"""Materials and the contact of two viscoelastic spheres, in SI units (paper, section 2).

Data flow: :class:`Material` → :class:`Contact` (R_eff, m_eff, ρ, A, κ) → β(v_imp) →
:func:`granulargas.restitution.epsilon`.

The module also makes the paper's dimensional argument executable (:class:`PowerLawContact`):
for F_el = k ξ^α and F_diss = c ξ'|ξ'|^{β−1} ξ^γ the restitution coefficient depends on the
impact velocity only through v^{2(γ−α)/(1+α)+β}, and is constant when
2(γ−α) + β(1+α) = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.integrate import solve_ivp

from granulargas import checks, restitution


@dataclass(frozen=True)
class Material:
    """A viscoelastic material, SI units.

    Parameters
    ----------
    young : float
        Young's modulus Y [Pa], > 0.
    poisson : float
        Poisson ratio ν, in (−1, 0.5) and ≠ 0 (the paper's A diverges as ν → 0).
    eta1, eta2 : float
        Viscous constants η1, η2 [Pa s], >= 0 (they relate the dissipative stress to the
        deformation rate linearly).
    density : float
        Mass density [kg/m³], > 0.
    """

    young: float
    poisson: float
    eta1: float
    eta2: float
    density: float

    def __post_init__(self):
        checked = {
            "young": checks.scalar("young", self.young, low=0.0, low_open=True),
            "poisson": checks.scalar(
                "poisson", self.poisson, low=-1.0, high=0.5, low_open=True, high_open=True
            ),
            "eta1": checks.scalar("eta1", self.eta1, low=0.0),
            "eta2": checks.scalar("eta2", self.eta2, low=0.0),
            "density": checks.scalar("density", self.density, low=0.0, low_open=True),
        }
        if checked["poisson"] == 0.0:
            raise ValueError(
                "poisson = 0.0 is out of range; allowed: (-1, 0) or (0, 0.5) "
                "(the dissipative constant A diverges at 0)"
            )
        for key, value in checked.items():
            object.__setattr__(self, key, value)
        checks.finite("A", self._dissipative_constant(), "young, poisson or eta", positive=False)

    def _dissipative_constant(self) -> float:
        e1, e2, nu = self.eta1, self.eta2, self.poisson
        if 3 * e2 + 2 * e1 == 0.0:
            return 0.0
        try:
            viscous = (3 * e2 - e1) ** 2 / (3 * (3 * e2 + 2 * e1))
            return viscous * (1 - nu**2) * (1 - 2 * nu) / (self.young * nu**2)
        except (OverflowError, ZeroDivisionError):
            return math.inf

    @property
    def A(self) -> float:
        """Dissipative constant A [s] (paper, eq. ``A``):
        A = (1/3) (3η2 − η1)² / (3η2 + 2η1) · (1 − ν²)(1 − 2ν) / (Y ν²); 0 if η1 = η2 = 0."""
        return self._dissipative_constant()


@dataclass(frozen=True)
class Contact:
    """The contact of two spheres, radii ``radius1`` and ``radius2`` [m] (``radius2`` defaults
    to ``radius1``), of one material, or sphere 2 of ``material2``; masses follow from the
    densities.

    Two materials (``material2`` given and different): the Hertz constant takes the effective
    modulus, ρ = (4/3) E* √R_eff with 1/E* = D1 + D2, D_k = (1 − ν_k²)/Y_k (Johnson, *Contact
    Mechanics* (1985), §4.2; for one material E* = Y/(2(1 − ν²)) and ρ is eq. ``Hertzlaw``),
    and κ = (3/2)^{5/2} ρ/m_eff. The dissipative constant is the compliance-weighted mean
    A = (D1 A1 + D2 A2)/(D1 + D2): in Hertz's contact the bodies' approaches divide as
    ξ_k = ξ D_k/(D1 + D2); in the quasi-static approximation each body's dissipative stress is
    A_k times the rate of its elastic one (Brilliantov, Spahn, Hertzsch & Pöschel, PRE 53, 5382
    (1996)), so that to first order in A_k the approach under a force F is
    ξ = ξ_H(F − A Ḟ), ξ_H the elastic approach, and F = ρ ξ^{3/2} + (3/2) A ρ ξ^{1/2} ξ̇:
    the one-material force with that A. One material gives back its own A."""

    material: Material
    radius1: float
    radius2: float | None = None
    material2: Material | None = None

    def __post_init__(self):
        if not isinstance(self.material, Material):
            raise ValueError("material must be a granulargas.contact.Material")
        if self.material2 is not None and not isinstance(self.material2, Material):
            raise ValueError("material2 must be a granulargas.contact.Material or None")
        r1 = checks.scalar("radius1", self.radius1, low=0.0, low_open=True)
        r2 = r1 if self.radius2 is None else self.radius2
        r2 = checks.scalar("radius2", r2, low=0.0, low_open=True)
        object.__setattr__(self, "radius1", r1)
        object.__setattr__(self, "radius2", r2)
        # Derived quantities must be representable (radii of 1e-200 m are not).
        try:
            values = {"m_eff": self.m_eff, "rho": self.rho, "kappa": self.kappa}
        except (OverflowError, ZeroDivisionError):
            values = {"m_eff": math.inf}
        for key, value in values.items():
            checks.finite(key, value, "radius1, radius2 or the material")

    @property
    def mass1(self) -> float:
        """Mass of sphere 1 [kg]."""
        return 4.0 / 3.0 * math.pi * self.radius1**3 * self.material.density

    @property
    def mass2(self) -> float:
        """Mass of sphere 2 [kg]."""
        return 4.0 / 3.0 * math.pi * self.radius2**3 * self.second.density

    @property
    def second(self) -> Material:
        """The material of sphere 2 (``material2``, or ``material``)."""
        return self.material if self.material2 is None else self.material2

    @property
    def one_material(self) -> bool:
        """Whether both spheres are of one material."""
        return self.material2 is None or self.material2 == self.material

    @property
    def effective_modulus(self) -> float:
        """E* = 1/(D1 + D2) [Pa], D_k = (1 − ν_k²)/Y_k (= Y/(2(1 − ν²)) for one material)."""
        m1, m2 = self.material, self.second
        return 1.0 / ((1.0 - m1.poisson**2) / m1.young + (1.0 - m2.poisson**2) / m2.young)

    @property
    def R_eff(self) -> float:
        """Effective radius R1 R2 / (R1 + R2) [m]."""
        return self.radius1 * self.radius2 / (self.radius1 + self.radius2)

    @property
    def m_eff(self) -> float:
        """Effective mass m1 m2 / (m1 + m2) [kg]."""
        return self.mass1 * self.mass2 / (self.mass1 + self.mass2)

    @property
    def rho(self) -> float:
        """Hertz constant ρ = 2Y √R_eff / (3(1 − ν²)) [N m^{-3/2}] (eq. ``Hertzlaw``); for two
        materials (4/3) E* √R_eff."""
        if not self.one_material:
            return 4.0 / 3.0 * self.effective_modulus * math.sqrt(self.R_eff)
        m = self.material
        return 2.0 * m.young * math.sqrt(self.R_eff) / (3.0 * (1.0 - m.poisson**2))

    @property
    def A(self) -> float:
        """Dissipative constant A [s] of the material; for two materials the
        compliance-weighted mean (D1 A1 + D2 A2)/(D1 + D2) (class docstring)."""
        if self.one_material:
            return self.material.A
        m1, m2 = self.material, self.second
        d1, d2 = (1.0 - m1.poisson**2) / m1.young, (1.0 - m2.poisson**2) / m2.young
        return (d1 * m1.A + d2 * m2.A) / (d1 + d2)

    @property
    def kappa(self) -> float:
        """κ = (3/2)^{3/2} Y √R_eff / (m_eff (1 − ν²)) [m^{-1/2} s^{-2}]; for two materials
        (3/2)^{5/2} ρ/m_eff."""
        if not self.one_material:
            return 1.5**2.5 * self.rho / self.m_eff
        m = self.material
        return 1.5**1.5 * m.young * math.sqrt(self.R_eff) / (self.m_eff * (1.0 - m.poisson**2))

    def beta(self, v_imp):
        """β = A κ^{2/5} v_imp^{1/5} (dimensionless) at impact velocities ``v_imp`` [m/s]
        (>= 0, any shape)."""
        v = checks.array("v_imp", v_imp)
        return checks.shaped_like(self.A * self.kappa**0.4 * v**0.2, v_imp)

    def epsilon(self, v_imp, method: str = "exact", end: str = "force"):
        """Coefficient of normal restitution at impact velocities ``v_imp`` [m/s] (any shape)."""
        return restitution.epsilon(self.beta(v_imp), method=method, end=end)

    def length_scale(self, v_imp: float) -> float:
        """X = (m_eff v_imp² / ρ)^{2/5} [m], the unit of compression of the scaled collision."""
        v = checks.scalar("v_imp", v_imp, low=0.0, low_open=True)
        return (self.m_eff * v * v / self.rho) ** 0.4

    def duration(self, v_imp: float, end: str = "force") -> float:
        """Collision duration [s] at impact velocity ``v_imp`` [m/s] (> 0)."""
        x = self.length_scale(v_imp)
        return restitution.collision(float(self.beta(v_imp)), end)["duration"] * x / v_imp

    def max_compression(self, v_imp: float, end: str = "force") -> float:
        """Maximal compression ξ_max [m] at impact velocity ``v_imp`` [m/s] (> 0)."""
        x = self.length_scale(v_imp)
        return restitution.collision(float(self.beta(v_imp)), end)["max_compression"] * x

    def fit_A(self, v_imp, eps, method: str = "exact", end: str = "force"):
        """Fit A [s] to measured ε at ``v_imp`` [m/s] with this contact's κ
        (:func:`granulargas.restitution.fit_dissipation`)."""
        return restitution.fit_dissipation(v_imp, eps, self.kappa, method=method, end=end)

    def hertz_law(self) -> PowerLawContact:
        """This contact as a :class:`PowerLawContact` (α = 3/2, β = 1, γ = 1/2,
        k = ρ, c = (3/2) ρ A, mass m_eff)."""
        return PowerLawContact(
            alpha=1.5, beta=1.0, gamma=0.5, k=self.rho, c=1.5 * self.rho * self.A, mass=self.m_eff
        )


def scaling_exponent(alpha: float, beta: float, gamma: float) -> float:
    """Exponent e of the dimensional argument: ε depends on v_imp only through v_imp^e,
    e = 2(γ − α)/(1 + α) + β."""
    return 2.0 * (gamma - alpha) / (1.0 + alpha) + beta


@dataclass(frozen=True)
class PowerLawContact:
    """A general contact law m ξ'' = −k ξ^α − c ξ'|ξ'|^{β−1} ξ^γ, ξ(0) = 0, ξ'(0) = v.

    ``alpha`` > 0, ``beta`` > 0, ``gamma`` >= 0; ``k`` > 0, ``c`` >= 0, ``mass`` > 0 in any
    consistent units. ξ'|ξ'|^{β−1} keeps the dissipative force opposed to the motion in both
    phases of the collision.
    """

    alpha: float
    beta: float
    gamma: float
    k: float = 1.0
    c: float = 0.1
    mass: float = 1.0

    def __post_init__(self):
        for key, low, low_open in [
            ("alpha", 0.0, True),
            ("beta", 0.0, True),
            ("gamma", 0.0, False),
            ("k", 0.0, True),
            ("c", 0.0, False),
            ("mass", 0.0, True),
        ]:
            value = checks.scalar(key, getattr(self, key), low=low, low_open=low_open)
            object.__setattr__(self, key, value)

    @property
    def exponent(self) -> float:
        """2(γ − α)/(1 + α) + β."""
        return scaling_exponent(self.alpha, self.beta, self.gamma)

    def dimensionless_group(self, v_imp: float) -> float:
        """Π = (c/k) (m/k)^{(γ−α)/(1+α)} v^{2(γ−α)/(1+α)+β}: the only combination of the
        parameters and the impact velocity on which ε can depend."""
        v = checks.scalar("v_imp", v_imp, low=0.0, low_open=True)
        p = (self.gamma - self.alpha) / (1.0 + self.alpha)
        return self.c / self.k * (self.mass / self.k) ** p * v**self.exponent

    def time_scale(self, v_imp: float) -> float:
        """T = (m v^{1−α}/k)^{1/(1+α)}, the time unit in which the elastic collision is O(1);
        ``v_imp`` > 0."""
        v = checks.scalar("v_imp", v_imp, low=0.0, low_open=True)
        try:
            t = (self.mass * v ** (1.0 - self.alpha) / self.k) ** (1.0 / (1.0 + self.alpha))
        except (OverflowError, ZeroDivisionError):
            t = math.inf
        return checks.finite("time_scale", t, "v_imp, mass or k")

    def collide(self, v_imp: float, end: str = "overlap", rtol: float = 1e-11) -> dict:
        """One collision by direct numerical integration (scipy DOP853) of the equation of
        motion in the given units, without any rescaling; ``end`` as in
        :mod:`granulargas.restitution`.
        Returns ``epsilon``, ``duration`` (time units of the law) and ``max_compression``
        (ξ where ξ' = 0).
        Accuracy about 1e-9 (the x^γ, x^α singularities at ξ = 0 limit it).

        ``v_imp`` > 0, with the time and length units T and vT of the collision within
        [1e-100, 1e100] (the integration works in the given units); ``rtol`` in [1e-13, 1e-3].
        Raises ``RuntimeError`` if the collision does not end within 200 T, or ends with
        ε below the accuracy 100 rtol (overdamped contacts creep back to ξ = 0).
        """
        checks.choice("end", end, checks.ALLOWED_ENDS)
        v = checks.scalar("v_imp", v_imp, low=0.0, low_open=True)
        rtol = checks.scalar("rtol", rtol, low=1e-13, high=1e-3)
        a, b, g, k, c, m = self.alpha, self.beta, self.gamma, self.k, self.c, self.mass
        t_unit = self.time_scale(v)
        x_unit = v * t_unit
        for name, unit in (("time unit", t_unit), ("length unit", x_unit)):
            if not 1e-100 <= unit <= 1e100:
                raise ValueError(
                    f"v_imp = {v!r} gives a collision {name} of {unit:.3g}; allowed: "
                    "[1e-100, 1e100] (rescale the units)"
                )

        def force(xi, u):
            xi = max(xi, 0.0)
            return k * xi**a + c * math.copysign(abs(u) ** b, u) * xi**g

        def rhs(_t, y):
            return [y[1], -force(y[0], y[1]) / m]

        def overlap(_t, y):
            return y[0]

        def total_force(_t, y):
            return force(y[0], y[1]) if y[1] < 0 else 1.0

        def turning(_t, y):
            return y[1]

        turning.terminal, turning.direction = False, -1
        overlap.terminal, overlap.direction = True, -1
        total_force.terminal, total_force.direction = True, -1
        t0 = 1e-9 * t_unit  # start just after contact: ξ = v t0 to O(t0^{1+min(α,γ)})
        sol = solve_ivp(
            rhs,
            (t0, 200.0 * t_unit),
            [v * t0, v],
            method="DOP853",
            rtol=rtol,
            atol=[rtol * x_unit * 1e-3, rtol * v * 1e-3],
            events=[overlap if end == "overlap" else total_force, turning],
        )
        if not sol.t_events[0].size:
            raise RuntimeError(
                "the collision did not end within 200 time units (overdamped contact?)"
            )
        eps = float(-sol.y_events[0][0][1] / v)
        if eps < 100 * rtol:
            # ξ crept back to 0 with a velocity at the solver's noise: no separation
            raise RuntimeError(
                f"the spheres do not separate (epsilon = {eps:.2g} is below the accuracy "
                f"{100 * rtol:.0e}; overdamped contact?)"
            )
        return {
            "epsilon": eps,
            "duration": float(sol.t_events[0][0]),
            "max_compression": float(sol.y_events[1][0][0]),
        }

    def epsilon(self, v_imp: float, end: str = "overlap", rtol: float = 1e-11) -> float:
        """ε of one collision by direct integration (:meth:`collide`)."""
        return self.collide(v_imp, end=end, rtol=rtol)["epsilon"]
