//! The state of an EDMD run in and out: checkpoints (the whole state, every particle's
//! scheduled event included, written and read back bit for bit, and checked on loading),
//! the state's digest, and the per-particle arrays in particle order.

use super::calendar::Calendar;
use super::prediction::{Cand, OTHERS};
use super::species::{Mix, MIXTURE_TAG};
use super::{unpack, Config, Edmd, Warm, CELL_BITS, CHECKPOINT_KIND, CONTACT_TOLERANCE, NIL};
use crate::checkpoint::{Reader, Writer};
use crate::dsmc::check_species;
use crate::dsmc::state::read_mixture;
use crate::error::{Error, Result};
use crate::forcing::Drive;
use std::path::Path;

impl Edmd {
    /// Positions at the state's time, σ, wrapped into [0, L) (up to rounding at the faces).
    pub fn positions(&self) -> Vec<[f64; 3]> {
        let now = self.internal(self.t_state).max(self.clock);
        self.by_id(|s| self.position_at(s, now))
    }

    /// Periodic images crossed since t = 0 (unwrapped position = position + image · L).
    pub fn images(&self) -> Vec<[i32; 3]> {
        self.by_id(|s| self.image[s])
    }

    /// Velocities, (T0/m)^{1/2}.
    pub fn velocities(&self) -> Vec<[f64; 3]> {
        self.by_id(|s| self.hot[s].v.map(|x| x * self.vs))
    }

    /// Per-particle values in particle order (the input order), from storage slots.
    pub(super) fn by_id<T: Copy + Default>(&self, f: impl Fn(usize) -> T) -> Vec<T> {
        let mut out = vec![T::default(); self.cfg.n];
        for (s, &i) in self.id.iter().enumerate() {
            out[i as usize] = f(s);
        }
        out
    }

    /// Write the whole state to `path` atomically (format: [`crate::checkpoint`], payload
    /// documented in `docs/checkpoints.md`); `extra` is stored alongside, verbatim.
    pub fn save(&self, path: &Path, extra: &[u8]) -> Result<()> {
        let n = self.cfg.n;
        let mut w = Writer::new();
        w.reserve(400 + extra.len() + n * 140);
        let c = &self.cfg;
        w.u64(c.n as u64);
        w.f64(c.packing_fraction);
        w.u64(c.seed);
        w.f64(c.tc);
        w.f64(c.cell);
        w.f64(c.equilibration);
        w.model(&c.model);
        w.u64(self.nc as u64);
        for x in [
            self.clock,
            self.vs,
            self.t_base,
            self.t_state,
            self.sum_v2,
            self.et_mark,
            self.epsilon_sum,
            self.energy_lost,
            self.virial,
            self.energy_time,
            self.sqrt_u_time,
            self.queue.width(),
        ] {
            w.f64(x);
        }
        for x in [
            self.collisions,
            self.tc_elastic,
            self.events,
            self.crossings,
            self.stale,
            self.syncs,
            self.queue.buckets() as u64,
            self.queue.base(),
            self.since_sync,
        ] {
            w.u64(x);
        }
        w.bytes(extra);
        let mut f = Vec::with_capacity(n * 14);
        for h in &self.hot {
            f.extend_from_slice(&h.r);
            f.extend_from_slice(&h.v);
            f.push(h.t);
        }
        w.f64s(&f);
        // per particle its candidate's time and a lower bound of the other collisions' times
        // (+inf: none), for which the candidate's time serves
        let cand_t: Vec<f64> = self
            .warm
            .iter()
            .flat_map(|w| {
                let c = w.cand;
                [c.t, if c.others() { c.t } else { f64::INFINITY }]
            })
            .collect();
        w.f64s(&cand_t);
        w.f64s(self.queue.times());
        w.f64s(&self.r0.concat());
        w.f64s(&self.last);
        let counts: Vec<u32> = self.hot.iter().map(|h| h.count).collect();
        w.u32s(&counts);
        let cells: Vec<u32> = self.warm.iter().map(|w| w.cell & CELL_BITS).collect();
        w.u32s(&cells);
        let partners: Vec<u32> = self.warm.iter().map(|w| w.cand.partner).collect();
        w.u32s(&partners);
        let pcounts: Vec<u32> = self.warm.iter().map(|w| w.cand.tag & !OTHERS).collect();
        w.u32s(&pcounts);
        let im: Vec<u32> = self.image.iter().flatten().map(|&x| x as u32).collect();
        w.u32s(&im);
        w.u32s(&self.id);
        // a mixture has no drive: its section, or the drive's (each only where there is one)
        if self.mix.is_some() {
            self.write_mixture(&mut w);
        } else {
            self.write_drive(&mut w);
        }
        w.save(path, CHECKPOINT_KIND)
    }

    /// Load a state written by [`Edmd::save`], with its `extra` bytes. The file is verified
    /// whole first and the state checked (cells, partners, no overlaps); nothing half-read is
    /// returned.
    pub fn load(path: &Path) -> Result<(Edmd, Vec<u8>)> {
        let bad = |m: &str| Error::Checkpoint(m.to_string());
        let mut r = Reader::open(path, CHECKPOINT_KIND)?;
        let n = usize::try_from(r.u64()?).map_err(|_| bad("particle count"))?;
        let cfg = Config {
            n,
            packing_fraction: r.f64()?,
            seed: r.u64()?,
            tc: r.f64()?,
            cell: r.f64()?,
            equilibration: r.f64()?,
            model: r.model()?,
            drive: Drive::FREE,
            kick_interval: 0.0,
            mixture: None,
        };
        cfg.validate()
            .map_err(|e| Error::Checkpoint(format!("invalid parameters: {e}")))?;
        let nc = r.u64()? as usize;
        let s: Vec<f64> = (0..12).map(|_| r.f64()).collect::<Result<_>>()?;
        let u: Vec<u64> = (0..9).map(|_| r.u64()).collect::<Result<_>>()?;
        let extra = r.bytes()?;
        let f = r.f64s(7 * n)?;
        let coll_t = r.f64s(2 * n)?;
        let times = r.f64s(n)?;
        let r0 = r.f64s(3 * n)?;
        let last = r.f64s(if cfg.tc > 0.0 { n } else { 0 })?;
        let counts = r.u32s(n)?;
        let cell_of = r.u32s(n)?;
        let partner = r.u32s(n)?;
        let pcount = r.u32s(n)?;
        let im = r.u32s(3 * n)?;
        let id = r.u32s(n)?;
        let mut cfg = cfg;
        let mut kicks = super::drive::Kicks::NONE;
        let mut mix_state = None;
        if !r.at_end() {
            let bits = r.u64()?;
            if bits == MIXTURE_TAG {
                let (mix, species, pairs) = read_mixture(&mut r, n)?;
                cfg.mixture = Some(mix);
                mix_state = Some((species, pairs));
            } else {
                kicks = super::drive::read_drive(&mut r, &mut cfg, s[3], f64::from_bits(bits))?;
            }
        }
        r.finish()?;
        cfg.validate()
            .map_err(|e| Error::Checkpoint(format!("invalid parameters: {e}")))?;
        if nc != cfg.cells_per_axis() {
            return Err(bad("the cell grid does not match the parameters"));
        }
        // allocated only now: every array was present, so n is that of the file
        let mut e = Edmd::empty(cfg)?;
        if let (Some(mix), Some((species, pairs))) = (&e.cfg.mixture, mix_state) {
            check_species(mix, &species, n).map_err(|x| bad(&format!("{x}")))?;
            if pairs.len() != mix.n_pairs() {
                return Err(bad("the pairs' collisions do not match the mixture"));
            }
            let mut m = Mix::new(mix, species, 1.0);
            m.pair_collisions = pairs;
            e.mix = Some(m);
        }
        let (width, nb) = (s[11], u[6] as usize);
        let pow2 = |x: f64| x > 0.0 && x.is_finite() && x.log2().fract() == 0.0;
        if !(pow2(s[1])
            && s.iter().all(|x| x.is_finite())
            && width > 0.0
            && nb.is_power_of_two()
            && (64..(1 << 30)).contains(&nb))
        {
            return Err(bad("invalid clock, velocity unit or calendar"));
        }
        if !(f.iter().chain(&r0).all(|x| x.is_finite())
            && coll_t
                .iter()
                .chain(&times)
                .all(|x| !x.is_nan() && *x >= 0.0)
            && last.iter().all(|x| !x.is_nan()))
        {
            return Err(bad("non-finite positions, velocities or event times"));
        }
        if cell_of
            .iter()
            .any(|&c| unpack(c).iter().any(|&x| x >= nc) || c >> 30 != 0)
            || partner.iter().any(|&p| p != NIL && p as usize >= n)
        {
            return Err(bad("a cell or partner index out of range"));
        }
        let mut seen = vec![false; n];
        for &i in &id {
            if i as usize >= n || std::mem::replace(&mut seen[i as usize], true) {
                return Err(bad("the particle identities are not a permutation"));
            }
        }
        for i in 0..n {
            let h = &mut e.hot[i];
            h.r = [f[7 * i], f[7 * i + 1], f[7 * i + 2]];
            h.v = [f[7 * i + 3], f[7 * i + 4], f[7 * i + 5]];
            h.t = f[7 * i + 6];
            h.count = counts[i];
            e.r0[i] = [r0[3 * i], r0[3 * i + 1], r0[3 * i + 2]];
            e.warm[i] = Warm {
                cand: Cand::new(
                    coll_t[2 * i],
                    partner[i],
                    pcount[i],
                    coll_t[2 * i + 1].is_finite(),
                ),
                cell: cell_of[i],
            };
            e.image[i] = [im[3 * i] as i32, im[3 * i + 1] as i32, im[3 * i + 2] as i32];
        }
        e.last = last;
        e.clock = s[0];
        e.vs = s[1];
        e.t_base = s[2];
        e.t_state = s[3];
        e.sum_v2 = s[4];
        e.et_mark = s[5];
        e.epsilon_sum = s[6];
        e.energy_lost = s[7];
        e.virial = s[8];
        e.energy_time = s[9];
        e.sqrt_u_time = s[10];
        e.collisions = u[0];
        e.tc_elastic = u[1];
        e.events = u[2];
        e.crossings = u[3];
        e.stale = u[4];
        e.syncs = u[5];
        e.since_sync = u[8];
        e.id = id;
        e.kicks = kicks;
        let check = e.sum_mv2();
        if !(e.sum_v2 > 0.0 && ((check - e.sum_v2) / e.sum_v2).abs() < 1e-9) {
            return Err(bad("the stored temperature does not match the particles"));
        }
        // the event state must be one the engine can have produced: particles stored at or
        // before the clock and inside their cells, events not before the clock and not after
        // the particle's next cell crossing, and a bucket width that keeps every finite event
        // time's bucket index finite
        let clock = e.clock;
        let tol = 1e-9 * e.cs.max(1.0);
        for i in 0..n {
            let h = &e.hot[i];
            let c = unpack(e.warm[i].cell);
            let inside = (0..3).all(|k| {
                h.r[k] >= c[k] as f64 * e.cs - tol && h.r[k] <= (c[k] + 1) as f64 * e.cs + tol
            });
            if !(inside && h.t >= 0.0 && h.t <= clock) {
                return Err(bad("a particle lies outside its cell or after the clock"));
            }
            let t = times[i];
            // (and the crossing's axis, which the file does not hold, set with the cell)
            if !(t >= clock && t <= e.cross_time(i).max(clock)) {
                return Err(bad(
                    "an event time is before the clock or after a cell crossing",
                ));
            }
        }
        let latest = times
            .iter()
            .filter(|t| t.is_finite())
            .fold(0.0f64, |a, &b| a.max(b));
        if !(clock >= 0.0 && latest / width < 2f64.powi(60) && u[7] < 1 << 62) {
            return Err(bad(
                "the calendar's bucket width does not fit the event times",
            ));
        }
        e.rebuild_cell_lists();
        e.queue = Calendar::new(n, nb, width, 0.0);
        e.queue.set_base(u[7]);
        for (i, &t) in times.iter().enumerate() {
            e.queue.set(i, t);
        }
        e.set_laws();
        if e.min_distance() < 1.0 - CONTACT_TOLERANCE {
            return Err(bad("two spheres overlap"));
        }
        Ok((e, extra))
    }

    /// Identity of the state: a CRC-32 of the positions and velocities (in particle order)
    /// and the time, for bit-identity tests.
    pub fn state_digest(&self) -> u32 {
        let mut h = crc32fast::Hasher::new();
        for p in self.positions().iter().chain(self.velocities().iter()) {
            for x in p {
                h.update(&x.to_le_bytes());
            }
        }
        h.update(&self.time().to_le_bytes());
        h.finalize()
    }
}
