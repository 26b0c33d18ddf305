//! Fast evaluator of the exact ε(β): a piecewise Chebyshev interpolant in s = √β, built once
//! from the integrator.
//!
//! # Why √β
//! ε_force(β) contains a term (4/15) β^{5/2} (see [`super::collision`]), so its third
//! derivative in β is unbounded at β = 0; in s = √β both end conditions are smooth, and one
//! uniform grid serves the whole range.
//!
//! # Construction and error bound
//! [0, s_max] is cut into [`PANELS`] equal panels. On each panel the exact ε is computed at
//! M = [`NODES`] Chebyshev points of the first kind and converted to Chebyshev coefficients
//! c_0 … c_{M−1} (discrete cosine transform). Only c_0 … c_[`DEGREE`] are kept. For |t| ≤ 1 the
//! error of the kept sum is bounded by
//!
//! ```text
//! |ε − Σ_{k≤d} c_k T_k| ≤ Σ_{d<k<M} |c_k| + 2 Σ_{k≥M} |a_k| + e_int,
//! ```
//!
//! (|T_k| ≤ 1; the aliasing of the unresolved coefficients a_k, k ≥ M, into the computed ones
//! is at most their sum). This is an *a-posteriori* bound, not a proof: the coefficients of the
//! analytic ε decay geometrically, and the unresolved tail is estimated as a geometric series
//! from the last computed coefficient with the decay ratio measured over the second half of the
//! computed ones (at most 1/2), times a safety factor 10; e_int = 1e-13 is the integrator's
//! relative accuracy as checked against mpmath in the test suite. [`Table::error_bound`] is the
//! maximum of this over the panels plus the floating-point error of the Clenshaw sum; the
//! tests check it against the integrator at random points and require it below 1e-9.
//!
//! Written by hand: the interpolant is twenty lines, and the hot loop of the engines must
//! inline it.

use std::sync::OnceLock;

use super::collision::{integrate, End};
use crate::error::{Error, Result};

/// Number of panels on [0, s_max].
pub const PANELS: usize = 32;
/// Degree of the Chebyshev polynomial kept per panel.
pub const DEGREE: usize = 9;
/// Number of Chebyshev nodes per panel (used for the error bound).
pub const NODES: usize = 2 * DEGREE + 2;
/// Upper end of the default tables, in β.
pub const BETA_MAX: f64 = 16.0;

/// Piecewise Chebyshev interpolant of the exact ε(β) for one end condition.
#[derive(Debug, Clone)]
pub struct Table {
    end: End,
    s_max: f64,
    inv_h: f64,
    coef: Vec<[f64; DEGREE + 1]>,
    error_bound: f64,
}

impl Table {
    /// Build the table for `end` on β ∈ [0, `beta_max`] with `panels` panels.
    pub fn build(end: End, beta_max: f64, panels: usize) -> Result<Table> {
        if !(beta_max.is_finite() && beta_max > 0.0) {
            return Err(Error::InvalidParameter {
                name: "beta_max",
                value: beta_max,
                allowed: "finite and > 0",
            });
        }
        if panels == 0 {
            return Err(Error::InvalidParameter {
                name: "panels",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        let s_max = beta_max.sqrt();
        let h = s_max / panels as f64;
        let m = NODES as f64;
        let mut coef = Vec::with_capacity(panels);
        let mut bound: f64 = 0.0;
        for i in 0..panels {
            let mid = (i as f64 + 0.5) * h;
            let mut f = [0.0; NODES];
            for (j, fj) in f.iter_mut().enumerate() {
                let t = (std::f64::consts::PI * (j as f64 + 0.5) / m).cos();
                let s = mid + 0.5 * h * t;
                *fj = integrate(s * s, end)?.epsilon;
            }
            let mut c = [0.0; NODES];
            for (k, ck) in c.iter_mut().enumerate() {
                let sum: f64 = f
                    .iter()
                    .enumerate()
                    .map(|(j, fj)| {
                        fj * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / m).cos()
                    })
                    .sum();
                *ck = 2.0 * sum / m;
            }
            c[0] *= 0.5;
            // Truncation: the dropped computed coefficients ...
            let dropped: f64 = c[DEGREE + 1..].iter().map(|x| x.abs()).sum();
            // ... and the unresolved tail: geometric with the ratio measured over the last
            // half of the computed coefficients (at most 1/2), started at the last one.
            let (a, b) = (c[NODES / 2].abs(), c[NODES - 1].abs());
            let ratio = if a > 0.0 {
                (b / a).powf(1.0 / (NODES - 1 - NODES / 2) as f64).min(0.5)
            } else {
                0.5
            };
            let tail = 10.0 * 2.0 * b.max(1e-17) * ratio / (1.0 - ratio);
            bound = bound.max(dropped + tail);
            let mut kept = [0.0; DEGREE + 1];
            kept.copy_from_slice(&c[..=DEGREE]);
            coef.push(kept);
        }
        // Integrator error and the rounding of a (DEGREE+1)-term Clenshaw sum of O(1) terms.
        let error_bound = bound + 1e-13 + 4.0 * (DEGREE as f64 + 1.0) * f64::EPSILON;
        Ok(Table {
            end,
            s_max,
            inv_h: 1.0 / h,
            coef,
            error_bound,
        })
    }

    /// The table of `end` shared by the whole process, built on first use
    /// (β ∈ [0, [`BETA_MAX`]], [`PANELS`] panels).
    pub fn shared(end: End) -> &'static Table {
        static FORCE: OnceLock<Table> = OnceLock::new();
        static OVERLAP: OnceLock<Table> = OnceLock::new();
        let cell = match end {
            End::Force => &FORCE,
            End::Overlap => &OVERLAP,
        };
        cell.get_or_init(|| {
            Table::build(end, BETA_MAX, PANELS).expect("the integrator converges on [0, 16]")
        })
    }

    /// The end condition tabulated.
    pub fn end(&self) -> End {
        self.end
    }

    /// Largest β covered.
    pub fn beta_max(&self) -> f64 {
        self.s_max * self.s_max
    }

    /// Bound on |table − exact| over [0, beta_max] (see the module docs).
    pub fn error_bound(&self) -> f64 {
        self.error_bound
    }

    /// ε(β) for β in [0, beta_max]; the caller guarantees the range (values outside are
    /// clamped to the nearest panel, i.e. extrapolated). The result is capped at 1: ε ≤ 1 holds
    /// exactly, and the cap moves no value by more than the error bound.
    #[inline]
    pub fn eval(&self, beta: f64) -> f64 {
        self.eval_sqrt(beta.sqrt())
    }

    /// ε as a function of s = √β (the table's own variable), s in [0, √beta_max]; as
    /// [`Table::eval`] otherwise.
    #[inline]
    pub fn eval_sqrt(&self, s: f64) -> f64 {
        let x = s * self.inv_h;
        let i = (x as usize).min(self.coef.len() - 1);
        let t = 2.0 * (x - i as f64) - 1.0;
        let c = &self.coef[i];
        // Clenshaw recurrence for Σ c_k T_k(t).
        let (mut b1, mut b2) = (0.0, 0.0);
        for &ck in c[1..].iter().rev() {
            let b0 = 2.0 * t * b1 - b2 + ck;
            b2 = b1;
            b1 = b0;
        }
        (t * b1 - b2 + c[0]).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_integrator_and_bound_is_small() {
        for end in [End::Force, End::Overlap] {
            let t = Table::shared(end);
            eprintln!("{end:?}: error bound {:e}", t.error_bound());
            assert!(t.error_bound() < 1e-9, "{end:?}: bound {}", t.error_bound());
            let mut worst: f64 = 0.0;
            // Deterministic quasi-random points, dense near 0 and at panel edges.
            for k in 0..2000 {
                let u = ((k as f64) * 0.618_033_988_749_895).fract();
                let beta = BETA_MAX * u * u;
                let e = integrate(beta, end).unwrap().epsilon;
                worst = worst.max((t.eval(beta) - e).abs());
            }
            assert!(
                worst <= t.error_bound(),
                "{end:?}: {worst} > {}",
                t.error_bound()
            );
        }
    }
}
