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
//! collides at k_pq. With s_ab in the rate and G_ab of the class's own species, the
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
//! The species index of each particle (u8) travels with it through the blocks' regrouping;
//! the collisions of each pair class are counted. Checkpoints hold the mixture and these
//! arrays after the particles (see `state`).

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::{
    dot, insert_top2, place_transposed, BlockStats, Config, Dsmc, Particle, CHUNK, DIR_BATCH,
    SEGMENT, SQRT_PI,
};
use crate::error::{try_filled, Error, Result};
use crate::observables::{Sums, Totals};
use crate::restitution::Model;
use crate::rng::{self, purpose};
use crate::rules::{self, Restitution};
use rand_distr::{Distribution, Exp1, StandardNormal};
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

    pub(super) fn validate(&self) -> Result<()> {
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
        let ns = mix.n_species();
        let sp = &ms.species;
        let mut counts = vec![0u64; ns];
        let mut s2 = vec![0.0f64; ns];
        for (p, &s) in self.parts.iter().zip(sp) {
            counts[s as usize] += 1;
            s2[s as usize] += dot(p.v, p.v);
        }
        let mut out = SpeciesObservation {
            pair_collisions: ms.pair_collisions.clone(),
            ..SpeciesObservation::default()
        };
        let totals: Vec<Totals> = (0..ns)
            .map(|i| Totals {
                t: self.t,
                n: counts[i] as usize,
                vscale: self.vscale,
                sum_v2: s2[i],
                collisions: 0,
                epsilon_sum: 0.0,
                energy_lost: 0.0,
            })
            .collect();
        let mut speeds = Vec::with_capacity(ns);
        for (tot, m) in totals.iter().zip(&mix.masses) {
            speeds.push(tot.speeds(bins, c_max)?);
            out.u.push(m * tot.u());
        }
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
        let mut total: Vec<Sums> = (0..ns).map(|_| Sums::default()).collect();
        for seg in partial {
            for (t, s) in total.iter_mut().zip(seg) {
                *t += s;
            }
        }
        for (tot, sums) in totals.iter().zip(total) {
            let o = tot.observation(sums, ());
            out.c_moments.push(o.c_moments);
            out.histograms.push(o.histogram);
            out.overflow.push(o.overflow);
        }
        out.counts = counts;
        Ok(Some(out))
    }
}

/// Every particle's species is one of the mixture's, each species present.
pub(super) fn check_species(mix: &Mixture, species: &[u8], n: usize) -> Result<()> {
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

/// The blocks of one step of a mixture: each block's particles (`jobs`, already split of
/// the particles' second buffer) with their species gathered alongside into `ms.spare`, then
/// collided ([`collide_block`]). Returns the blocks' statistics and the pair counts of the
/// step; `ms` is not changed otherwise (the caller swaps the buffers on success).
#[allow(clippy::too_many_arguments)]
pub(super) fn run_blocks(
    ms: &mut MixState,
    mix: &Mixture,
    jobs: Vec<(usize, &mut [Particle], &[u32])>,
    src: &[Particle],
    n_chunks: usize,
    shuffle: bool,
    lambda: f64,
    vscale: f64,
    dt: f64,
    seed: u64,
    step: u64,
) -> Result<(Vec<BlockStats>, Vec<u64>)> {
    let rests = evaluators(ms, mix, vscale);
    let consts = mix.pair_consts();
    let ns = mix.n_species();
    let rate = mix.rate_constant();
    let mut sjobs = Vec::with_capacity(jobs.len());
    let mut rest_out: &mut [u8] = &mut ms.spare;
    for (b, out, chunks) in jobs {
        let (head, tail) = std::mem::take(&mut rest_out).split_at_mut(out.len());
        sjobs.push((b, out, head, chunks));
        rest_out = tail;
    }
    let ssrc = &ms.species;
    let res: Vec<(BlockStats, Vec<u64>)> = sjobs
        .into_par_iter()
        .map(|(b, out, sout, chunks)| {
            let chunks = shuffle.then_some(chunks);
            let off = gather_grouped(out, sout, chunks, (src, ssrc), n_chunks, ns);
            let mut r = rng::stream(seed, purpose::BLOCK, step, b as u64);
            let env = Env {
                consts: &consts,
                ns,
                rests: &rests,
                masses: &mix.masses,
                rate,
                npairs: mix.n_pairs(),
            };
            collide_block(out, sout, &off, lambda, vscale, dt, &env, &mut r)
        })
        .collect::<Result<Vec<_>>>()?;
    let mut pairs = vec![0u64; mix.n_pairs()];
    let mut stats = Vec::with_capacity(res.len());
    for (s, p) in res {
        for (a, b) in pairs.iter_mut().zip(p) {
            *a += b;
        }
        stats.push(s);
    }
    Ok((stats, pairs))
}

/// Gather a block's particles and species where [`super::gather_transposed`] puts them
/// (`chunks` None: the arrays as they are, a single block), then grouped by species, stably
/// (so that a class's particles are a range): the species first, and from them each
/// position's place, then every particle straight to its place (one pass over the particles,
/// as for one species). Returns the species' first positions in the block (S + 1).
fn gather_grouped(
    out: &mut [Particle],
    sout: &mut [u8],
    chunks: Option<&[u32]>,
    (src, ssrc): (&[Particle], &[u8]),
    n_chunks: usize,
    ns: usize,
) -> Vec<usize> {
    let n = src.len();
    match chunks {
        Some(c) => place_transposed(c, ssrc, n_chunks, n, |pos, s| sout[pos] = s),
        None => sout.copy_from_slice(ssrc),
    }
    let mut off = vec![0usize; ns + 1];
    for &s in sout.iter() {
        off[s as usize + 1] += 1;
    }
    for s in 0..ns {
        off[s + 1] += off[s];
    }
    if ns == 1 {
        match chunks {
            Some(c) => place_transposed(c, src, n_chunks, n, |pos, p| out[pos] = p),
            None => out.copy_from_slice(src),
        }
        return off;
    }
    let mut fill = off.clone();
    let place: Vec<u32> = sout
        .iter()
        .map(|&s| {
            let d = fill[s as usize];
            fill[s as usize] += 1;
            d as u32
        })
        .collect();
    match chunks {
        Some(c) => place_transposed(c, src, n_chunks, n, |pos, p| {
            out[place[pos] as usize] = p;
        }),
        None => {
            for (&d, p) in place.iter().zip(src) {
                out[d as usize] = *p;
            }
        }
    }
    for s in 0..ns {
        sout[off[s]..off[s + 1]].fill(s as u8);
    }
    off
}

/// What a block's collisions need of the mixture.
struct Env<'a> {
    consts: &'a [PairConst],
    ns: usize,
    rests: &'a [Restitution],
    masses: &'a [f64],
    rate: f64,
    npairs: usize,
}

/// A class of candidate pairs in a block: the pairs of species (a, b), a <= b, with all that
/// a candidate and a collision of the class read (no lookup by species in the loop).
struct Class<'a> {
    a: usize,
    b: usize,
    /// The first positions of species a and b in the block, and the number of a.
    oa: usize,
    ob: usize,
    na: u32,
    /// The number the second index is drawn below: N_b, or N_a − 1 for a = b.
    nj: u32,
    /// 1 for a = b (the second index skips the first), else 0: an integer, not a bool, so
    /// that the pair's draw has no branch on the class's kind (its choice is unpredictable).
    skip: u32,
    /// The majorant's rate per unit bound: (2 P/(M − 1)) s_ab (C/2) vscale, P the class's
    /// pairs (the monodisperse M (π^{1/2}/8) vscale for one species).
    rate_per_bound: f64,
    /// Its rate now, rate_per_bound × its bound.
    rate: f64,
    /// Its share of the 53-bit integers, [start, start + width) with width ≈ 2⁵³ rate/Λ,
    /// and bound/width (a candidate's integer in the share, less start, times this is its
    /// acceptance draw, uniform on [0, bound)).
    start: u64,
    per_unit: f64,
    /// Its bound of |v_p − v_q|: the largest speed of a plus that of b (the two largest of a
    /// where a = b).
    bound: f64,
    /// The pair's μ_ji, μ_ij and half reduced mass ([`PairConst`]), its ε evaluator and
    /// its index.
    wi: f64,
    wj: f64,
    half_mred: f64,
    rest: &'a Restitution,
    pair: usize,
    /// Accepted collisions of the class in this block.
    collisions: u64,
}

/// Two independent uniform indices in [0, `na`) and [0, `nb`) from one 64-bit draw where
/// possible (Lemire's method on each half, redrawn on rejection; for nb = na − 1 exactly
/// the draws of [`rng::pair`]).
#[inline]
fn two_below(r: &mut rng::Rng, na: u32, nb: u32) -> (u32, u32) {
    use rand_core::RngCore;
    let x = r.next_u64();
    let mut mi = (x >> 32) * na as u64;
    let mut mj = (x & 0xffff_ffff) * nb as u64;
    if (mi as u32) < na {
        let threshold = na.wrapping_neg() % na;
        while (mi as u32) < threshold {
            mi = r.next_u32() as u64 * na as u64;
        }
    }
    if (mj as u32) < nb {
        let threshold = nb.wrapping_neg() % nb;
        while (mj as u32) < threshold {
            mj = r.next_u32() as u64 * nb as u64;
        }
    }
    ((mi >> 32) as u32, (mj >> 32) as u32)
}

/// The bound of class `c` from the species' two largest squared speeds.
#[inline]
fn class_bound(c: &Class, t1: &[f64], t2: &[f64]) -> f64 {
    if c.a == c.b {
        t1[c.a].sqrt() + t2[c.a].sqrt()
    } else {
        t1[c.a].sqrt() + t1[c.b].sqrt()
    }
}

/// 2⁵³: the candidates' class draws are integers below it.
const FULL: u64 = 1 << 53;

/// The classes' rates from their bounds, their shares of [0, 2⁵³) (the last ends at 2⁵³
/// exactly) and the integers that end every share but the last (`cum`); returns Λ.
fn rates(classes: &mut [Class], t1: &[f64], t2: &[f64], cum: &mut Vec<u64>) -> f64 {
    for c in classes.iter_mut() {
        c.bound = class_bound(c, t1, t2);
        c.rate = c.rate_per_bound * c.bound;
    }
    let lam = classes.iter().map(|c| c.rate).sum::<f64>();
    cum.clear();
    let (mut acc, mut start) = (0.0, 0u64);
    let last = classes.len() - 1;
    for (k, c) in classes.iter_mut().enumerate() {
        acc += c.rate;
        let end = if k == last {
            FULL
        } else {
            ((acc / lam * FULL as f64) as u64).clamp(start, FULL)
        };
        c.start = start;
        c.per_unit = c.bound / (end - start) as f64;
        if k < last {
            cum.push(end);
        }
        start = end;
    }
    lam
}

/// Collide one block of a mixture for a step of length `dt`: candidates per class of pairs
/// (a, b) with the class's own majorant (its acceptance factor s_ab in its rate, its bound
/// from the largest speeds of its two species), so that the acceptance |g|/bound does not
/// fall with the spread of the diameters and masses; the class of a candidate drawn by the
/// classes' rates (no draw for one class: one species is the monodisperse loop, bit for bit).
#[allow(clippy::too_many_arguments)]
fn collide_block(
    out: &mut [Particle],
    sp: &[u8],
    off: &[usize],
    lambda: f64,
    vscale: f64,
    dt: f64,
    env: &Env,
    r: &mut rng::Rng,
) -> Result<(BlockStats, Vec<u64>)> {
    let ns = env.ns;
    let flight = vscale * dt;
    let (mut t1, mut t2) = (vec![0.0f64; ns], vec![0.0f64; ns]);
    let counts: Vec<usize> = off.windows(2).map(|w| w[1] - w[0]).collect();
    for (p, &s) in out.iter_mut().zip(sp.iter()) {
        for k in 0..3 {
            p.v[k] *= lambda;
            p.r[k] += flight * p.v[k];
        }
        let s = s as usize;
        insert_top2(&mut t1[s], &mut t2[s], dot(p.v, p.v));
    }
    let m = out.len();
    let mut st = BlockStats::default();
    let mf = m as f64;
    let mut classes = Vec::with_capacity(env.npairs);
    for a in 0..ns {
        for b in a..ns {
            let (na, nb) = (counts[a] as f64, counts[b] as f64);
            let p = if a == b {
                na * (na - 1.0) / 2.0
            } else {
                na * nb
            };
            if p <= 0.0 || m < 2 {
                continue;
            }
            let pc = env.consts[a * ns + b];
            let rate_per_bound = (2.0 * p / (mf - 1.0) * pc.s) * env.rate / 2.0 * vscale;
            classes.push(Class {
                a,
                b,
                oa: off[a],
                ob: off[b],
                na: counts[a] as u32,
                nj: if a == b {
                    counts[a] as u32 - 1
                } else {
                    counts[b] as u32
                },
                skip: u32::from(a == b),
                rate_per_bound,
                rate: 0.0,
                start: 0,
                per_unit: 0.0,
                bound: 0.0,
                wi: pc.wi,
                wj: pc.wj,
                half_mred: pc.half_mred,
                rest: &env.rests[pc.pair],
                pair: pc.pair,
                collisions: 0,
            });
        }
    }
    let mut cum = Vec::with_capacity(classes.len());
    let lam = rates(&mut classes, &t1, &t2, &mut cum);
    if dt > 0.0 && lam > 0.0 {
        let mut run = Run {
            out,
            classes: &mut classes,
            cum,
            t1: &mut t1,
            t2: &mut t2,
            lam,
            vscale,
            dt,
            st: &mut st,
        };
        if run.classes.len() == 1 {
            run.collide::<true>(r)?;
        } else {
            run.collide::<false>(r)?;
        }
    }
    let mut pairs = vec![0u64; env.npairs];
    for c in &classes {
        pairs[c.pair] += c.collisions;
    }
    st.sum_v2 = out
        .iter()
        .zip(sp.iter())
        .map(|(p, &s)| env.masses[s as usize] * dot(p.v, p.v))
        .sum();
    Ok((st, pairs))
}

/// A block's collision loop over its classes.
struct Run<'a, 'b> {
    out: &'a mut [Particle],
    classes: &'a mut [Class<'b>],
    cum: Vec<u64>,
    t1: &'a mut [f64],
    t2: &'a mut [f64],
    lam: f64,
    vscale: f64,
    dt: f64,
    st: &'a mut BlockStats,
}

impl Run<'_, '_> {
    /// The candidates of the step and their collisions. `ONE`: a single class, no class
    /// drawn and the draws of the monodisperse loop in its order (one species is the
    /// monodisperse run bit for bit). Otherwise one uniform 53-bit integer z picks the class
    /// (the number of share ends at or below it, counted without branches and without a
    /// conversion to floating point, which would lengthen the chain from the generator to
    /// the particles' loads) and is also the candidate's acceptance draw: given the class k,
    /// z − start_k is uniform on its share's width W_k ≈ 2⁵³ Λ_k/Λ, so
    /// x = (z − start_k) G_k/W_k is uniform on [0, G_k) (in steps of G_k/W_k) and independent
    /// of everything else drawn for the candidate: the law of a fresh uniform times G_k, one
    /// generator call fewer per candidate. The class's probability is W_k/2⁵³, Λ_k/Λ to
    /// within 2⁻⁵³, as with a floating-point uniform.
    fn collide<const ONE: bool>(&mut self, r: &mut rng::Rng) -> Result<()> {
        use rand_core::RngCore;
        // the loop's state in locals (kept in registers: through `self` the compiler stored
        // the generator's state, τ and the counts to memory on every candidate)
        let out = &mut *self.out;
        let classes = &mut *self.classes;
        let (t1, t2) = (&mut *self.t1, &mut *self.t2);
        let cum = &mut self.cum;
        let (vscale, dt) = (self.vscale, self.dt);
        let mut lam = self.lam;
        let last = classes.len() - 1;
        let (mut candidates, mut collisions) = (0u64, 0u64);
        let (mut epsilon_sum, mut energy_lost) = (0.0f64, 0.0f64);
        let mut dirs = [[0.0f64; 3]; DIR_BATCH];
        let mut next_dir = DIR_BATCH;
        let mut inv_rate = 1.0 / lam;
        let mut tau = 0.0;
        loop {
            let e: f64 = Exp1.sample(r);
            tau += e * inv_rate;
            if tau >= dt {
                break;
            }
            candidates += 1;
            let (k, z) = if ONE {
                (0, 0)
            } else {
                let z = r.next_u64() >> 11;
                let below = cum.iter().map(|&c| usize::from(z >= c)).sum::<usize>();
                (below.min(last), z)
            };
            let c = &classes[k];
            // one draw for both kinds of class (no branch on the kind): for a = b the second
            // index is drawn among the N_a − 1 others, as rng::pair does
            let (i, j) = two_below(r, c.na, c.nj);
            let j = j + (c.skip & u32::from(j >= i));
            let (i, j) = (c.oa + i as usize, c.ob + j as usize);
            let (vi, vj) = (out[i].v, out[j].v);
            let g = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
            let g2 = dot(g, g);
            let x = if ONE {
                rng::uniform(r) * c.bound
            } else {
                ((z - c.start) as i64) as f64 * c.per_unit
            };
            if x * x >= g2 {
                continue;
            }
            if next_dir == DIR_BATCH {
                for w in dirs.iter_mut() {
                    *w = rng::unit_vector(r);
                }
                next_dir = 0;
            }
            let w = dirs[next_dir];
            next_dir += 1;
            let gn = rules::normal_part(g, g2.sqrt(), w);
            let vimp2 = dot(gn, gn);
            let eps = c.rest.epsilon_sq(vimp2)?;
            let (fi, fj) = (c.wi * (1.0 + eps), c.wj * (1.0 + eps));
            let di = [fi * gn[0], fi * gn[1], fi * gn[2]];
            let dj = [fj * gn[0], fj * gn[1], fj * gn[2]];
            let (mut wi, mut wj) = (vi, vj);
            for k in 0..3 {
                wi[k] -= di[k];
                wj[k] += dj[k];
            }
            let lag = vscale * (dt - tau);
            out[i].v = wi;
            out[j].v = wj;
            for k in 0..3 {
                out[i].r[k] -= lag * di[k];
                out[j].r[k] += lag * dj[k];
            }
            collisions += 1;
            epsilon_sum += eps;
            energy_lost += c.half_mred * (1.0 - eps * eps) * vimp2 * vscale * vscale;
            let (a, b) = (c.a, c.b);
            classes[k].collisions += 1;
            let c1 = insert_top2(&mut t1[a], &mut t2[a], dot(wi, wi));
            let c2 = insert_top2(&mut t1[b], &mut t2[b], dot(wj, wj));
            if c1 || c2 {
                lam = rates(classes, t1, t2, cum);
                inv_rate = 1.0 / lam;
            }
        }
        self.lam = lam;
        self.st.candidates += candidates;
        self.st.collisions += collisions;
        self.st.epsilon_sum += epsilon_sum;
        self.st.energy_lost += energy_lost;
        Ok(())
    }
}
