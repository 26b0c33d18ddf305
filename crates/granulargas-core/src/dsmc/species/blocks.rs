//! A mixture's blocks: the gather that groups a block's particles by species, the classes
//! of pairs with their majorants, and the collision loop (see the parent module's docs for
//! the process).

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::super::{dot, insert_top2, place_transposed, BlockStats, Particle, DIR_BATCH};
use super::{evaluators, MixState, Mixture, PairConst};
use crate::error::Result;
use crate::rng::{self, purpose};
use crate::rules::{self, Restitution};
use rand_distr::{Distribution, Exp1};
use rayon::prelude::*;

/// The blocks of one step of a mixture: each block's particles (`jobs`, already split of
/// the particles' second buffer) with their species gathered alongside into `ms.spare`, then
/// collided ([`collide_block`]). Returns the blocks' statistics and the pair counts of the
/// step; `ms` is not changed otherwise (the caller swaps the buffers on success).
#[allow(clippy::too_many_arguments)]
pub(in crate::dsmc) fn run_blocks(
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

/// Gather a block's particles and species where [`place_transposed`] puts them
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
