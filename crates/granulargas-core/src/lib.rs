//! # granulargas-core
//!
//! Pure-Rust core of granulargas (no Python bindings): the restitution coefficient of
//! viscoelastic spheres and, in later modules, the collision rules and simulation engines.
//!
//! Vocabulary follows Brilliantov & Pöschel, *Granular Gases with Impact-velocity Dependent
//! Restitution Coefficient*, LNP 564 (2000): `epsilon` is the coefficient of normal
//! restitution, `beta = A κ^{2/5} v_imp^{1/5}` its dimensionless argument, `delta` the
//! dissipative parameter of the gas in reduced units.

pub mod checkpoint;
pub mod dsmc;
pub mod edmd;
pub mod error;
pub mod forcing;
mod mem;
pub mod observables;
pub mod restitution;
pub mod rng;
pub mod rules;

pub use error::{Error, Result};
