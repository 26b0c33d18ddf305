//! The coefficient of normal restitution ε of viscoelastic spheres (paper, section 2).
//!
//! Everything here is dimensionless: ε is a function of β = A κ^{2/5} v_imp^{1/5} only
//! (see [`collision`] for the derivation). Four evaluators:
//!
//! * [`series`]: the paper's second-order expansion 1 − C1 β + C2 β² (eq. `epsC1C2`);
//! * [`pade`]: the Padé approximant of Müller & Pöschel, PRE 84, 021302 (2011), in √β;
//! * [`collision::integrate`]: exact integration of the collision, for either [`End`];
//! * [`table::Table`]: a piecewise-Chebyshev interpolant of the exact ε, built once from the
//!   integrator, for the engines (tens of millions of evaluations per second).
//!
//! [`Model`] is the restitution law the engines and the kinetic theory share: constant,
//! viscoelastic, or any law ε(v_imp) with 0 < ε <= 1 given by its values ([`LawTable`]).

pub mod collision;
pub mod law_table;
pub mod table;
pub mod wtable;

pub use collision::{check_beta, integrate, integrate_continued, Collision, End, BETA_LIMIT};
pub use law_table::{LawTable, Outside};
pub use table::Table;
pub use wtable::WTable;

use crate::error::{Error, Result};
use std::sync::Arc;

/// C1 = Γ(3/5) √π / (2^{1/5} 5^{2/5} Γ(21/10)) (paper, eq. `C1C2`).
///
/// Derivation: to first order in β the energy lost is
/// ΔE = β ∫ x^{1/2} x'² dτ = 2β ∫_0^{x_max} x^{1/2} (1 − (4/5) x^{5/2})^{1/2} dx
///    = (4/5) (5/4)^{3/5} B(3/5, 3/2) β, and ε = 1 − ΔE + O(β²).
pub fn c1() -> f64 {
    libm::tgamma(0.6) * std::f64::consts::PI.sqrt()
        / (2f64.powf(0.2) * 5f64.powf(0.4) * libm::tgamma(2.1))
}

/// C2 = (3/5) C1² (paper, eq. `C1C2`; confirmed numerically in the tests).
pub fn c2() -> f64 {
    0.6 * c1() * c1()
}

/// The paper's second-order series ε ≈ 1 − C1 β + C2 β² (valid for β ≲ 0.3; it is not a
/// restitution coefficient for large β: it has a minimum at β = 5/(6 C1)).
pub fn series(beta: f64) -> f64 {
    1.0 - c1() * beta + c2() * beta * beta
}

/// Numerator coefficients of the Padé approximant of Müller & Pöschel (2011), in s = √β.
/// Typed as published: the paper under reproduction does not contain them.
const PADE_NUM: [f64; 4] = [1.0, 1.07232, 0.574198, 0.141552];
/// Denominator coefficients of the Padé approximant, in s = √β.
const PADE_DEN: [f64; 7] = [1.0, 1.07232, 1.72765, 1.37842, 1.19449, 0.467273, 0.235585];

/// Padé approximant [3/6] in s = √β of the exact ε (end = force), Müller & Pöschel (2011).
pub fn pade(beta: f64) -> f64 {
    let s = beta.sqrt();
    let poly = |c: &[f64]| c.iter().rev().fold(0.0, |acc, &a| acc * s + a);
    poly(&PADE_NUM) / poly(&PADE_DEN)
}

/// How ε(β) is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// [`series`].
    Series,
    /// [`pade`].
    Pade,
    /// The exact ε; in a [`Model`] through the fast [`Table`] (falls back to the integrator
    /// beyond the table's range).
    Exact,
}

/// Largest β at which the second-order series still decreases, 5/(6 C1); beyond it the series
/// is no restitution coefficient (it rises above 1 from β = 5/(3 C1)).
pub fn series_beta_max() -> f64 {
    5.0 / (6.0 * c1())
}

/// Exact ε(β) through the shared table of `end` (integrator beyond the table's range).
pub fn exact_fast(beta: f64, end: End) -> Result<f64> {
    let beta = check_beta(beta)?;
    let t = Table::shared(end);
    if beta <= t.beta_max() {
        Ok(t.eval(beta))
    } else {
        Ok(integrate(beta, end)?.epsilon)
    }
}

/// ε(β) by `method`, for β in [0, [`BETA_LIMIT`]]; `end` matters for [`Method::Exact`] only.
/// The series is returned as it is, also where it is no restitution coefficient.
pub fn epsilon(beta: f64, method: Method, end: End) -> Result<f64> {
    let beta = check_beta(beta)?;
    match method {
        Method::Series => Ok(series(beta)),
        Method::Pade => Ok(pade(beta)),
        Method::Exact => exact_fast(beta, end),
    }
}

/// A restitution law ε(v_imp), in the paper's reduced units (m = 1, T0 = 1: velocities in units
/// of (T0/m)^{1/2}).
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// Constant ε in (0, 1].
    Constant {
        /// The restitution coefficient.
        epsilon: f64,
    },
    /// Viscoelastic spheres: ε = ε(β) with β = δ v_imp^{1/5}.
    Viscoelastic {
        /// The dissipative parameter δ = A κ^{2/5} (T0/m)^{1/10} (dimensionless, ≥ 0).
        delta: f64,
        /// How ε(β) is evaluated.
        method: Method,
        /// End condition of the exact collision.
        end: End,
    },
    /// Any law with 0 < ε <= 1, tabulated in w = v_imp² ([`LawTable`]; shared, immutable).
    Table(Arc<LawTable>),
}

impl Model {
    /// A constant restitution coefficient; `epsilon` must lie in (0, 1].
    pub fn constant(epsilon: f64) -> Result<Model> {
        if epsilon.is_finite() && epsilon > 0.0 && epsilon <= 1.0 {
            Ok(Model::Constant { epsilon })
        } else {
            Err(Error::InvalidParameter {
                name: "epsilon",
                value: epsilon,
                allowed: "(0, 1]",
            })
        }
    }

    /// A viscoelastic law; `delta` must be finite and `>= 0`.
    pub fn viscoelastic(delta: f64, method: Method, end: End) -> Result<Model> {
        let delta = crate::error::check_nonnegative("delta", delta)?;
        if method == Method::Exact {
            // Build the table now, not inside the first collision of a run.
            let _ = Table::shared(end);
        }
        Ok(Model::Viscoelastic { delta, method, end })
    }

    /// Check a model whose fields were set directly (not by [`Model::constant`] or
    /// [`Model::viscoelastic`]), as an engine's parameters: the same ranges.
    /// A table's values are checked when it is built (or read from a checkpoint).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Model::Constant { epsilon } => {
                Model::constant(epsilon)?;
            }
            Model::Viscoelastic { delta, .. } => {
                crate::error::check_nonnegative("delta", delta)?;
            }
            Model::Table(_) => {}
        }
        Ok(())
    }

    /// ε at impact velocity `v_imp` (reduced units, `>= 0`). A viscoelastic model refuses
    /// impacts with β = δ v^{1/5} > [`BETA_LIMIT`], and, with [`Method::Series`], beyond
    /// [`series_beta_max`], where the series would not dissipate energy correctly; a table
    /// with [`Outside::Refuse`] refuses impacts outside its range.
    #[inline]
    pub fn epsilon(&self, v_imp: f64) -> Result<f64> {
        let v = crate::error::check_nonnegative("v_imp", v_imp)?;
        match *self {
            Model::Constant { epsilon } => Ok(epsilon),
            Model::Table(ref t) => t.eval(v * v),
            Model::Viscoelastic { delta, method, end } => {
                let beta = delta * v.powf(0.2);
                if method == Method::Series && beta > series_beta_max() {
                    return Err(Error::InvalidParameter {
                        name: "beta",
                        value: beta,
                        allowed: "[0, 5/(6 C1) ≈ 0.7226] for the series",
                    });
                }
                epsilon(beta, method, end)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pade_expands_like_the_series() {
        // h1 = 0 and h2 = −C1 to the printed digits of the Padé coefficients.
        let b = 1e-6;
        assert!(((1.0 - pade(b)) / b - c1()).abs() < 2e-5);
    }

    #[test]
    fn models_validate_and_evaluate() {
        assert!(Model::constant(0.0).is_err());
        assert!(Model::constant(1.1).is_err());
        assert!(Model::viscoelastic(-0.1, Method::Exact, End::Force).is_err());
        let m = Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
        let direct = integrate(0.1 * 2f64.powf(0.2), End::Force).unwrap().epsilon;
        assert!((m.epsilon(2.0).unwrap() - direct).abs() < 1e-12);
        assert!(m.epsilon(-1.0).is_err());
        assert!(m.epsilon(1e20).is_err()); // β > 100
        let series = Model::viscoelastic(0.5, Method::Series, End::Force).unwrap();
        assert!(series.epsilon(1.0).is_ok());
        assert!(series.epsilon(10.0).is_err()); // β = 0.79 > 5/(6 C1)
        assert_eq!(Model::constant(0.8).unwrap().epsilon(3.0).unwrap(), 0.8);
        // a model set field by field is checked as its constructor checks it
        assert!(m.validate().is_ok() && Model::Constant { epsilon: 1.0 }.validate().is_ok());
        assert!(Model::Constant { epsilon: 0.0 }.validate().is_err());
        let bad = Model::Viscoelastic {
            delta: f64::NAN,
            method: Method::Exact,
            end: End::Force,
        };
        assert!(bad.validate().is_err());
    }
}
