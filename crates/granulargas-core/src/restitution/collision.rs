//! Exact integration of one viscoelastic Hertz collision, in dimensionless form.
//!
//! # The dimensionless collision
//! The normal compression ξ of two viscoelastic spheres obeys (paper, eqs. `eldiss`,
//! `Hertzlaw`)
//!
//! ```text
//! m_eff ξ'' = −ρ (ξ^{3/2} + (3/2) A ξ' ξ^{1/2}),   ξ(0) = 0,  ξ'(0) = v_imp .
//! ```
//!
//! With ξ = X x, t = (X / v_imp) τ and X = (m_eff v_imp² / ρ)^{2/5} the elastic term and the
//! inertia balance, and
//!
//! ```text
//! x'' = −x^{3/2} − β x' x^{1/2},   x(0) = 0,  x'(0) = 1,
//! β = (3/2) A (ρ/m_eff)^{2/5} v_imp^{1/5} = A κ^{2/5} v_imp^{1/5},
//! ```
//!
//! because κ = (3/2)^{5/2} ρ / m_eff for the paper's κ and ρ. The restitution coefficient
//! ε = −x'(τ_end) therefore depends on the material and the impact velocity only through β.
//!
//! # A singularity-free parametrisation
//! x^{1/2} is not analytic at x = 0, where every collision starts and (for `End::Overlap`)
//! ends, so a direct integration in τ loses its order there. With y = x^{1/2} ≥ 0, p = x' and
//! the new independent variable λ defined by dτ = 2 y dλ, the system becomes polynomial:
//!
//! ```text
//! dy/dλ = p,    dp/dλ = −2 y² (y² + β p),    dτ/dλ = 2 y,
//! ```
//!
//! analytic everywhere, including both ends and the turning point. It is integrated by the
//! Taylor-series method (the Taylor coefficients follow from Cauchy products, see [`taylor`]),
//! of order [`ORDER`], with steps chosen so that the truncated tail is below 1e-18; events are
//! located on the Taylor polynomial of the step. Hand-written because the method is a dozen lines
//! for a polynomial right-hand side and gives machine precision with exact event location,
//! which a general-purpose crate would not give us as directly.
//!
//! # End conditions
//! * [`End::Overlap`]: the collision ends when ξ returns to 0 (y = 0 with p < 0). Near the end
//!   the total force y²(y² + βp) is attractive, so ε is slightly smaller.
//! * [`End::Force`]: the collision ends when the total force vanishes, y² + βp = 0, and the
//!   spheres separate with the velocity of that instant (what clamped DEM codes compute).
//!
//! Since the right-hand side and the overlap condition are analytic in β, ε_overlap(β) is an
//! analytic function of β. The force condition is met at y ≈ (β ε)^{1/2}, and integrating the
//! attractive tail gives ε_force − ε_overlap = (4/15) β^{5/2} ε^{3/2} (1 + O(β^{5/2}))
//! = (4/15) β^{5/2} − (2/5) C1 β^{7/2} + O(β⁴).

use crate::error::{Error, Result};

/// Order of the Taylor method.
pub const ORDER: usize = 24;
/// Target for the last Taylor term of a step (state variables are O(1)).
const TAIL_TOL: f64 = 1e-18;
/// Largest step in λ (the Taylor tail rule alone decides in practice; near the end of a
/// strongly damped overlap collision p is tiny and λ runs long, so the cap must be loose).
const H_MAX: f64 = 1e3;
/// Safety bound on the number of steps (a collision takes a few dozen).
const MAX_STEPS: usize = 100_000;

/// When a collision ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum End {
    /// The total (elastic + dissipative) force returns to zero.
    Force,
    /// The compression ξ returns to zero.
    Overlap,
}

/// Result of one integrated collision, in the dimensionless units of the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Coefficient of normal restitution ε = −x'(τ_end), in (0, 1].
    pub epsilon: f64,
    /// Collision duration τ_end, in units of X / v_imp.
    pub duration: f64,
    /// Maximal compression x_max, in units of X = (m_eff v_imp² / ρ)^{2/5}.
    pub max_compression: f64,
    /// Compression x at the end (0 for [`End::Overlap`], β ε for [`End::Force`]), units of X.
    pub final_compression: f64,
    /// Energy dissipated by the viscous force, ∫ β x^{1/2} x'² dτ, in units of m_eff v_imp².
    /// Energy balance: 1/2 = ε²/2 + (2/5) x_end^{5/2} + dissipated_energy.
    pub dissipated_energy: f64,
    /// Number of Taylor steps taken.
    pub steps: usize,
}

/// Taylor coefficients of (y, p, τ − τ0, E_diss − E0) at a point, in λ.
struct Series {
    y: [f64; ORDER + 1],
    p: [f64; ORDER + 1],
    tau: [f64; ORDER + 1],
    diss: [f64; ORDER + 1],
}

/// Taylor coefficients of the polynomial system at (y0, p0) by the recurrences
/// z = y², y_{k+1} = p_k/(k+1), p_{k+1} = −2[(z z)_k + β (z p)_k]/(k+1), τ_{k+1} = 2 y_k/(k+1),
/// and the dissipated energy (units of m_eff v_imp²), dE/dτ = β x^{1/2} x'², i.e.
/// E_{k+1} = 2β (z p p)_k/(k+1).
fn taylor(y0: f64, p0: f64, beta: f64) -> Series {
    let mut s = Series {
        y: [0.0; ORDER + 1],
        p: [0.0; ORDER + 1],
        tau: [0.0; ORDER + 1],
        diss: [0.0; ORDER + 1],
    };
    let mut z = [0.0; ORDER + 1];
    let mut zp = [0.0; ORDER + 1];
    s.y[0] = y0;
    s.p[0] = p0;
    for k in 0..ORDER {
        z[k] = (0..=k).map(|j| s.y[j] * s.y[k - j]).sum();
        let zz: f64 = (0..=k).map(|j| z[j] * z[k - j]).sum();
        zp[k] = (0..=k).map(|j| z[j] * s.p[k - j]).sum();
        let zpp: f64 = (0..=k).map(|j| zp[j] * s.p[k - j]).sum();
        let kk = (k + 1) as f64;
        s.y[k + 1] = s.p[k] / kk;
        s.p[k + 1] = -2.0 * (zz + beta * zp[k]) / kk;
        s.tau[k + 1] = 2.0 * s.y[k] / kk;
        s.diss[k + 1] = 2.0 * beta * zpp / kk;
    }
    s
}

/// Horner evaluation of a Taylor polynomial and of its derivative at h.
fn horner(c: &[f64; ORDER + 1], h: f64) -> (f64, f64) {
    let mut v = c[ORDER];
    let mut d = 0.0;
    for k in (0..ORDER).rev() {
        d = d * h + v;
        v = v * h + c[k];
    }
    (v, d)
}

/// Step size from the size of the last Taylor terms (Jorba & Zou's rule). Six orders are
/// looked at, not two: at the start of a collision with small β the series is sparse (only
/// every fifth coefficient is nonzero for β = 0).
fn step_size(s: &Series) -> f64 {
    let mut h = H_MAX;
    for order in ORDER - 5..=ORDER {
        let c = s.y[order].abs().max(s.p[order].abs());
        if c > 0.0 {
            h = h.min((TAIL_TOL / c).powf(1.0 / order as f64));
        }
    }
    h
}

/// Root in (0, h] of a function given with its derivative, known to change sign from
/// `g(0) > 0` to `g(h) <= 0`: safeguarded Newton iteration (bisection when Newton leaves the
/// bracket).
fn root(g: impl Fn(f64) -> (f64, f64), h: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, h);
    let mut x = 0.5 * h;
    for _ in 0..200 {
        let (v, d) = g(x);
        if v > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - v / d;
        let next = if d != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 1e-17 * h.max(1e-300) || hi - lo <= f64::EPSILON * h {
            return next;
        }
        x = next;
    }
    x
}

/// Largest β accepted. ε falls as β^{-5/3} (force) and β^{-5} (overlap) for large β, to
/// 6e-4 and 5e-10 at β = 100; beyond, the overlap end creeps to ξ = 0 so slowly that the
/// integration would take millions of steps, and no collision of interest is there.
pub const BETA_LIMIT: f64 = 100.0;

/// Check 0 <= β <= [`BETA_LIMIT`].
pub fn check_beta(beta: f64) -> Result<f64> {
    if beta.is_finite() && (0.0..=BETA_LIMIT).contains(&beta) {
        Ok(beta)
    } else {
        Err(Error::InvalidParameter {
            name: "beta",
            value: beta,
            allowed: "[0, 100]",
        })
    }
}

/// Integrate one collision with dimensionless dissipation `beta` (see the module docs).
///
/// `beta` must lie in [0, [`BETA_LIMIT`]]; `beta = 0` is the elastic Hertz collision (ε = 1).
pub fn integrate(beta: f64, end: End) -> Result<Collision> {
    run(check_beta(beta)?, end)
}

/// The overlap-end collision continued analytically to negative β (a viscous force that feeds
/// energy in), for −1/2 <= β <= [`BETA_LIMIT`]. ε_overlap(β) is analytic at β = 0, so a fit
/// symmetric about 0 gives its Taylor coefficients well conditioned.
pub fn integrate_continued(beta: f64) -> Result<Collision> {
    if beta.is_finite() && (-0.5..=BETA_LIMIT).contains(&beta) {
        run(beta, End::Overlap)
    } else {
        Err(Error::InvalidParameter {
            name: "beta",
            value: beta,
            allowed: "[-0.5, 100]",
        })
    }
}

fn run(beta: f64, end: End) -> Result<Collision> {
    let (mut y, mut p, mut tau, mut diss) = (0.0_f64, 1.0_f64, 0.0_f64, 0.0_f64);
    let mut max_compression = f64::NAN;
    for step in 1..=MAX_STEPS {
        let s = taylor(y, p, beta);
        let h = step_size(&s);
        let (y_h, _) = horner(&s.y, h);
        let (p_h, _) = horner(&s.p, h);
        if p > 0.0 && p_h <= 0.0 {
            // Turning point inside this step: maximal compression.
            let lam = root(|l| horner(&s.p, l), h);
            max_compression = horner(&s.y, lam).0.powi(2);
        }
        let restitution = p <= 0.0 || p_h <= 0.0;
        // End events, as g(λ) > 0 before and g <= 0 after; the earliest root in the step wins.
        let mut end_at: Option<f64> = None;
        if restitution && y > 0.0 && y_h <= 0.0 {
            end_at = Some(root(|l| horner(&s.y, l), h));
        }
        if end == End::Force && beta != 0.0 {
            let g = |l: f64| {
                let (yv, yd) = horner(&s.y, l);
                let (pv, pd) = horner(&s.p, l);
                (yv * yv + beta * pv, 2.0 * yv * yd + beta * pd)
            };
            // Search up to the overlap root if there is one: beyond it y² grows again.
            let h_end = end_at.unwrap_or(h);
            let g0 = y * y + beta * p;
            if g0 > 0.0 && g(h_end).0 <= 0.0 {
                end_at = Some(root(g, h_end));
            }
        }
        if let Some(lam) = end_at {
            let y_end = horner(&s.y, lam).0.max(0.0);
            let mut epsilon = -horner(&s.p, lam).0;
            if beta >= 0.0 {
                // Energy balance makes ε ≤ 1 exact for β ≥ 0; the cap removes rounding only
                // (elastic: |ε − 1| ≈ 1e-15).
                epsilon = epsilon.min(1.0);
            }
            return Ok(Collision {
                epsilon,
                duration: tau + horner(&s.tau, lam).0,
                max_compression,
                final_compression: y_end * y_end,
                dissipated_energy: diss + horner(&s.diss, lam).0,
                steps: step,
            });
        }
        if p < 0.0 && p_h >= 0.0 {
            return Err(Error::NoConvergence(format!(
                "beta = {beta}: the spheres stop separating before the overlap vanishes"
            )));
        }
        y = y_h;
        p = p_h;
        tau += horner(&s.tau, h).0;
        diss += horner(&s.diss, h).0;
    }
    Err(Error::NoConvergence(format!(
        "beta = {beta}: collision not finished after {MAX_STEPS} steps"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_collision_is_elastic_and_symmetric() {
        for end in [End::Force, End::Overlap] {
            let c = integrate(0.0, end).unwrap();
            assert!((c.epsilon - 1.0).abs() < 1e-14, "{c:?}");
            // Energy: p²/2 + (2/5) x^{5/2} = 1/2 gives x_max = (5/4)^{2/5}.
            assert!((c.max_compression - 1.25_f64.powf(0.4)).abs() < 1e-14);
            // Duration 2 ∫_0^{x_max} dx / sqrt(1 − (4/5) x^{5/2})
            //   = 2 (5/4)^{2/5} (2/5) B(2/5, 1/2).
            let b = libm::tgamma(0.4) * libm::tgamma(0.5) / libm::tgamma(0.9);
            let expected = 2.0 * 1.25_f64.powf(0.4) * 0.4 * b;
            assert!(
                (c.duration - expected).abs() < 1e-12,
                "{} {}",
                c.duration,
                expected
            );
        }
    }

    #[test]
    fn energy_balance_of_dissipative_collision() {
        // 1/2 = ε²/2 + (2/5) x_end^{5/2} + ∫ β x^{1/2} x'² dτ, the last integrated alongside.
        for beta in [1e-3, 0.1, 1.0, 5.0, 50.0] {
            for end in [End::Force, End::Overlap] {
                let c = integrate(beta, end).unwrap();
                let balance = 0.5 * c.epsilon * c.epsilon
                    + 0.4 * c.final_compression.powf(2.5)
                    + c.dissipated_energy;
                assert!((balance - 0.5).abs() < 1e-13, "{beta} {end:?}: {balance}");
                if end == End::Force {
                    // the force vanishes at x = β ε
                    assert!((c.final_compression - beta * c.epsilon).abs() < 1e-13 * beta);
                }
            }
            let f = integrate(beta, End::Force).unwrap().epsilon;
            let o = integrate(beta, End::Overlap).unwrap().epsilon;
            assert!(o < f && f < 1.0 && o > 0.0, "beta {beta}: {o} {f}");
        }
    }

    #[test]
    fn large_beta_asymptotics_and_limit() {
        // ε_overlap ∝ β^{-5} and ε_force ∝ β^{-5/3} for large β.
        let o = |b: f64| integrate(b, End::Overlap).unwrap().epsilon;
        let f = |b: f64| integrate(b, End::Force).unwrap().epsilon;
        assert!((o(50.0) / o(100.0) / 32.0 - 1.0).abs() < 1e-3);
        assert!((f(50.0) / f(100.0) / 2f64.powf(5.0 / 3.0) - 1.0).abs() < 0.05);
        assert!(integrate(100.5, End::Force).is_err());
    }

    #[test]
    fn continuation_to_negative_beta() {
        let c = integrate_continued(-0.1).unwrap();
        assert!(c.epsilon > 1.0);
        let h = 1e-4;
        let slope = (integrate_continued(h).unwrap().epsilon
            - integrate_continued(-h).unwrap().epsilon)
            / (2.0 * h);
        assert!((slope + super::super::c1()).abs() < 1e-7, "{slope}");
        assert!(integrate_continued(-0.6).is_err());
    }

    #[test]
    fn first_order_matches_closed_form() {
        let beta = 1e-6;
        let c1 = super::super::c1();
        for end in [End::Force, End::Overlap] {
            let e = integrate(beta, end).unwrap().epsilon;
            let second = 1.0 - c1 * beta + super::super::c2() * beta * beta;
            assert!((e - second).abs() < 1e-14, "{end:?}: {e} vs {second}");
        }
    }

    #[test]
    fn invalid_beta_is_an_error() {
        for b in [-1.0, f64::NAN, f64::INFINITY, 1e6] {
            assert!(integrate(b, End::Force).is_err());
        }
    }
}
