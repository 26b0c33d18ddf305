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
    /// The allocator refused the memory of a state (instead of aborting the process).
    OutOfMemory(String),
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
            Error::Io(msg) | Error::OutOfMemory(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// `n` copies of `value`, or [`Error::OutOfMemory`] naming `what` where the allocator refuses
/// (`vec![value; n]` would abort the process, and a Python session with it).
pub fn try_filled<T: Clone>(what: &str, n: usize, value: T) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        let bytes = n as f64 * std::mem::size_of::<T>() as f64;
        Error::OutOfMemory(format!(
            "{what}: {:.3} GB for {n} entries could not be allocated",
            bytes / 1e9
        ))
    })?;
    v.resize(n, value);
    Ok(v)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_allocation_the_machine_cannot_give_is_an_error_not_an_abort() {
        // more bytes than any address space: refused by the allocator (no abort, no panic)
        let e = try_filled("the test state", usize::MAX / 64, [0.0f64; 3]).unwrap_err();
        assert!(matches!(&e, Error::OutOfMemory(m) if m.starts_with("the test state: ")));
        let v = try_filled("a small state", 5, 7u32).unwrap();
        assert_eq!(v, vec![7; 5]);
    }
}
