//! Errors of the core: every fallible public function returns [`Result`], never panics on
//! user input. The bindings turn an [`Error::InvalidParameter`] into a Python `ValueError`.

use std::fmt;

/// Error type of granulargas-core.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A parameter lies outside its allowed range (or is NaN).
    InvalidParameter {
        /// Name of the parameter, as in the public API.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Human-readable allowed range, e.g. `"[0, inf)"`.
        allowed: &'static str,
    },
    /// A numerical procedure did not converge (should not happen for valid input).
    NoConvergence(String),
    /// A checkpoint file is not one this version can load (foreign, truncated, corrupted or
    /// of another format version), or does not match the run it is loaded into.
    Checkpoint(String),
    /// Reading or writing a file failed.
    Io(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter {
                name,
                value,
                allowed,
            } => {
                // plain decimals for ordinary magnitudes, scientific notation otherwise
                let a = value.abs();
                if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
                    write!(f, "{name} = {value} is out of range; allowed: {allowed}")
                } else {
                    write!(f, "{name} = {value:e} is out of range; allowed: {allowed}")
                }
            }
            Error::NoConvergence(msg) => write!(f, "no convergence: {msg}"),
            Error::Checkpoint(msg) => write!(f, "checkpoint refused: {msg}"),
            Error::Io(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Check that `value` is finite and `>= 0`.
pub fn check_nonnegative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            allowed: "finite and >= 0",
        })
    }
}
