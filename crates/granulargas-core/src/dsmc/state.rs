//! The state of a DSMC run in and out: checkpoints (the whole state, written and read back
//! bit for bit, and checked on loading), the parameters' part of a checkpoint, and the state's
//! digest.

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
        if !r.at_end() {
            cfg.drive = Drive {
                friction: r.f64()?,
                noise: r.f64()?,
            };
            if cfg.drive.is_free() {
                return Err(Error::Checkpoint("a stored drive that does nothing".into()));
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
        let check = ordered_sum(&parts, |s| s.iter().map(|p| dot(p.v, p.v)).sum::<f64>());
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
    })
}
