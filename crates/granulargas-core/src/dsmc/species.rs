//! DSMC of a granular mixture: particles of several species, with their masses, diameters
//! and one restitution [`Model`] per unordered pair of species.
//!
//! # Units
//! Those of the Python `granulargas.mixture`: masses m_i in the mean mass m̄ = Σ x_i m_i,
//! velocities in (T0/m̄)^{1/2}, T0 the initial temperature of the mixture
//! (T = Σ_i x_i T_i, T_i = m_i⟨v_i²⟩/3), diameters in any one unit of length, and time in
//! τ_c(0) = 1/ν0 with the dilute mixture's mean collision frequency at T0 (all T_i = T0)
//!
//!   ν0 = n Σ_ij x_i x_j σ_ij² (8π T0/μ_ij)^{1/2},  σ_ij = (σ_i + σ_j)/2,
//!   μ_ij = m_i m_j/(m_i + m_j),
//!
//! (x_i the mixture's fractions). The engine stores Σ_p m_p v_p² where the monodisperse one
//! stores Σ v², so that u = T/T0, the thermal rescaling by powers of two and the step length
//! are the monodisperse ones; each pair's law is rescaled with the velocity unit as the
//! single law is.
//!
//! # The stochastic process
//! A pair (p, q) of species (i, j) collides at rate k_pq = C s_ij |v_p − v_q| / (M − 1) in a
//! block of M particles, s_ij = σ_ij²/σ_max² <= 1, with
//! C = π σ_max² n/ν0 = (π^{1/2}/4) / Σ_ij x_i x_j s_ij (2 μ_ij)^{-1/2}: a particle of species
//! i at T0 then collides with species j at ν_ij/ν0 per τ_c(0), and the mixture once per
//! particle per τ_c(0). The candidates are drawn per class of pairs (a, b), a <= b, each
//! with its own exact majorant: class (a, b) has P_ab pairs in the block (N_a N_b, or
//! N_a (N_a − 1)/2) and the rate Λ_ab = (2 P_ab/(M − 1)) s_ab (C/2) G_ab, G_ab the largest
//! speed of species a plus that of b (the two largest of a for a = b), an exact bound of its
//! |v_p − v_q| raised at once when a collision creates a faster particle, as in the
//! monodisperse engine. A candidate's class is drawn with probability Λ_ab/Σ Λ, its pair
//! uniformly in the class, and it is accepted with probability |g|/G_ab: every pair then
//! collides at k_pq (the class and the acceptance draw come from one 53-bit integer: the
//! integer's place in its class's share is itself uniform; `blocks`). With s_ab in the rate and G_ab of the class's own species, the
//! acceptance stays that of a monodisperse gas however different the diameters and masses
//! (one bound σ_max² g_max over all pairs lost 60 % of it at σ1/σ2 = 2, m1/m2 = 8). For one
//! species of mass 1 there is one class, no class is drawn, C = π^{1/2}/4 exactly and every
//! operation of the collision loop is the monodisperse one, bit for bit. The collision
//!
//!   v_p' = v_p − μ_ji (1 + ε_ij) g_n,  v_q' = v_q + μ_ij (1 + ε_ij) g_n,
//!   μ_ji = m_j/(m_i + m_j),
//!
//! conserves the momentum to rounding and loses (1 − ε²) (μ_ij^red/2) g_n² of kinetic energy
//! (μ^red the reduced mass), summed collision by collision. A drive is refused for a mixture
//! (its mass scaling is not decided).
//!
//! # State
//! The species index of each particle (u8) travels with it through the blocks' regrouping,
//! which also groups each block's particles by species (a class's particles are a range);
//! the collisions of each pair class are counted. Checkpoints hold the mixture and these
//! arrays after the particles (see `state`).

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

mod blocks;

pub(super) use blocks::run_blocks;

use super::{dot, Config, Dsmc, Particle, CHUNK, SEGMENT, SQRT_PI};
use crate::error::{try_filled, Error, Result};
use crate::observables::{Speeds, Sums, Totals};
use crate::restitution::Model;
use crate::rng::{self, purpose};
use crate::rules::Restitution;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// The most species a mixture may have.
pub const MAX_SPECIES: usize = 32;
/// How far Σ x_i and Σ x_i m_i may be from 1 (relative).
pub const SUM_TOLERANCE: f64 = 1e-9;

/// The species of a mixture and the law of each pair (see the module docs for the units).
#[derive(Clone, Debug, PartialEq)]
pub struct Mixture {
    /// m_i/m̄, > 0, with Σ x_i m_i = 1.
    pub masses: Vec<f64>,
    /// σ_i in any one unit of length, > 0.
    pub diameters: Vec<f64>,
    /// x_i in (0, 1], summing to 1 (they normalise the collision rate; the particles'
    /// species are given apart).
    pub fractions: Vec<f64>,
    /// One law per unordered pair (i, j), i <= j, in the order (0, 0), (0, 1), …,
    /// (0, S − 1), (1, 1), … ([`Mixture::pair_index`]).
    pub laws: Vec<Model>,
}

/// What the collision loop needs of an ordered pair of species (i, j).
#[derive(Clone, Copy, Debug)]
struct PairConst {
    /// s_ij = σ_ij²/σ_max² (in the rate of the pair's class).
    s: f64,
    /// μ_ji = m_j/(m_i + m_j): the share of the exchange the first particle takes.
    wi: f64,
    /// μ_ij = m_i/(m_i + m_j).
    wj: f64,
    /// Half the reduced mass, m_i m_j/(2 (m_i + m_j)).
    half_mred: f64,
    /// The unordered pair's index.
    pair: usize,
}

fn bad(name: &'static str, value: f64, allowed: &'static str) -> Error {
    Error::InvalidParameter {
        name,
        value,
        allowed,
    }
}

impl Mixture {
    /// Number of species.
    pub fn n_species(&self) -> usize {
        self.masses.len()
    }

    /// Number of unordered pairs, S (S + 1)/2.
    pub fn n_pairs(&self) -> usize {
        let s = self.n_species();
        s * (s + 1) / 2
    }

    /// The index of the unordered pair (i, j) in [`Mixture::laws`].
    pub fn pair_index(&self, i: usize, j: usize) -> usize {
        let (i, j) = (i.min(j), i.max(j));
        i * (2 * self.n_species() - i + 1) / 2 + (j - i)
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let s = self.n_species();
        if s == 0 || s > MAX_SPECIES {
            return Err(bad("masses", s as f64, "1 to 32 species"));
        }
        if self.diameters.len() != s {
            return Err(bad(
                "diameters",
                self.diameters.len() as f64,
                "one per species",
            ));
        }
        if self.fractions.len() != s {
            return Err(bad(
                "fractions",
                self.fractions.len() as f64,
                "one per species",
            ));
        }
        if self.laws.len() != self.n_pairs() {
            return Err(bad(
                "pair_laws",
                self.laws.len() as f64,
                "one law per unordered pair, S (S + 1)/2",
            ));
        }
        for &m in &self.masses {
            if !(m.is_finite() && m > 0.0) {
                return Err(bad("masses", m, "finite and > 0"));
            }
        }
        for &d in &self.diameters {
            if !(d.is_finite() && d > 0.0) {
                return Err(bad("diameters", d, "finite and > 0"));
            }
        }
        for &x in &self.fractions {
            if !(x.is_finite() && x > 0.0 && x <= 1.0) {
                return Err(bad("fractions", x, "(0, 1]"));
            }
        }
        let sx: f64 = self.fractions.iter().sum();
        if (sx - 1.0).abs() > SUM_TOLERANCE {
            return Err(bad("fractions", sx, "summing to 1 (within 1e-9)"));
        }
        let sm: f64 = self
            .fractions
            .iter()
            .zip(&self.masses)
            .map(|(x, m)| x * m)
            .sum();
        if (sm - 1.0).abs() > SUM_TOLERANCE {
            return Err(bad(
                "masses",
                sm,
                "in the mean mass: Σ x_i m_i = 1 (within 1e-9)",
            ));
        }
        for law in &self.laws {
            law.validate()?;
        }
        Ok(())
    }

    fn sigma_max(&self) -> f64 {
        self.diameters.iter().cloned().fold(0.0, f64::max)
    }

    /// s_ij = σ_ij²/σ_max².
    fn s(&self, i: usize, j: usize) -> f64 {
        let sij = 0.5 * (self.diameters[i] + self.diameters[j]) / self.sigma_max();
        sij * sij
    }

    /// The rate constant C of the module docs (π^{1/2}/4 exactly for one species of mass 1).
    pub fn rate_constant(&self) -> f64 {
        let s = self.n_species();
        let mut den = 0.0;
        for i in 0..s {
            for j in 0..s {
                let (mi, mj) = (self.masses[i], self.masses[j]);
                let mred = mi * mj / (mi + mj);
                den += self.fractions[i]
                    * self.fractions[j]
                    * self.s(i, j)
                    * (1.0 / (2.0 * mred)).sqrt();
            }
        }
        SQRT_PI / 4.0 / den
    }

    /// The collision frequency ν_ij/ν0 of a particle of species i with those of species j
    /// at T0 (all T_i = T0), in 1/τ_c(0): C x_j s_ij (8/(π μ_ij))^{1/2}, μ_ij the reduced
    /// mass (Σ_ij x_i ν_ij/ν0 = 1).
    pub fn frequency(&self, i: usize, j: usize) -> f64 {
        let (mi, mj) = (self.masses[i], self.masses[j]);
        let mred = mi * mj / (mi + mj);
        // ν_ij = n x_j π σ_ij² (8/(π μ))^{1/2}; in n π σ_max² units times C/(π σ_max² n/ν0)
        self.rate_constant()
            * self.fractions[j]
            * self.s(i, j)
            * (8.0 / (std::f64::consts::PI * mred)).sqrt()
    }

    fn pair_consts(&self) -> Vec<PairConst> {
        let s = self.n_species();
        let mut out = Vec::with_capacity(s * s);
        for i in 0..s {
            for j in 0..s {
                let (mi, mj) = (self.masses[i], self.masses[j]);
                let tot = mi + mj;
                out.push(PairConst {
                    s: self.s(i, j),
                    wi: mj / tot,
                    wj: mi / tot,
                    half_mred: 0.5 * (mi * mj / tot),
                    pair: self.pair_index(i, j),
                });
            }
        }
        out
    }
}

/// The species' part of a DSMC state.
#[derive(Clone, Debug)]
pub(super) struct MixState {
    /// The species of each particle, in the order of the particles.
    pub species: Vec<u8>,
    /// The second buffer of the regrouping.
    pub spare: Vec<u8>,
    /// Accepted collisions of each unordered pair since t = 0.
    pub pair_collisions: Vec<u64>,
    /// The pairs' ε evaluators of the current velocity unit (derived; not part of the state).
    pub rest: Option<(f64, Vec<Restitution>)>,
}

impl MixState {
    pub(super) fn new(species: Vec<u8>, pair_collisions: Vec<u64>) -> Result<MixState> {
        let spare = try_filled("the DSMC species' second buffer", species.len(), 0u8)?;
        Ok(MixState {
            species,
            spare,
            pair_collisions,
            rest: None,
        })
    }
}

/// The per-species observables of a mixture at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpeciesObservation {
    /// Particles of each species.
    pub counts: Vec<u64>,
    /// T_i/T0, T_i = m_i⟨v_i²⟩/3.
    pub u: Vec<f64>,
    /// ⟨c^2⟩, ⟨c^4⟩, ⟨c^6⟩, ⟨c^8⟩ of each species with c = v/v0_i, v0_i = (2T_i/m_i)^{1/2}.
    pub c_moments: Vec<[f64; 4]>,
    /// The histogram of c = v/v0_i of each species on [0, c_max) in equal bins.
    pub histograms: Vec<Vec<u64>>,
    /// Particles of each species with c >= c_max.
    pub overflow: Vec<u64>,
    /// Accepted collisions of each unordered pair since t = 0 (order of [`Mixture::laws`]).
    pub pair_collisions: Vec<u64>,
}

/// Σ m v (stored units) and Σ m v² of particles with species masses.
fn mass_sums(parts: &[Particle], sp: &[u8], masses: &[f64]) -> ([f64; 3], f64, f64) {
    let partial: Vec<([f64; 3], f64, f64)> = parts
        .par_chunks(SEGMENT)
        .zip(sp.par_chunks(SEGMENT))
        .map(|(ps, ss)| {
            let (mut p, mut e, mut mt) = ([0.0; 3], 0.0, 0.0);
            for (q, &s) in ps.iter().zip(ss) {
                let m = masses[s as usize];
                for k in 0..3 {
                    p[k] += m * q.v[k];
                }
                e += m * dot(q.v, q.v);
                mt += m;
            }
            (p, e, mt)
        })
        .collect();
    let (mut p, mut e, mut mt) = ([0.0; 3], 0.0, 0.0);
    for (a, b, c) in partial {
        for k in 0..3 {
            p[k] += a[k];
        }
        e += b;
        mt += c;
    }
    (p, e, mt)
}

impl Dsmc {
    /// A mixture at T = T0: particle p of species `species[p]` (each species present at
    /// least once), its velocity drawn from the Maxwellian of its mass at T0 (from the
    /// monodisperse engine's streams, divided by m^{1/2}), then the centre-of-mass velocity
    /// removed and the temperature set to exactly T0 (up to rounding). `cfg.mixture` must be
    /// given. For one species of mass 1 this is [`Dsmc::new`], bit for bit.
    pub fn with_species(cfg: Config, species: Vec<u8>) -> Result<Dsmc> {
        cfg.validate()?;
        let Some(mix) = cfg.mixture.clone() else {
            return Err(bad("mixture", 0.0, "given (Dsmc::new runs one species)"));
        };
        check_species(&mix, &species, cfg.n)?;
        let inv_root: Vec<f64> = mix.masses.iter().map(|m| 1.0 / m.sqrt()).collect();
        let mut parts = try_filled("the DSMC particles", cfg.n, Particle::default())?;
        parts
            .par_chunks_mut(CHUNK)
            .zip(species.par_chunks(CHUNK))
            .enumerate()
            .for_each(|(c, (chunk, sp))| {
                let mut r = rng::stream(cfg.seed, purpose::INIT, 0, c as u64);
                for (p, &s) in chunk.iter_mut().zip(sp) {
                    for k in 0..3 {
                        let x: f64 = StandardNormal.sample(&mut r);
                        p.v[k] = x * inv_root[s as usize];
                    }
                }
            });
        let nf = cfg.n as f64;
        let check = |sum: f64| -> Result<()> {
            if sum.is_finite() && sum / nf >= 1e-200 && sum / nf <= 1e200 {
                Ok(())
            } else {
                Err(bad(
                    "velocities",
                    sum / nf,
                    "a mean m v² (3T) in [1e-200, 1e200]",
                ))
            }
        };
        let (p, _, mt) = mass_sums(&parts, &species, &mix.masses);
        let mean = p.map(|x| x / mt);
        parts.par_iter_mut().for_each(|q| {
            for k in 0..3 {
                q.v[k] -= mean[k];
            }
        });
        let (_, s2, _) = mass_sums(&parts, &species, &mix.masses);
        check(s2)?;
        let f = (3.0 * nf / s2).sqrt();
        parts.par_iter_mut().for_each(|q| q.v = q.v.map(|x| x * f));
        let (_, sum_v2, _) = mass_sums(&parts, &species, &mix.masses);
        let spare = try_filled(
            "the DSMC particles' second buffer",
            cfg.n,
            Particle::default(),
        )?;
        let pairs = vec![0; mix.n_pairs()];
        let mix = Some(MixState::new(species, pairs)?);
        Ok(Dsmc::at_start(cfg, parts, spare, sum_v2, mix))
    }

    /// The species of each particle (None for a monodisperse gas).
    pub fn species(&self) -> Option<&[u8]> {
        self.mix.as_ref().map(|m| m.species.as_slice())
    }

    /// The per-species observables (None for a monodisperse gas); the histograms have
    /// `bins` equal bins of c = v/v0_i on [0, `c_max`).
    pub fn observe_species(&self, bins: usize, c_max: f64) -> Result<Option<SpeciesObservation>> {
        let (Some(ms), Some(mix)) = (&self.mix, &self.cfg.mixture) else {
            return Ok(None);
        };
        let sp = &ms.species;
        let v = |k: usize| self.parts[k].v;
        let at = (self.t, self.vscale);
        observe_species(
            at,
            &mix.masses,
            sp,
            v,
            &ms.pair_collisions,
            bins,
            c_max,
            |speeds| {
                let partial: Vec<Vec<Sums>> = self
                    .parts
                    .par_chunks(SEGMENT)
                    .zip(sp.par_chunks(SEGMENT))
                    .map(|(ps, ss)| {
                        let mut a: Vec<Sums> = speeds.iter().map(Sums::new).collect();
                        for (p, &s) in ps.iter().zip(ss) {
                            let s = s as usize;
                            a[s].add(p.v, 0.0, &speeds[s]);
                        }
                        a
                    })
                    .collect();
                let mut total: Vec<Sums> = speeds.iter().map(|_| Sums::default()).collect();
                for seg in partial {
                    for (t, s) in total.iter_mut().zip(seg) {
                        *t += s;
                    }
                }
                total
            },
        )
        .map(Some)
    }
}

/// The per-species observables of either engine at (internal time, velocity unit) `at`:
/// the species' counts and T_i from `v(k)`, the velocity of particle (or slot) k of species
/// `species[k]`, and their moments and histograms from `sum(speeds)`, the per-species
/// [`Sums`] over the particles in the species' speed bins (the engine's own loop: DSMC's is
/// parallel over segments).
#[allow(clippy::too_many_arguments)]
pub(crate) fn observe_species(
    at: (f64, f64),
    masses: &[f64],
    species: &[u8],
    v: impl Fn(usize) -> [f64; 3],
    pair_collisions: &[u64],
    bins: usize,
    c_max: f64,
    sum: impl FnOnce(&[Speeds]) -> Vec<Sums>,
) -> Result<SpeciesObservation> {
    let ns = masses.len();
    let mut counts = vec![0u64; ns];
    let mut s2 = vec![0.0f64; ns];
    for (k, &s) in species.iter().enumerate() {
        let w = v(k);
        counts[s as usize] += 1;
        s2[s as usize] += dot(w, w);
    }
    let mut out = SpeciesObservation {
        pair_collisions: pair_collisions.to_vec(),
        ..SpeciesObservation::default()
    };
    let totals: Vec<Totals> = (0..ns)
        .map(|i| Totals {
            t: at.0,
            n: counts[i] as usize,
            vscale: at.1,
            sum_v2: s2[i],
            collisions: 0,
            epsilon_sum: 0.0,
            energy_lost: 0.0,
        })
        .collect();
    let mut speeds = Vec::with_capacity(ns);
    for (tot, m) in totals.iter().zip(masses) {
        speeds.push(tot.speeds(bins, c_max)?);
        out.u.push(m * tot.u());
    }
    for (tot, sums) in totals.iter().zip(sum(&speeds)) {
        let o = tot.observation(sums, ());
        out.c_moments.push(o.c_moments);
        out.histograms.push(o.histogram);
        out.overflow.push(o.overflow);
    }
    out.counts = counts;
    Ok(out)
}

/// Every particle's species is one of the mixture's, each species present.
pub(crate) fn check_species(mix: &Mixture, species: &[u8], n: usize) -> Result<()> {
    if species.len() != n {
        return Err(bad(
            "species",
            species.len() as f64,
            "one species index per particle",
        ));
    }
    let ns = mix.n_species();
    let mut seen = vec![false; ns];
    for &s in species {
        if s as usize >= ns {
            return Err(bad(
                "species",
                f64::from(s),
                "a species index in [0, S − 1]",
            ));
        }
        seen[s as usize] = true;
    }
    if let Some(i) = seen.iter().position(|&x| !x) {
        return Err(bad(
            "species",
            i as f64,
            "every species with at least one particle",
        ));
    }
    Ok(())
}

/// The pairs' ε evaluators for the velocity unit `vscale`, cached in `ms`.
pub(super) fn evaluators(ms: &mut MixState, mix: &Mixture, vscale: f64) -> Vec<Restitution> {
    match &ms.rest {
        Some((s, r)) if *s == vscale => r.clone(),
        _ => {
            // one evaluator per distinct law, shared by the pairs of that law (one table in
            // the cache where every pair has the same law; the same values)
            let mut r: Vec<Restitution> = Vec::with_capacity(mix.laws.len());
            for (k, m) in mix.laws.iter().enumerate() {
                r.push(match mix.laws[..k].iter().position(|x| x == m) {
                    Some(i) => r[i].clone(),
                    None => Restitution::new(m, vscale),
                });
            }
            ms.rest = Some((vscale, r.clone()));
            r
        }
    }
}
