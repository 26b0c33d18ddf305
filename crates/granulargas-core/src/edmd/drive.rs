//! The forcing of a driven EDMD gas ([`Config::drive`]), as events: kicks of every particle
//! at a fixed interval.
//!
//! # The kicks
//! At a kick time t_k every event up to t_k is processed, every particle is brought to t_k
//! (the engine's synchronisation), every velocity gets the exact Ornstein–Uhlenbeck update
//! of the drive over the kick's interval Δt_k ([`Drive::ou`], in the stored velocity unit),
//! and every event is predicted afresh (the synchronisation's full re-prediction). The kicks
//! are applied in groups of consecutive storage slots (about [`KICK_GROUP`] particles each:
//! the storage is ordered by cell at every kick, so a group is a compact region of the box),
//! by [`forcing::kick`]: each group's mean kick is removed, so that its momentum (and the
//! gas's) is kept to rounding, and the kicks' variance restored, so that the heating is
//! exactly ξ0² per τ_c(0) per component in expectation. The groups depend on N alone (EDMD
//! runs on one thread); the Gaussian numbers of group g of kick k come from the stream
//! (seed, [`purpose::DRIVE`], k, g).
//!
//! # The interval
//! Kick k stands for the drive over an interval of length Δt_k centred on t_k: the first at
//! t_0 = Δt_0/2, then t_{k+1} = t_k + (Δt_k + Δt_{k+1})/2, so that the kicks' intervals tile
//! the time axis and the gas's temperature, a saw-tooth of relative height (ξ0²/u + 2γ) Δt_k,
//! is unbiased at its midpoints. With [`Config::kick_interval`] = 0, Δt_{k+1} is chosen at
//! kick k from the temperature then: [`KICK_MEAN_FREE_TIMES`] mean free times (τ_c(0)/u^{1/2}
//! each), shortened until the drive alone changes u by at most [`DRIVE_PER_KICK`] in it
//! ((ξ0²/u + 2γ) Δt, [`Drive::relative_rate`]); otherwise it is the given interval. The
//! splitting of collisions and drive is exact for an elastic gas (the kicks then compose to
//! the exact process) and its error vanishes with Δt_k (tested: the steady temperature and a2
//! at Δt, Δt/2 and Δt/4 agree within their statistics).
//!
//! The next kick's index, time and interval are part of the state (and of a driven run's
//! checkpoint: [`Edmd::save`]); a free run has its next kick at +inf and takes exactly the
//! free-cooling path.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::{dot, Config, Edmd};
use crate::checkpoint::{Reader, Writer};
use crate::error::{Error, Result};
use crate::forcing::{self, Drive};
use crate::rng::{self, purpose};

/// The default kick interval in mean free times at the current temperature: 1/4.
pub const KICK_MEAN_FREE_TIMES: f64 = 0.25;
/// The most the drive alone may change u (relative) in a default kick interval: 1/32.
pub const DRIVE_PER_KICK: f64 = 1.0 / 32.0;
/// The target size of a group of particles kicked together (its mean kick removed).
pub const KICK_GROUP: usize = 1024;
/// The largest kick interval accepted, τ_c(0).
pub const MAX_KICK_INTERVAL: f64 = 1e6;

/// The next kick: its index, its time (τ_c(0); +inf: none) and the length of its interval
/// (τ_c(0)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Kicks {
    pub(super) index: u64,
    pub(super) t: f64,
    pub(super) dt: f64,
}

impl Kicks {
    /// No kicks: free cooling.
    pub(super) const NONE: Kicks = Kicks {
        index: 0,
        t: f64::INFINITY,
        dt: 0.0,
    };
}

/// `kick_interval`: 0 (the default interval) or in (0, [`MAX_KICK_INTERVAL`]], and 0 without
/// a drive.
pub(super) fn check_kick_interval(dt: f64, drive: &Drive) -> Result<()> {
    if !(dt.is_finite() && (0.0..=MAX_KICK_INTERVAL).contains(&dt)) {
        return Err(Error::InvalidParameter {
            name: "kick_interval",
            value: dt,
            allowed: "0 (chosen from the temperature) or in (0, 1e6] (τ_c(0))",
        });
    }
    if dt > 0.0 && drive.is_free() {
        return Err(Error::InvalidParameter {
            name: "kick_interval",
            value: dt,
            allowed: "0 without a drive (there are no kicks)",
        });
    }
    Ok(())
}

impl Edmd {
    /// The interval of a kick chosen at temperature `u`, τ_c(0) (see the module docs).
    pub fn kick_interval_at(&self, u: f64) -> f64 {
        if self.cfg.kick_interval > 0.0 {
            return self.cfg.kick_interval;
        }
        let free = KICK_MEAN_FREE_TIMES / u.sqrt();
        let rate = self.cfg.drive.relative_rate(u);
        if rate > 0.0 {
            free.min(DRIVE_PER_KICK / rate)
        } else {
            free
        }
    }

    /// Kicks applied since t = 0.
    pub fn kicks(&self) -> u64 {
        self.kicks.index
    }

    /// The time of the next kick, τ_c(0) (+inf without a drive).
    pub fn next_kick(&self) -> f64 {
        self.kicks.t
    }

    /// The first kick of a run starting at t = 0 (none without a drive).
    pub(super) fn start_kicks(&mut self) {
        self.kicks = if self.cfg.drive.is_free() {
            Kicks::NONE
        } else {
            let dt = self.kick_interval_at(self.u());
            Kicks {
                index: 0,
                t: 0.5 * dt,
                dt,
            }
        };
    }

    /// The kick due now (every event before it processed): every particle brought to its
    /// time, kicked, and every event predicted afresh; the next one scheduled.
    pub(super) fn kick(&mut self) {
        let k = self.kicks;
        let c = self.internal(k.t).max(self.clock);
        self.clock = c;
        self.integrate_to(c);
        for h in &mut self.hot {
            for d in 0..3 {
                h.r[d] += h.v[d] * (c - h.t);
            }
            h.t = c;
        }
        let (a, s) = self.cfg.drive.ou(k.dt);
        let s = s / self.vs;
        let n = self.cfg.n;
        let groups = (n / KICK_GROUP).max(1);
        for g in 0..groups {
            let (lo, hi) = (g * n / groups, (g + 1) * n / groups);
            let mut r = rng::stream(self.cfg.seed, purpose::DRIVE, k.index, g as u64);
            forcing::kick(&mut self.hot[lo..hi], a, s, &mut r, |h| &mut h.v, |_, _| {});
        }
        self.sum_v2 = self.hot.iter().map(|h| dot(h.v, h.v)).sum();
        self.t_state = self.t_state.max(k.t);
        let next = self.kick_interval_at(self.u());
        self.kicks = Kicks {
            index: k.index + 1,
            t: k.t + 0.5 * (k.dt + next),
            dt: next,
        };
        // to the clock (a no-op now), the clock restarted, the velocity unit kept in range,
        // the storage ordered by cell, every event predicted afresh
        self.sync();
    }

    /// The drive's part of a checkpoint, after everything else and only for a driven run (a
    /// free run's checkpoint is that of an engine without drives).
    pub(super) fn write_drive(&self, w: &mut Writer) {
        if self.cfg.drive.is_free() {
            return;
        }
        w.f64(self.cfg.drive.friction);
        w.f64(self.cfg.drive.noise);
        w.f64(self.cfg.kick_interval);
        w.u64(self.kicks.index);
        w.f64(self.kicks.t);
        w.f64(self.kicks.dt);
    }
}

/// Read the rest of what [`Edmd::write_drive`] wrote after its first word, the friction: the
/// drive and the interval into `cfg`, and the next kick (checked against the state's time
/// `t_state`).
pub(super) fn read_drive(
    r: &mut Reader,
    cfg: &mut Config,
    t_state: f64,
    friction: f64,
) -> Result<Kicks> {
    cfg.drive = Drive {
        friction,
        noise: r.f64()?,
    };
    cfg.kick_interval = r.f64()?;
    let kicks = Kicks {
        index: r.u64()?,
        t: r.f64()?,
        dt: r.f64()?,
    };
    let bad = |m: &str| Err(Error::Checkpoint(m.to_string()));
    if cfg.drive.is_free() {
        return bad("a stored drive that does nothing");
    }
    if !(kicks.t.is_finite() && kicks.t >= t_state && kicks.dt > 0.0 && kicks.dt.is_finite()) {
        return bad("the next kick is not after the state's time or has no interval");
    }
    Ok(kicks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::restitution::Model;

    fn driven(drive: Drive, interval: f64) -> Config {
        let mut cfg = Config::new(2000, 0.05, Model::Constant { epsilon: 0.9 }, 3);
        cfg.drive = drive;
        cfg.kick_interval = interval;
        cfg.equilibration = 2.0;
        cfg
    }

    const WHITE: Drive = Drive {
        friction: 0.0,
        noise: 0.05,
    };

    #[test]
    fn the_default_interval_follows_the_temperature_and_the_drive() {
        let e = Edmd::new(driven(WHITE, 0.0)).unwrap();
        // weak drive: a quarter of a mean free time
        assert_eq!(e.kick_interval_at(4.0), 0.125);
        // strong relative to u: the drive changes u by 1/32 in it
        let dt = e.kick_interval_at(0.01);
        assert!((dt * 0.05 / 0.01 - DRIVE_PER_KICK).abs() < 1e-15, "{dt}");
        // the first kick is half an interval in
        assert_eq!(e.next_kick(), 0.5 * e.kick_interval_at(e.u()));
        assert!((e.next_kick() - 0.125).abs() < 1e-12);
        let fixed = Edmd::new(driven(WHITE, 0.01)).unwrap();
        assert_eq!(fixed.kick_interval_at(0.01), 0.01);
        assert_eq!(
            Edmd::new(driven(Drive::FREE, 0.0)).unwrap().next_kick(),
            f64::INFINITY
        );
    }

    #[test]
    fn a_bad_kick_interval_is_refused_naming_it() {
        for (drive, dt) in [
            (WHITE, -1.0),
            (WHITE, f64::NAN),
            (WHITE, f64::INFINITY),
            (WHITE, 2e6),
            (Drive::FREE, 0.1),
        ] {
            let err = Edmd::new(driven(drive, dt)).unwrap_err().to_string();
            assert!(err.contains("kick_interval"), "{err}");
        }
    }

    #[test]
    fn kicks_keep_the_momentum_and_tile_the_time_axis() {
        let mut e = Edmd::new(driven(WHITE, 0.0)).unwrap();
        let mut ends = 0.0;
        for _ in 0..20 {
            let k = e.kicks;
            assert!(
                (k.t - 0.5 * k.dt - ends).abs() < 1e-12,
                "{k:?} after {ends}"
            );
            ends = k.t + 0.5 * k.dt;
            e.advance(k.t, u64::MAX).unwrap();
            assert_eq!(e.kicks.index, k.index + 1);
        }
        let mut p = [0.0; 3];
        for v in e.velocities() {
            for d in 0..3 {
                p[d] += v[d];
            }
        }
        for x in p {
            assert!(x.abs() < 1e-10 * (2000.0f64).sqrt(), "{p:?}");
        }
    }
}
