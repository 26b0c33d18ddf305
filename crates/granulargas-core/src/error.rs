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
    /// A value outside a range that is known only at run time, e.g. the impact speeds a
    /// restitution law's table covers; displayed as [`Error::InvalidParameter`].
    OutOfRange {
        /// Name of the quantity, as in the public API.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Human-readable allowed range.
        allowed: String,
    },
    /// A restitution law that cannot be used: its source failed, or gave a value that is no
    /// restitution coefficient (the message names the speed and the value).
    InvalidLaw(String),
    /// A numerical procedure did not converge (should not happen for valid input).
    NoConvergence(String),
    /// The dynamics cannot go on as asked: an EDMD gas in inelastic collapse (the message
    /// says what was seen and what avoids it).
    Collapse(String),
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
            } => out_of_range(f, name, *value, allowed),
            Error::OutOfRange {
                name,
                value,
                allowed,
            } => out_of_range(f, name, *value, allowed),
            Error::InvalidLaw(msg) => write!(f, "{msg}"),
            Error::NoConvergence(msg) => write!(f, "no convergence: {msg}"),
            Error::Collapse(msg) => write!(f, "{msg}"),
            Error::Checkpoint(msg) => write!(f, "checkpoint refused: {msg}"),
            Error::Io(msg) | Error::OutOfMemory(msg) => write!(f, "{msg}"),
        }
    }
}

/// "name = value is out of range; allowed: …", with plain decimals for ordinary magnitudes
/// and scientific notation otherwise.
fn out_of_range(f: &mut fmt::Formatter<'_>, name: &str, value: f64, allowed: &str) -> fmt::Result {
    let a = value.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
        write!(f, "{name} = {value} is out of range; allowed: {allowed}")
    } else {
        write!(f, "{name} = {value:e} is out of range; allowed: {allowed}")
    }
}

/// A number for a message: plain decimals for ordinary magnitudes, scientific notation
/// otherwise (as [`Error`]'s display writes values).
pub fn number(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl std::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// The particle count `n` in [2, `max`], or the error naming `n_particles` and `allowed`
/// (each engine has its own upper bound: the widths of its indices).
pub(crate) fn check_particle_count(n: usize, max: usize, allowed: &'static str) -> Result<()> {
    if n < 2 || n > max {
        return Err(Error::InvalidParameter {
            name: "n_particles",
            value: n as f64,
            allowed,
        });
    }
    Ok(())
}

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

/// Check that every coordinate of the per-particle vectors `rows` (the parameter `name`) is
/// finite.
pub(crate) fn check_finite(name: &'static str, rows: &[[f64; 3]]) -> Result<()> {
    match rows.iter().flatten().find(|x| !x.is_finite()) {
        Some(&value) => Err(Error::InvalidParameter {
            name,
            value,
            allowed: "finite numbers",
        }),
        None => Ok(()),
    }
}

/// Check that the given velocities of `n` particles, with sum `p` and Σ v² `sum_v2`, have zero
/// mean to |mean| <= 1e-9 rms: u and the Sonine coefficients are those of the peculiar
/// velocity, the gas is simulated in its centre-of-mass frame.
pub(crate) fn check_zero_mean(p: [f64; 3], sum_v2: f64, n: usize) -> Result<()> {
    let nf = n as f64;
    let bulk = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() / nf;
    if bulk > 1e-9 * (sum_v2 / nf).sqrt() {
        return Err(Error::InvalidParameter {
            name: "velocities",
            value: bulk,
            allowed: "zero mean velocity (|mean| <= 1e-9 rms; normalise=true shifts it)",
        });
    }
    Ok(())
}

/// Check the target time `t` of an engine's `advance` from time `now`: finite and not in the
/// past.
pub(crate) fn check_target_time(t: f64, now: f64) -> Result<()> {
    if t.is_finite() && t >= now {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "t",
            value: t,
            allowed: "finite and >= the current time",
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

    #[test]
    fn shared_checks_name_the_parameter() {
        let name = |r: Result<()>| match r {
            Err(Error::InvalidParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        assert!(check_finite("velocities", &[[1.0, -2.0, 0.0]]).is_ok());
        assert_eq!(
            name(check_finite("positions", &[[0.0, f64::NAN, 1.0]])),
            "positions"
        );
        assert!(check_zero_mean([0.0; 3], 3.0, 1).is_ok());
        assert_eq!(
            name(check_zero_mean([1e-3, 0.0, 0.0], 3.0, 1)),
            "velocities"
        );
        assert!(check_target_time(1.0, 1.0).is_ok());
        for t in [0.5, f64::NAN, f64::INFINITY] {
            assert_eq!(name(check_target_time(t, 1.0)), "t");
        }
    }
}
