//! Direct Simulation Monte Carlo of the homogeneous cooling state: a stochastic solution of
//! the homogeneous Enskog–Boltzmann equation of the paper (eq. `Boltzmann`), for any
//! restitution [`Model`].
//!
//! # Units
//! Masses m = 1, velocities in (T0/m)^{1/2}, time in τ_c(0) with
//! τ_c(0)^{-1} = 4 π^{1/2} g2(σ) σ² n T0^{1/2} (paper, eq. `tauc0`): a Maxwellian gas at
//! T = T0 has one collision per particle per unit time. Positions (for the mean-square
//! displacement) are in (T0/m)^{1/2} τ_c(0). The packing fraction and g2(σ) only convert these
//! units to σ; they do not enter the dynamics of the homogeneous state.
//!
//! # The stochastic process
//! A pair (i, j) collides at rate k_ij = (π^{1/2}/4) |v_i − v_j| / (M − 1), with e drawn
//! from the density ∝ |ĝ·e| (see [`rules::normal_part`]): integrating the hard-sphere kernel
//! |g·e| Θ(g·e) over e gives π|g|, and the prefactor makes the Maxwellian collision frequency
//! (π^{1/2}/4)⟨|g|⟩ = 1 at T = T0. The process is simulated exactly (no time-step error in the
//! velocities) by uniformisation: candidate pairs arrive as a Poisson process with the
//! majorant rate Λ = M (π^{1/2}/8) g_max and are accepted with probability |g|/g_max. The
//! majorant g_max = s1 + s2, the two largest speeds in the block, bounds every |v_i − v_j|
//! strictly; it is raised at once when a collision creates a faster particle, so the
//! acceptance is exact, not Bird's estimated maximum.
//!
//! # Blocks and mixing
//! To keep the working set in cache, M ≈ `block_size` particles collide among themselves in
//! one step, and the blocks are drawn afresh every step: the particle array is cut into
//! chunks of [`CHUNK`] particles, the chunks are permuted at random, and each block gathers
//! its chunks transposed into a contiguous buffer (particle k of its c-th chunk to position
//! k K + c), so that the next step's chunks hold particles of 16 different chunks. Two
//! particles of one block share a block again in the next step with probability
//! ≈ 1/B + 15/(M − 1) (their new chunk-mates). The rate normalisation by M − 1 gives every
//! particle its full collision frequency. A step is about `collisions_per_step` collisions per
//! particle; within a step a block is a closed system of M particles, whose finite-M
//! correlations bias a2 when collisions_per_step/M is large (measured: −7 % at 10/64), so the
//! ratio is limited to [`MAX_COLLISIONS_PER_BLOCK_PARTICLE`] (the defaults use 4/2048). For
//! N < 2 `block_size` there is a single block: the exact Kac process of N particles, where
//! the step does not matter. The tests check that block size and step length within the
//! limits do not bias a2.
//!
//! # Cooling
//! Velocities are stored in a unit `vscale` (T0/m)^{1/2} that follows the temperature: when
//! the stored temperature leaves [1/4, 4] all velocities are multiplied by a power of two
//! (exact in floating point) and `vscale` by its inverse; δ of the viscoelastic law is
//! rescaled by vscale^{1/5} ([`Restitution::new`]). Stored velocities stay O(1) however far the
//! gas cools, and the acceptance rate is independent of the temperature.
//!
//! # Driven gases
//! A [`Drive`] (friction γ, noise ξ0²; [`crate::forcing`]) acts between the collisions by
//! Strang splitting: in each step of length dt every block collides for dt/2, then each of
//! its particles gets the exact Ornstein–Uhlenbeck update over dt (v ← a v + σ N(0, 1), the
//! kicks' mean over the block removed and the variance restored, so that every block keeps
//! its momentum to rounding and the heating is exactly ξ0² per τ_c(0) per component in
//! expectation), then collides for dt/2 more (the candidates' Poisson process restarts at
//! dt/2 with the majorant of the kicked velocities, exact by its lack of memory). The
//! splitting error of a step is O(dt²) per unit time; the step follows the actual temperature
//! (`collisions_per_step`/u^{1/2}) and, with a drive, is shortened until the drive alone
//! changes u by at most [`DRIVE_PER_COLLISION`] × `collisions_per_step` in it, relative
//! ((ξ0²/u + 2γ) dt: 1/4 with the default 4 collisions per step), and the drive acts in up to
//! 4 kicks per step ([`DRIVE_PER_KICK`]: at most 1/16 each), between which the block
//! collides. The drive then changes the
//! temperature in a step no more than the collisions do (in a steady state of white noise
//! the heating per step equals the cooling per step), so halving `collisions_per_step`
//! halves every step, and the splitting's error vanishes with it (tested). The kicks draw
//! from their own stream (seed, drive, step, block); a free run draws nothing and takes
//! exactly the free-cooling path.
//!
//! # Free flights
//! Positions advance with the physical velocity vscale · v: at the start of a step every
//! particle moves by vscale v dt, and a collision at time τ into the step corrects each
//! partner by ∓ vscale Δ (dt − τ). After each step positions are exact for the piecewise
//! constant velocities of the process.
//!
//! # Determinism
//! Every random number comes from a stream keyed by (seed, purpose, step, block)
//! ([`crate::rng`]); reductions run over blocks in a fixed order. The state after any step is
//! a function of the seed alone, whatever the number of threads; a checkpoint holds the whole
//! state and no generator state.
//!
//! # Mixtures
//! With [`Config::mixture`] the particles belong to species of their own mass and diameter,
//! with a law per pair of species ([`Mixture`], built by [`Dsmc::with_species`]): the same
//! process with a pair's acceptance factor and the masses in the collision, taken by a block
//! function of its own chosen once per step (`species`), so that the monodisperse loop is
//! untouched.
//!
//! # Layout
//! This file holds [`Config`], the state, the step (blocks, collisions, cooling) and the
//! observables; checkpoints, their parameters and the state's digest are in `state`; the
//! mixture (parameters, initial state, observables) in `species`, its blocks in `species/blocks`.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

mod species;
pub(crate) mod state;

pub(crate) use species::{check_species, observe_species};
pub use species::{Mixture, SpeciesObservation, MAX_SPECIES, SUM_TOLERANCE};

use crate::error::{try_filled, Error, Result};
use crate::forcing::{self, Drive};
use crate::mem::prefetch;
use crate::observables::{self, Sums, Totals};
use crate::restitution::Model;
use crate::rng::{self, purpose};
use crate::rules::{self, Restitution};
use rand_distr::{Distribution, Exp1, StandardNormal};
use rayon::prelude::*;

/// Unit vectors drawn ahead per batch in a block's collision loop.
const DIR_BATCH: usize = 32;
/// Particles per chunk, the unit of the per-step permutation.
pub const CHUNK: usize = 16;
/// Default target number of particles per block (the working set, 48 bytes each, well inside
/// the L2 cache; measured fastest among 1024 … 16384).
pub const DEFAULT_BLOCK: usize = 2048;
/// Default mean collisions per particle per step.
pub const DEFAULT_COLLISIONS_PER_STEP: f64 = 4.0;
/// Largest collisions_per_step / block_size allowed (see the module docs).
pub const MAX_COLLISIONS_PER_BLOCK_PARTICLE: f64 = 0.005;
/// The most the drive alone may change u in a step, relative, per collision per particle of
/// the step (`collisions_per_step`): a step is shortened until
/// (ξ0²/u + 2γ) dt <= DRIVE_PER_COLLISION · collisions_per_step (see the module docs).
pub const DRIVE_PER_COLLISION: f64 = 1.0 / 16.0;
/// The most the drive alone may change u between two of its kicks, relative, per collision
/// per particle of the step: a step holds K = ⌈(ξ0²/u + 2γ) dt / (DRIVE_PER_KICK ·
/// collisions_per_step)⌉ kicks (4 at most). With one kick per step of 1/16, the steady
/// temperature of ε = 0.7 under ξ0² = 0.34 came out 0.39 % low at the default step (7
/// standard errors; the Strang splitting's error, which falls as the square of the interval).
pub const DRIVE_PER_KICK: f64 = 1.0 / 64.0;
/// Kind bytes of a DSMC checkpoint.
pub const CHECKPOINT_KIND: &[u8; 8] = b"DSMC\0\0\0\0";
const SQRT_PI: f64 = 1.772_453_850_905_516;
/// Particles per segment of the observation reductions (fixed, so sums do not depend on
/// the number of threads).
const SEGMENT: usize = 8192;

/// One particle: velocity in stored units and displacement since t = 0 in
/// (T0/m)^{1/2} τ_c(0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Particle {
    /// Velocity, in units of `vscale` (T0/m)^{1/2}.
    pub v: [f64; 3],
    /// Displacement since t = 0.
    pub r: [f64; 3],
}

/// Parameters of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Number of particles, >= 2.
    pub n: usize,
    /// The restitution law.
    pub model: Model,
    /// Seed of every random stream.
    pub seed: u64,
    /// Mean collisions per particle in one step, in (0, 10].
    pub collisions_per_step: f64,
    /// Target particles per block, >= 64.
    pub block_size: usize,
    /// The forcing ([`Drive::FREE`]: free cooling); see the module docs, "Driven gases".
    pub drive: Drive,
    /// The species and their pair laws (None: one species, `model`); see the module docs,
    /// "Mixtures". With a mixture, `model` is unused and the drive must be free.
    pub mixture: Option<Mixture>,
}

impl Config {
    /// A configuration with the default step and block size.
    pub fn new(n: usize, model: Model, seed: u64) -> Config {
        Config {
            n,
            model,
            seed,
            collisions_per_step: DEFAULT_COLLISIONS_PER_STEP,
            block_size: DEFAULT_BLOCK,
            drive: Drive::FREE,
            mixture: None,
        }
    }

    fn validate(&self) -> Result<()> {
        crate::error::check_particle_count(self.n, u32::MAX as usize, "integer in [2, 2^32 − 1]")?;
        let c = self.collisions_per_step;
        if !(c.is_finite() && c > 0.0 && c <= 10.0) {
            return Err(Error::InvalidParameter {
                name: "collisions_per_step",
                value: c,
                allowed: "(0, 10]",
            });
        }
        if self.block_size < 64 || self.block_size > (u32::MAX as usize) {
            return Err(Error::InvalidParameter {
                name: "block_size",
                value: self.block_size as f64,
                allowed: "integer in [64, 2^32 − 1]",
            });
        }
        if c > MAX_COLLISIONS_PER_BLOCK_PARTICLE * self.block_size as f64 {
            return Err(Error::InvalidParameter {
                name: "collisions_per_step",
                value: c,
                allowed: "<= block_size / 200 (blocks are closed systems during a step)",
            });
        }
        self.drive.validate()?;
        if let Some(mix) = &self.mixture {
            if !self.drive.is_free() {
                return Err(Error::InvalidParameter {
                    name: "drive",
                    value: self.drive.friction.max(self.drive.noise),
                    allowed: "none (free cooling) for a mixture: a drive of a mixture is not \
                              supported yet",
                });
            }
            mix.validate()?;
        }
        self.model.validate()
    }

    /// Refuse a mixture where a monodisperse gas is built.
    fn one_species(&self) -> Result<()> {
        match self.mixture {
            None => Ok(()),
            Some(_) => Err(Error::InvalidParameter {
                name: "mixture",
                value: 1.0,
                allowed: "none here (a mixture is built by Dsmc::with_species)",
            }),
        }
    }

    fn n_blocks(&self) -> usize {
        (self.n / self.block_size).max(1)
    }
}

/// What only the DSMC engine observes (in [`Observation::engine`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Extras {
    /// Candidate pairs since t = 0 (acceptance rate = collisions / candidates).
    pub candidates: u64,
}

/// An observation of the DSMC gas (see [`crate::observables`]).
pub type Observation = observables::Observation<Extras>;

#[derive(Default, Clone, Copy)]
struct BlockStats {
    collisions: u64,
    candidates: u64,
    epsilon_sum: f64,
    energy_lost: f64,
    sum_v2: f64,
}

/// A DSMC run: its parameters and its whole state.
#[derive(Clone, Debug)]
pub struct Dsmc {
    cfg: Config,
    parts: Vec<Particle>,
    spare: Vec<Particle>,
    perm: Vec<u32>,
    t: f64,
    step: u64,
    vscale: f64,
    sum_v2: f64,
    collisions: u64,
    candidates: u64,
    epsilon_sum: f64,
    energy_lost: f64,
    /// The ε evaluator of the current velocity unit (derived, rebuilt when the unit changes;
    /// not part of the state).
    rest: Option<(f64, Restitution)>,
    /// The species' part of the state (None: one species).
    mix: Option<species::MixState>,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Sum f over particles in fixed segments, added in order (thread-count independent).
fn ordered_sum<T, F>(parts: &[Particle], f: F) -> T
where
    T: Send + Default + std::ops::AddAssign,
    F: Fn(&[Particle]) -> T + Sync,
{
    let partial: Vec<T> = parts.par_chunks(SEGMENT).map(&f).collect();
    let mut total = T::default();
    for p in partial {
        total += p;
    }
    total
}

impl Dsmc {
    /// A Maxwellian gas at T = T0 with zero total momentum, every particle at the origin.
    /// Velocities are drawn per chunk from keyed streams (thread-count independent), then the
    /// mean is removed and the temperature set to exactly T0 (up to rounding).
    pub fn new(cfg: Config) -> Result<Dsmc> {
        cfg.validate()?;
        cfg.one_species()?;
        let mut parts = try_filled("the DSMC particles", cfg.n, Particle::default())?;
        parts
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let mut r = rng::stream(cfg.seed, purpose::INIT, 0, c as u64);
                for p in chunk {
                    for k in 0..3 {
                        p.v[k] = StandardNormal.sample(&mut r);
                    }
                }
            });
        let mut vel = try_filled("the DSMC initial velocities", cfg.n, [0.0; 3])?;
        for (v, p) in vel.iter_mut().zip(&parts) {
            *v = p.v;
        }
        drop(parts);
        Dsmc::from_velocities(cfg, &vel, true)
    }

    /// A gas with the given velocities ((T0/m)^{1/2}; finite), at the origin. With
    /// `normalise`, the mean velocity is removed and the temperature set to T0.
    pub fn from_velocities(cfg: Config, velocities: &[[f64; 3]], normalise: bool) -> Result<Dsmc> {
        cfg.validate()?;
        cfg.one_species()?;
        if velocities.len() != cfg.n {
            return Err(Error::InvalidParameter {
                name: "velocities",
                value: velocities.len() as f64,
                allowed: "one row (vx, vy, vz) per particle",
            });
        }
        crate::error::check_finite("velocities", velocities)?;
        let mut parts = try_filled("the DSMC particles", cfg.n, Particle::default())?;
        for (p, &v) in parts.iter_mut().zip(velocities) {
            p.v = v;
        }
        let spare = try_filled(
            "the DSMC particles' second buffer",
            cfg.n,
            Particle::default(),
        )?;
        let nf = cfg.n as f64;
        let sum_sq = |parts: &[Particle]| -> f64 {
            ordered_sum(parts, |s| s.iter().map(|p| dot(p.v, p.v)).sum())
        };
        // mean v² in the normal floating-point range, so that no digits are lost
        let check = |sum: f64| -> Result<()> {
            if sum.is_finite() && sum / nf >= 1e-200 && sum / nf <= 1e200 {
                Ok(())
            } else {
                Err(Error::InvalidParameter {
                    name: "velocities",
                    value: sum / nf,
                    allowed: "a mean v² (3T/m) in [1e-200, 1e200], not all equal",
                })
            }
        };
        let mut sum_v2 = sum_sq(&parts);
        check(sum_v2)?;
        if normalise {
            let mean = ordered_sum(&parts, |s| Vec3(sum_v(s))).0;
            let mean = mean.map(|x| x / nf);
            parts.par_iter_mut().for_each(|p| {
                for k in 0..3 {
                    p.v[k] -= mean[k];
                }
            });
            let s2 = sum_sq(&parts);
            check(s2)?;
            let f = (3.0 * nf / s2).sqrt();
            parts.par_iter_mut().for_each(|p| p.v = p.v.map(|x| x * f));
            sum_v2 = sum_sq(&parts);
        }
        if !normalise {
            let p = ordered_sum(&parts, |s| Vec3(sum_v(s))).0;
            crate::error::check_zero_mean(p, sum_v2, cfg.n)?;
        }
        Ok(Dsmc::at_start(cfg, parts, spare, sum_v2, None))
    }

    /// A run at t = 0 with the particles `parts` (Σ v² = `sum_v2`, stored units), the second
    /// buffer `spare`, and the species' state of a mixture (None: monodisperse).
    fn at_start(
        cfg: Config,
        parts: Vec<Particle>,
        spare: Vec<Particle>,
        sum_v2: f64,
        mix: Option<species::MixState>,
    ) -> Dsmc {
        let n_chunks = cfg.n.div_ceil(CHUNK);
        Dsmc {
            cfg,
            spare,
            perm: (0..n_chunks as u32).collect(),
            parts,
            t: 0.0,
            step: 0,
            vscale: 1.0,
            sum_v2,
            collisions: 0,
            candidates: 0,
            epsilon_sum: 0.0,
            energy_lost: 0.0,
            rest: None,
            mix,
        }
    }

    /// The run's parameters.
    pub fn config(&self) -> &Config {
        &self.cfg
    }
    /// Time, τ_c(0).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Accepted collisions so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }
    /// Candidate pairs so far (acceptance rate = collisions / candidates).
    pub fn candidates(&self) -> u64 {
        self.candidates
    }
    /// Temperature u = T/T0.
    pub fn u(&self) -> f64 {
        self.vscale * self.vscale * self.sum_v2 / (3.0 * self.cfg.n as f64)
    }
    /// The particles (velocities in stored units, see [`Dsmc::velocity_scale`]).
    pub fn particles(&self) -> &[Particle] {
        &self.parts
    }
    /// The stored velocity unit, (T0/m)^{1/2} (a power of two).
    pub fn velocity_scale(&self) -> f64 {
        self.vscale
    }
    /// Heap bytes per particle while a gas is built (the most a run holds at once): the initial
    /// velocities and the two particle buffers, plus the steady state's block permutation.
    /// What a caller checks against the machine's memory before it builds a large gas.
    pub fn peak_bytes_per_particle() -> f64 {
        (std::mem::size_of::<[f64; 3]>() + 2 * std::mem::size_of::<Particle>()) as f64
            + 4.0 / CHUNK as f64
    }

    /// Heap bytes of the state, per particle.
    pub fn bytes_per_particle(&self) -> f64 {
        let b = (self.parts.capacity() + self.spare.capacity()) * std::mem::size_of::<Particle>()
            + self.perm.capacity() * 4;
        b as f64 / self.cfg.n as f64
    }

    /// Advance to time `t_target` (τ_c(0), >= the current time), taking at most `max_steps`
    /// steps; returns whether `t_target` was reached. Steps end exactly at `t_target`, so
    /// observations at a grid of times see the state at those times. On error (a collision
    /// outside the restitution law's range) the state is that before the failed step.
    pub fn advance(&mut self, t_target: f64, max_steps: u64) -> Result<bool> {
        crate::error::check_target_time(t_target, self.t)?;
        let mut taken = 0;
        while self.t < t_target {
            if taken == max_steps {
                return Ok(false);
            }
            let target = self.step_length();
            let rem = t_target - self.t;
            let (dt, last) = if rem <= target {
                (rem, true)
            } else if rem < 2.0 * target {
                (0.5 * rem, false)
            } else {
                (target, false)
            };
            self.step_once(dt)?;
            self.t = if last { t_target } else { self.t + dt };
            taken += 1;
        }
        Ok(true)
    }

    /// The length of the next step (τ_c(0)) at the current temperature: `collisions_per_step`
    /// collisions per particle, shortened for a drive so that it changes u by at most
    /// [`DRIVE_PER_COLLISION`] · `collisions_per_step` (relative) in the step.
    pub fn step_length(&self) -> f64 {
        let u = self.u();
        let cps = self.cfg.collisions_per_step;
        let free = cps / u.sqrt();
        if self.cfg.drive.is_free() {
            return free;
        }
        free.min(cps * DRIVE_PER_COLLISION / self.cfg.drive.relative_rate(u))
    }

    /// One step of length `dt` (τ_c(0)); `t` is not updated here.
    fn step_once(&mut self, dt: f64) -> Result<()> {
        let n = self.cfg.n;
        // Thermal rescaling by an exact power of two.
        let ts = self.sum_v2 / (3.0 * n as f64);
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::NoConvergence(format!(
                "the stored temperature is {ts}: the gas can no longer be rescaled"
            )));
        }
        let mut lambda = 1.0;
        if !(0.25..=4.0).contains(&ts) {
            let k = (0.5 * ts.log2()).round() as i32;
            lambda = 2f64.powi(-k);
        }
        let vscale = self.vscale / lambda;
        let n_blocks = self.cfg.n_blocks();
        let n_chunks = self.perm.len();
        if n_blocks > 1 {
            // Fisher–Yates on the chunk indices (the per-step regrouping); from the identity,
            // so that the permutation is a function of (seed, step) and no part of the state.
            for (i, c) in self.perm.iter_mut().enumerate() {
                *c = i as u32;
            }
            let mut r = rng::stream(self.cfg.seed, purpose::SHUFFLE, self.step, 0);
            for i in (1..n_chunks).rev() {
                let j = rng::below(&mut r, (i + 1) as u32) as usize;
                self.perm.swap(i, j);
            }
        }
        let chunk_len = |c: u32| -> usize { (n - c as usize * CHUNK).min(CHUNK) };
        let (base, extra) = (n_chunks / n_blocks, n_chunks % n_blocks);
        let mut jobs: Vec<(usize, &mut [Particle], &[u32])> = Vec::with_capacity(n_blocks);
        let mut rest_out: &mut [Particle] = &mut self.spare;
        let mut c0 = 0;
        for b in 0..n_blocks {
            let nc = base + usize::from(b < extra);
            let chunks = &self.perm[c0..c0 + nc];
            let len: usize = chunks.iter().map(|&c| chunk_len(c)).sum();
            let (head, tail) = std::mem::take(&mut rest_out).split_at_mut(len);
            jobs.push((b, head, chunks));
            rest_out = tail;
            c0 += nc;
        }
        let src = &self.parts;
        let (seed, step) = (self.cfg.seed, self.step);
        // the drive's update over dt/K (K kicks in the step), in stored units (after the
        // rescaling by lambda)
        let kick = (!self.cfg.drive.is_free()).then(|| {
            let change = self.cfg.drive.relative_rate(ts * self.vscale * self.vscale) * dt;
            let per = DRIVE_PER_KICK * self.cfg.collisions_per_step;
            let kicks = (change / per).ceil().clamp(1.0, 4.0) as u32;
            let (a, s) = self.cfg.drive.ou(dt / f64::from(kicks));
            (a, s / vscale, kicks)
        });
        let shuffle = n_blocks > 1;
        let (stats, pairs) = if let (Some(ms), Some(mix)) = (&mut self.mix, &self.cfg.mixture) {
            let (s, p) = species::run_blocks(
                ms, mix, jobs, src, n_chunks, shuffle, lambda, vscale, dt, seed, step,
            )?;
            (s, Some(p))
        } else {
            let rest = match &self.rest {
                Some((s, r)) if *s == vscale => r.clone(),
                _ => {
                    let r = Restitution::new(&self.cfg.model, vscale);
                    self.rest = Some((vscale, r.clone()));
                    r
                }
            };
            let stats: Vec<BlockStats> = jobs
                .into_par_iter()
                .map(|(b, out, chunks)| {
                    if shuffle {
                        place_transposed(chunks, src, n_chunks, n, |pos, p| out[pos] = p);
                    } else {
                        out.copy_from_slice(src);
                    }
                    let mut r = rng::stream(seed, purpose::BLOCK, step, b as u64);
                    let kick = kick.map(|(a, s, k)| {
                        (a, s, k, rng::stream(seed, purpose::DRIVE, step, b as u64))
                    });
                    collide_block(out, lambda, vscale, dt, &rest, &mut r, kick)
                })
                .collect::<Result<Vec<_>>>()?;
            (stats, None)
        };
        if let (Some(ms), Some(p)) = (&mut self.mix, pairs) {
            std::mem::swap(&mut ms.species, &mut ms.spare);
            for (a, b) in ms.pair_collisions.iter_mut().zip(p) {
                *a += b;
            }
        }
        let mut total = BlockStats::default();
        for s in stats {
            total.collisions += s.collisions;
            total.candidates += s.candidates;
            total.epsilon_sum += s.epsilon_sum;
            total.energy_lost += s.energy_lost;
            total.sum_v2 += s.sum_v2;
        }
        std::mem::swap(&mut self.parts, &mut self.spare);
        self.vscale = vscale;
        self.sum_v2 = total.sum_v2;
        self.collisions += total.collisions;
        self.candidates += total.candidates;
        self.epsilon_sum += total.epsilon_sum;
        self.energy_lost += total.energy_lost;
        self.step += 1;
        Ok(())
    }

    /// The observables now; the histogram has `bins` equal bins of c = v/v0 on [0, `c_max`).
    pub fn observe(&self, bins: usize, c_max: f64) -> Result<Observation> {
        let totals = Totals {
            t: self.t,
            n: self.cfg.n,
            vscale: self.vscale,
            sum_v2: self.sum_v2,
            collisions: self.collisions,
            epsilon_sum: self.epsilon_sum,
            energy_lost: self.energy_lost,
        };
        let speeds = totals.speeds(bins, c_max)?;
        let sums = match (&self.mix, &self.cfg.mixture) {
            // c² = m v²/(2T) of every particle, the momentum Σ m v
            (Some(ms), Some(mix)) => {
                let partial: Vec<Sums> = self
                    .parts
                    .par_chunks(SEGMENT)
                    .zip(ms.species.par_chunks(SEGMENT))
                    .map(|(ps, ss)| {
                        let mut a = Sums::new(&speeds);
                        for (p, &s) in ps.iter().zip(ss) {
                            a.add_mass(p.v, mix.masses[s as usize], dot(p.r, p.r), &speeds);
                        }
                        a
                    })
                    .collect();
                let mut total = Sums::default();
                for p in partial {
                    total += p;
                }
                total
            }
            _ => ordered_sum(&self.parts, |s| {
                let mut a = Sums::new(&speeds);
                for p in s {
                    a.add(p.v, dot(p.r, p.r), &speeds);
                }
                a
            }),
        };
        let engine = Extras {
            candidates: self.candidates,
        };
        Ok(totals.observation(sums, engine))
    }
}

#[derive(Default)]
struct Vec3([f64; 3]);
impl std::ops::AddAssign for Vec3 {
    fn add_assign(&mut self, o: Vec3) {
        for k in 0..3 {
            self.0[k] += o.0[k];
        }
    }
}

fn sum_v(s: &[Particle]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in s {
        for k in 0..3 {
            m[k] += p.v[k];
        }
    }
    m
}

/// Gather a block's chunks from `src`, transposed: `put(pos, x)` for each element x of the
/// block's chunks, particle k of the c-th full chunk at pos = k K + c (K full chunks), the
/// array's one partial chunk (if the block has it) at the end: the next step's chunks, 16
/// consecutive positions, then hold particles of 16 chunks of this step (with the random
/// chunk permutation this regroups the gas every step without a per-particle shuffle).
#[inline(always)]
fn place_transposed<T: Copy>(
    chunks: &[u32],
    src: &[T],
    n_chunks: usize,
    n: usize,
    mut put: impl FnMut(usize, T),
) {
    let partial = n % CHUNK != 0;
    let is_partial = |c: u32| partial && c as usize == n_chunks - 1;
    let kf = chunks.iter().filter(|&&c| !is_partial(c)).count();
    let mut ci = 0;
    let mut tail = None;
    for (q, &c) in chunks.iter().enumerate() {
        // The chunks are scattered over the whole array: ask for the one 4 ahead now, so that
        // its cache misses overlap this copy (measured: the gather was the hottest line).
        if let Some(&ahead) = chunks.get(q + 4) {
            let s = ahead as usize * CHUNK;
            prefetch(&src[s..(s + CHUNK).min(src.len())]);
        }
        if is_partial(c) {
            tail = Some(c);
            continue;
        }
        let s = c as usize * CHUNK;
        for (k, p) in src[s..s + CHUNK].iter().enumerate() {
            put(k * kf + ci, *p);
        }
        ci += 1;
    }
    if let Some(c) = tail {
        let s = c as usize * CHUNK;
        for (t, p) in src[s..n].iter().enumerate() {
            put(kf * CHUNK + t, *p);
        }
    }
}

/// Insert squared speed `s` into the top two `(a1 >= a2)`; returns whether they changed.
#[inline]
fn insert_top2(a1: &mut f64, a2: &mut f64, s: f64) -> bool {
    if s > *a2 {
        if s > *a1 {
            *a2 = *a1;
            *a1 = s;
        } else {
            *a2 = s;
        }
        true
    } else {
        false
    }
}

/// The state of a block's collision loop.
struct BlockRun<'a> {
    out: &'a mut [Particle],
    st: BlockStats,
    /// The two largest squared speeds of the block.
    a1: f64,
    a2: f64,
    dirs: [[f64; 3]; DIR_BATCH],
    next_dir: usize,
    vscale: f64,
    dt: f64,
}

impl BlockRun<'_> {
    fn top2(&mut self) {
        let (mut a1, mut a2) = (0.0f64, 0.0f64);
        for p in self.out.iter() {
            insert_top2(&mut a1, &mut a2, dot(p.v, p.v));
        }
        (self.a1, self.a2) = (a1, a2);
    }

    /// The collisions of the step's interval [`from`, `until`) (times into the step).
    fn collide(
        &mut self,
        from: f64,
        until: f64,
        rest: &Restitution,
        r: &mut rng::Rng,
    ) -> Result<()> {
        let out = &mut *self.out;
        let st = &mut self.st;
        let (vscale, dt) = (self.vscale, self.dt);
        let m = out.len();
        let rate_per_bound = m as f64 * SQRT_PI / 8.0 * vscale;
        let mut bound = self.a1.sqrt() + self.a2.sqrt();
        if !(m >= 2 && until > from && bound > 0.0) {
            return Ok(());
        }
        let mut inv_rate = 1.0 / (rate_per_bound * bound);
        let mut tau = from;
        let mu = m as u32;
        loop {
            let e: f64 = Exp1.sample(r);
            tau += e * inv_rate;
            if tau >= until {
                break;
            }
            st.candidates += 1;
            let (i, j) = rng::pair(r, mu);
            let (i, j) = (i as usize, j as usize);
            let (vi, vj) = (out[i].v, out[j].v);
            let g = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
            let g2 = dot(g, g);
            let x = rng::uniform(r) * bound;
            if x * x >= g2 {
                continue;
            }
            // Directions are drawn ahead in batches (a loop of independent Marsaglia draws
            // runs with more overlap than one draw inside the collision's dependency chain).
            if self.next_dir == DIR_BATCH {
                for w in self.dirs.iter_mut() {
                    *w = rng::unit_vector(r);
                }
                self.next_dir = 0;
            }
            let w = self.dirs[self.next_dir];
            self.next_dir += 1;
            let gn = rules::normal_part(g, g2.sqrt(), w);
            let vimp2 = dot(gn, gn);
            let eps = rest.epsilon_sq(vimp2)?;
            let (mut wi, mut wj) = (vi, vj);
            let d = rules::collide(&mut wi, &mut wj, gn, eps);
            let lag = vscale * (dt - tau);
            out[i].v = wi;
            out[j].v = wj;
            for k in 0..3 {
                out[i].r[k] -= lag * d[k];
                out[j].r[k] += lag * d[k];
            }
            st.collisions += 1;
            st.epsilon_sum += eps;
            st.energy_lost += rules::energy_loss(eps, vimp2) * vscale * vscale;
            let c1 = insert_top2(&mut self.a1, &mut self.a2, dot(wi, wi));
            let c2 = insert_top2(&mut self.a1, &mut self.a2, dot(wj, wj));
            if c1 || c2 {
                bound = self.a1.sqrt() + self.a2.sqrt();
                inv_rate = 1.0 / (rate_per_bound * bound);
            }
        }
        Ok(())
    }
}

/// Collide the particles of one block for a step of length `dt` (see the module docs).
/// `lambda` rescales the stored velocities first; `vscale` is the unit after rescaling. With
/// a drive, `kick` is its update over h = dt/K (a, σ in stored units, K, the block's stream
/// of Gaussian numbers), applied at (k + 1/2) h for k = 0 … K − 1 (Strang splitting: the
/// collisions of [0, h/2), a kick, the collisions of [h/2, 3h/2), …, the collisions of
/// [dt − h/2, dt)).
fn collide_block(
    out: &mut [Particle],
    lambda: f64,
    vscale: f64,
    dt: f64,
    rest: &Restitution,
    r: &mut rng::Rng,
    kick: Option<(f64, f64, u32, rng::Rng)>,
) -> Result<BlockStats> {
    let flight = vscale * dt;
    let (mut a1, mut a2) = (0.0f64, 0.0f64);
    for p in out.iter_mut() {
        for k in 0..3 {
            p.v[k] *= lambda;
            p.r[k] += flight * p.v[k];
        }
        insert_top2(&mut a1, &mut a2, dot(p.v, p.v));
    }
    let mut run = BlockRun {
        out,
        st: BlockStats::default(),
        a1,
        a2,
        dirs: [[0.0f64; 3]; DIR_BATCH],
        next_dir: DIR_BATCH,
        vscale,
        dt,
    };
    match kick {
        None => run.collide(0.0, dt, rest, r)?,
        Some((a, sigma, kicks, mut kr)) => {
            let h = dt / f64::from(kicks);
            let mut from = 0.0;
            for k in 0..kicks {
                let at = (f64::from(k) + 0.5) * h;
                run.collide(from, at, rest, r)?;
                // a velocity change at `at` moves the particle by vscale dv (dt − at) by the
                // step's end
                let lead = vscale * (dt - at);
                forcing::kick(
                    run.out,
                    a,
                    sigma,
                    &mut kr,
                    |p| &mut p.v,
                    |p, dv| {
                        for k in 0..3 {
                            p.r[k] += lead * dv[k];
                        }
                    },
                );
                // the candidates' process is memoryless: it restarts at `at` with the new bound
                run.top2();
                from = at;
            }
            run.collide(from, dt, rest, r)?;
        }
    }
    let mut st = run.st;
    st.sum_v2 = run.out.iter().map(|p| dot(p.v, p.v)).sum();
    Ok(st)
}
