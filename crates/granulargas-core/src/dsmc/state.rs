//! The state of a DSMC run in and out: checkpoints (the whole state, written and read back
//! bit for bit, and checked on loading), the parameters' part of a checkpoint, and the state's
//! digest.
//!
//! A mixture's checkpoint holds, after the particles, the tag [`MIXTURE_TAG`] (the bits of a
//! NaN, which no drive's friction is), the number of species S, the masses, diameters and
//! fractions (S f64 each), the S (S + 1)/2 pair laws, the species of the particles (a byte
//! string) and the collisions of each pair (u64). A monodisperse checkpoint is unchanged.

/// The tag of a checkpoint's mixture section (a quiet NaN's bits, "MIXTUR").
pub const MIXTURE_TAG: u64 = 0x7ff8_4d49_5854_5552;

use super::species::{check_species, MixState, Mixture};
use super::{dot, ordered_sum, Config, Dsmc, Particle, CHECKPOINT_KIND, CHUNK};
use crate::checkpoint::{Reader, Writer};
use crate::error::{try_filled, Error, Result};
use crate::forcing::Drive;
use std::path::Path;

impl Dsmc {
    /// Identity of the state: a CRC-32 of the particle data (velocities in stored units and
    /// displacements) and the time, for bit-identity tests.
    pub fn state_digest(&self) -> u32 {
        let mut h = crc32fast::Hasher::new();
        for p in &self.parts {
            for x in p.v.iter().chain(p.r.iter()) {
                h.update(&x.to_le_bytes());
            }
        }
        h.update(&self.t.to_le_bytes());
        h.finalize()
    }

    /// Write the whole state to `path` atomically (format: [`crate::checkpoint`], payload
    /// documented in `docs/checkpoints.md`); `extra` is stored alongside, verbatim (the Python
    /// layer keeps its records of observations there).
    pub fn save(&self, path: &Path, extra: &[u8]) -> Result<()> {
        let mut w = Writer::new();
        w.reserve(200 + extra.len() + self.cfg.n * 48);
        write_config(&mut w, &self.cfg);
        w.u64(self.step);
        w.f64(self.t);
        w.f64(self.vscale);
        w.f64(self.sum_v2);
        w.u64(self.collisions);
        w.u64(self.candidates);
        w.f64(self.epsilon_sum);
        w.f64(self.energy_lost);
        w.bytes(extra);
        for p in &self.parts {
            w.f64s(&p.v);
            w.f64s(&p.r);
        }
        // the drive, after the particles and only where there is one: a free run's
        // checkpoint is that of a granulargas without drives
        if !self.cfg.drive.is_free() {
            w.f64(self.cfg.drive.friction);
            w.f64(self.cfg.drive.noise);
        }
        if let (Some(ms), Some(mix)) = (&self.mix, &self.cfg.mixture) {
            write_mixture(&mut w, mix, &ms.species, &ms.pair_collisions);
        }
        w.save(path, CHECKPOINT_KIND)
    }

    /// Load a state written by [`Dsmc::save`], with its `extra` bytes. The file is verified
    /// whole first (see [`crate::checkpoint::Reader`]); nothing half-read is returned.
    pub fn load(path: &Path) -> Result<(Dsmc, Vec<u8>)> {
        let mut r = Reader::open(path, CHECKPOINT_KIND)?;
        let mut cfg = read_config(&mut r)?;
        let step = r.u64()?;
        let t = r.f64()?;
        let vscale = r.f64()?;
        let sum_v2 = r.f64()?;
        let collisions = r.u64()?;
        let candidates = r.u64()?;
        let epsilon_sum = r.f64()?;
        let energy_lost = r.f64()?;
        let extra = r.bytes()?;
        let raw = r.f64s(
            cfg.n
                .checked_mul(6)
                .ok_or_else(|| Error::Checkpoint("the particle count exceeds the file".into()))?,
        )?;
        let mut mix_state = None;
        if !r.at_end() {
            let bits = r.u64()?;
            if bits == MIXTURE_TAG {
                let (mix, species, pairs) = read_mixture(&mut r, cfg.n)?;
                cfg.mixture = Some(mix);
                mix_state = Some((species, pairs));
            } else {
                cfg.drive = Drive {
                    friction: f64::from_bits(bits),
                    noise: r.f64()?,
                };
                if cfg.drive.is_free() {
                    return Err(Error::Checkpoint("a stored drive that does nothing".into()));
                }
            }
        }
        r.finish()?;
        cfg.validate()
            .map_err(|e| Error::Checkpoint(format!("invalid parameters: {e}")))?;
        let parts: Vec<Particle> = raw
            .chunks_exact(6)
            .map(|c| Particle {
                v: [c[0], c[1], c[2]],
                r: [c[3], c[4], c[5]],
            })
            .collect();
        // a power of two, as the engine keeps it
        let pow2 = vscale > 0.0 && vscale.is_finite() && (vscale.log2().fract() == 0.0);
        if !(t.is_finite() && t >= 0.0 && pow2) {
            return Err(Error::Checkpoint("invalid time or velocity scale".into()));
        }
        if parts
            .iter()
            .any(|p| !(p.v.iter().chain(&p.r).all(|x| x.is_finite())))
        {
            return Err(Error::Checkpoint("non-finite velocity or position".into()));
        }
        let check = match (&cfg.mixture, &mix_state) {
            (Some(mix), Some((species, pairs))) => {
                check_species(mix, species, cfg.n)
                    .map_err(|e| Error::Checkpoint(format!("invalid species: {e}")))?;
                if pairs.iter().sum::<u64>() != collisions {
                    return Err(Error::Checkpoint(
                        "the pairs' collisions do not add up to the collisions".into(),
                    ));
                }
                parts
                    .iter()
                    .zip(species)
                    .map(|(p, &s)| mix.masses[s as usize] * dot(p.v, p.v))
                    .sum::<f64>()
            }
            _ => ordered_sum(&parts, |s| s.iter().map(|p| dot(p.v, p.v)).sum::<f64>()),
        };
        if !(sum_v2 > 0.0 && ((check - sum_v2) / sum_v2).abs() < 1e-9) {
            return Err(Error::Checkpoint(
                "the stored temperature does not match the particles".into(),
            ));
        }
        if !(epsilon_sum.is_finite() && energy_lost.is_finite()) || candidates < collisions {
            return Err(Error::Checkpoint("inconsistent collision counters".into()));
        }
        let n_chunks = cfg.n.div_ceil(CHUNK);
        let spare = try_filled(
            "the DSMC particles' second buffer",
            cfg.n,
            Particle::default(),
        )?;
        let d = Dsmc {
            cfg,
            spare,
            perm: (0..n_chunks as u32).collect(),
            parts,
            t,
            step,
            vscale,
            sum_v2,
            collisions,
            candidates,
            epsilon_sum,
            energy_lost,
            rest: None,
            mix: match mix_state {
                Some((species, pairs)) => Some(MixState::new(species, pairs)?),
                None => None,
            },
        };
        Ok((d, extra))
    }
}

fn write_config(w: &mut Writer, cfg: &Config) {
    w.u64(cfg.n as u64);
    w.u64(cfg.seed);
    w.f64(cfg.collisions_per_step);
    w.u64(cfg.block_size as u64);
    w.model(&cfg.model);
}

fn read_config(r: &mut Reader) -> Result<Config> {
    let n = r.u64()? as usize;
    let seed = r.u64()?;
    let collisions_per_step = r.f64()?;
    let block_size = r.u64()? as usize;
    let model = r.model()?;
    Ok(Config {
        n,
        model,
        seed,
        collisions_per_step,
        block_size,
        drive: Drive::FREE,
        mixture: None,
    })
}

/// A checkpoint's mixture section, of either engine: the tag, the mixture, the particles'
/// species and the pairs' collisions ([`read_mixture`] reads it back).
pub(crate) fn write_mixture(w: &mut Writer, mix: &Mixture, species: &[u8], pairs: &[u64]) {
    w.u64(MIXTURE_TAG);
    w.u64(mix.n_species() as u64);
    w.f64s(&mix.masses);
    w.f64s(&mix.diameters);
    w.f64s(&mix.fractions);
    for law in &mix.laws {
        w.model(law);
    }
    w.bytes(species);
    for &c in pairs {
        w.u64(c);
    }
}

/// The mixture section after the tag: the mixture, the particles' species and the pairs'
/// collisions (checked by the caller against the particles), of either engine.
pub(crate) fn read_mixture(r: &mut Reader, n: usize) -> Result<(Mixture, Vec<u8>, Vec<u64>)> {
    let s = r.u64()? as usize;
    if s == 0 || s > super::MAX_SPECIES {
        return Err(Error::Checkpoint(format!("{s} species (allowed: 1 to 32)")));
    }
    let masses = r.f64s(s)?;
    let diameters = r.f64s(s)?;
    let fractions = r.f64s(s)?;
    let mut laws = Vec::with_capacity(s * (s + 1) / 2);
    for _ in 0..s * (s + 1) / 2 {
        laws.push(r.model()?);
    }
    let species = r.bytes()?;
    if species.len() != n {
        return Err(Error::Checkpoint(
            "the species array does not match the particles".into(),
        ));
    }
    let mut pairs = Vec::with_capacity(laws.len());
    for _ in 0..laws.len() {
        pairs.push(r.u64()?);
    }
    let mix = Mixture {
        masses,
        diameters,
        fractions,
        laws,
    };
    Ok((mix, species, pairs))
}
