//! The observables both engines share: the [`Observation`] of a gas at one instant (each
//! engine adds its own counters in [`Observation::engine`]), the checks of its histogram's
//! `bins` and `c_max`, and the sums over particles behind it (the moments ⟨c^{2k}⟩ of the
//! reduced speed c = v/v0, the momentum, the mean-square displacement and the speed
//! histogram).
//!
//! The engines feed the sums particle by particle in their own order (DSMC in fixed segments,
//! added in order; EDMD in one pass over its storage), so each engine's floating-point sums
//! are its own and do not depend on the number of threads.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Result};

/// The largest number of histogram bins an observation accepts.
pub const MAX_BINS: usize = 1 << 20;

/// Sums over particles at one instant, and counters, for the observables. `E` holds what
/// only one engine observes ([`crate::dsmc::Extras`], [`crate::edmd::Extras`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation<E> {
    /// Time, τ_c(0).
    pub t: f64,
    /// Temperature u = T/T0 (of the velocities about their mean, which is zero to rounding).
    pub u: f64,
    /// ⟨c^2⟩, ⟨c^4⟩, ⟨c^6⟩, ⟨c^8⟩ with c = v/v0, v0 = (2T/m)^{1/2}.
    pub c_moments: [f64; 4],
    /// Mean-square displacement since t = 0: DSMC in T0 τ_c(0)²/m, EDMD of the unwrapped
    /// positions in σ².
    pub msd: f64,
    /// Total momentum per particle, (T0 m)^{1/2}.
    pub momentum: [f64; 3],
    /// Histogram of c on [0, c_max) in equal bins.
    pub histogram: Vec<u64>,
    /// Particles with c >= c_max.
    pub overflow: u64,
    /// Accepted collisions since t = 0 (all particles; 𝒩 = 2 · collisions / N).
    pub collisions: u64,
    /// Sum of ε over the collisions since t = 0.
    pub epsilon_sum: f64,
    /// Kinetic energy lost in collisions since t = 0, summed collision by collision, T0.
    pub energy_lost: f64,
    /// Kinetic energy now, T0 (Σ v²/2, m = 1).
    pub energy: f64,
    /// What only this engine observes.
    pub engine: E,
}

/// What an observation reports of an engine's state besides its sums over particles: the
/// same quantities in both engines, velocities in a stored unit `vscale` (T0/m)^{1/2}.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Totals {
    /// Time, τ_c(0).
    pub t: f64,
    /// Number of particles.
    pub n: usize,
    /// The stored velocity unit, (T0/m)^{1/2}.
    pub vscale: f64,
    /// Σ v² in stored units.
    pub sum_v2: f64,
    pub collisions: u64,
    pub epsilon_sum: f64,
    pub energy_lost: f64,
}

impl Totals {
    /// Temperature u = T/T0.
    #[inline]
    pub fn u(&self) -> f64 {
        self.vscale * self.vscale * self.sum_v2 / (3.0 * self.n as f64)
    }

    /// The speed scale of a histogram of `bins` equal bins of c on [0, `c_max`), after the
    /// checks of both.
    pub fn speeds(&self, bins: usize, c_max: f64) -> Result<Speeds> {
        if bins == 0 || bins > MAX_BINS {
            return Err(Error::InvalidParameter {
                name: "bins",
                value: bins as f64,
                allowed: "integer in [1, 2^20]",
            });
        }
        if !(c_max.is_finite() && c_max > 0.0) {
            return Err(Error::InvalidParameter {
                name: "c_max",
                value: c_max,
                allowed: "finite and > 0",
            });
        }
        // c² = v²/v0² with v0² = 2T: in stored units 2 T_s, T_s = Σv²/(3N).
        Ok(Speeds {
            inv_v0sq: 1.5 * self.n as f64 / self.sum_v2,
            width: c_max / bins as f64,
            bins,
        })
    }

    /// The observation of these totals with the particles' `sums` and the engine's own
    /// observables.
    pub fn observation<E>(&self, sums: Sums, engine: E) -> Observation<E> {
        let nf = self.n as f64;
        Observation {
            t: self.t,
            u: self.u(),
            c_moments: sums.m.map(|x| x / nf),
            msd: sums.r2 / nf,
            momentum: sums.p.map(|x| self.vscale * x / nf),
            histogram: sums.hist,
            overflow: sums.over,
            collisions: self.collisions,
            epsilon_sum: self.epsilon_sum,
            energy_lost: self.energy_lost,
            energy: 0.5 * self.vscale * self.vscale * self.sum_v2,
            engine,
        }
    }
}

/// The scale of the speed histogram: c² per stored v², and the bins.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Speeds {
    inv_v0sq: f64,
    width: f64,
    bins: usize,
}

/// Sums over particles: Σ c², c⁴, c⁶, c⁸, Σ |Δr|², Σ v (stored units) and the speed
/// histogram with its overflow.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sums {
    m: [f64; 4],
    r2: f64,
    p: [f64; 3],
    hist: Vec<u64>,
    over: u64,
}

impl Sums {
    /// Empty sums with the histogram of `speeds`.
    pub fn new(speeds: &Speeds) -> Sums {
        Sums {
            hist: vec![0; speeds.bins],
            ..Sums::default()
        }
    }

    /// Add one particle: its velocity `v` (stored units) and squared displacement `r2`.
    #[inline]
    pub fn add(&mut self, v: [f64; 3], r2: f64, speeds: &Speeds) {
        let c2 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * speeds.inv_v0sq;
        let c4 = c2 * c2;
        self.m[0] += c2;
        self.m[1] += c4;
        self.m[2] += c4 * c2;
        self.m[3] += c4 * c4;
        self.r2 += r2;
        for k in 0..3 {
            self.p[k] += v[k];
        }
        let bin = (c2.sqrt() / speeds.width) as usize;
        if bin < speeds.bins {
            self.hist[bin] += 1;
        } else {
            self.over += 1;
        }
    }
}

impl Sums {
    /// Add one particle of mass `m` (in the mean mass of a mixture): c² = m v² times the
    /// speed scale (c of the mixture's temperature) and the momentum m v; with m = 1 exactly
    /// [`Sums::add`].
    #[inline]
    pub fn add_mass(&mut self, v: [f64; 3], m: f64, r2: f64, speeds: &Speeds) {
        let c2 = m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * speeds.inv_v0sq;
        let c4 = c2 * c2;
        self.m[0] += c2;
        self.m[1] += c4;
        self.m[2] += c4 * c2;
        self.m[3] += c4 * c4;
        self.r2 += r2;
        for k in 0..3 {
            self.p[k] += m * v[k];
        }
        let bin = (c2.sqrt() / speeds.width) as usize;
        if bin < speeds.bins {
            self.hist[bin] += 1;
        } else {
            self.over += 1;
        }
    }
}

/// The sums of two sets of particles (the DSMC segments, added in order); the default, with
/// no histogram, is the neutral element.
impl std::ops::AddAssign for Sums {
    fn add_assign(&mut self, o: Sums) {
        for k in 0..4 {
            self.m[k] += o.m[k];
        }
        self.r2 += o.r2;
        self.over += o.over;
        for k in 0..3 {
            self.p[k] += o.p[k];
        }
        if self.hist.is_empty() {
            self.hist = o.hist;
        } else {
            for (a, b) in self.hist.iter_mut().zip(o.hist) {
                *a += b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn totals(n: usize, sum_v2: f64) -> Totals {
        Totals {
            t: 0.0,
            n,
            vscale: 1.0,
            sum_v2,
            collisions: 0,
            epsilon_sum: 0.0,
            energy_lost: 0.0,
        }
    }

    #[test]
    fn bins_and_c_max_are_checked() {
        let t = totals(2, 6.0);
        for bins in [0, MAX_BINS + 1] {
            assert!(matches!(
                t.speeds(bins, 5.0),
                Err(Error::InvalidParameter { name: "bins", .. })
            ));
        }
        for c_max in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                t.speeds(10, c_max),
                Err(Error::InvalidParameter { name: "c_max", .. })
            ));
        }
        assert!(t.speeds(MAX_BINS, 1e-300).is_ok());
    }

    /// Two particles at T = T0: c² = v²/2 each; the histogram counts them, the sums split
    /// into segments add up to the whole.
    #[test]
    fn sums_of_two_particles() {
        let t = totals(2, 6.0);
        let s = t.speeds(4, 2.0).unwrap();
        let (v1, v2) = ([1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]);
        let mut whole = Sums::new(&s);
        whole.add(v1, 4.0, &s);
        whole.add(v2, 0.0, &s);
        let mut parts = Sums::default();
        for (v, r2) in [(v1, 4.0), (v2, 0.0)] {
            let mut one = Sums::new(&s);
            one.add(v, r2, &s);
            parts += one;
        }
        let o = t.observation(whole, ());
        assert_eq!(o, t.observation(parts, ()));
        assert_eq!(o.c_moments, [1.5, 2.25, 3.375, 5.0625]);
        assert_eq!(o.msd, 2.0);
        assert_eq!(o.momentum, [0.0; 3]);
        // c = √1.5 ≈ 1.22 in bin [1, 1.5)
        assert_eq!((o.histogram, o.overflow), (vec![0, 0, 2, 0], 0));
        assert_eq!((o.u, o.energy), (1.0, 3.0));
    }
}
