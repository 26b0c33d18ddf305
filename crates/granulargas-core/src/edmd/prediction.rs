//! The prediction of events: a particle's next event is the earlier of its next cell crossing
//! and the earliest collision found in the cells around it (all 27, or after a crossing only
//! the 9 newly adjacent ones), kept as its candidate ([`Cand`]: the partner's collision
//! counter at prediction, so that a stale event is seen) and scheduled in the calendar; all
//! events predicted afresh at a synchronisation. The event loop that processes them is in the
//! parent module.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::calendar::Calendar;
use super::{dot, unpack, Edmd, Hot, CELL_BITS, NIL};
use crate::mem::prefetch;

/// A predicted collision: internal time (+inf: none), partner (NIL: none), and in `tag` the
/// partner's collision counter at prediction (its low 31 bits) and in bit 31 whether the
/// search found other collisions too.
///
/// Whether there were others is all that is kept of them: when the candidate is
/// invalidated and there were none, the particle has no collision with a partner that has
/// not collided since (those with partners that have are found by the partners' own
/// searches), so no new search is needed; this spares most searches after an invalidation.
/// The flag shares the counter's word so that the per-particle event data fit 24 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Cand {
    pub(super) t: f64,
    pub(super) partner: u32,
    pub(super) tag: u32,
}

/// Bit of [`Cand::tag`]: other collisions were found.
pub(super) const OTHERS: u32 = 1 << 31;

pub(super) const NO_CAND: Cand = Cand {
    t: f64::INFINITY,
    partner: NIL,
    tag: 0,
};

impl Cand {
    /// A candidate with `partner` at `t`, whose collision counter is `count`, and whether
    /// the search found `others`.
    #[inline]
    pub(super) fn new(t: f64, partner: u32, count: u32, others: bool) -> Cand {
        Cand {
            t,
            partner,
            tag: (count & !OTHERS) | if others { OTHERS } else { 0 },
        }
    }
    /// Whether the partner's collision counter is still `count` (mod 2^31): the
    /// candidate is not stale. (A partner would need 2^31 collisions between prediction and
    /// event to fool it.)
    #[inline]
    pub(super) fn current(&self, count: u32) -> bool {
        (count ^ self.tag) & !OTHERS == 0
    }
    /// Whether the search found other collisions.
    #[inline]
    pub(super) fn others(&self) -> bool {
        self.tag & OTHERS != 0
    }
}

/// The earliest of a stream of (time, partner), and whether there were others.
#[derive(Clone, Copy, Debug)]
pub(super) struct Best {
    first: (f64, u32),
    others: bool,
}

impl Best {
    pub(super) const NONE: Best = Best {
        first: (f64::INFINITY, NIL),
        others: false,
    };

    #[inline]
    pub(super) fn offer(&mut self, e: (f64, u32)) {
        if e.0 == f64::INFINITY {
            return;
        }
        if better(e, self.first) {
            self.others |= self.first.0 != f64::INFINITY;
            self.first = e;
        } else {
            self.others = true;
        }
    }
}

/// Lexicographic minimum of (time, partner): independent of the order of the search.
#[inline]
fn better(a: (f64, u32), b: (f64, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

impl Edmd {
    /// Relative position r_j + shift − r_i at `now` (r_i given at `now`) and relative
    /// velocity v_j − v_i, for j's data `h`: the one expression of both prediction and
    /// collision.
    #[inline]
    pub(super) fn relative(
        h: &Hot,
        ri: [f64; 3],
        vi: [f64; 3],
        shift: [f64; 3],
        now: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let dt = now - h.t;
        (
            [
                h.r[0] + h.v[0] * dt + shift[0] - ri[0],
                h.r[1] + h.v[1] * dt + shift[1] - ri[1],
                h.r[2] + h.v[2] * dt + shift[2] - ri[2],
            ],
            [h.v[0] - vi[0], h.v[1] - vi[1], h.v[2] - vi[2]],
        )
    }

    /// Collision time of i (at `ri`, `vi` at `now`) with j (data `h`, image `shift`) at the
    /// contact distance σ_ij = `contact2`^{1/2} (1 for one species): >= now, or +inf.
    #[inline]
    fn predict(
        h: &Hot,
        ri: [f64; 3],
        vi: [f64; 3],
        shift: [f64; 3],
        now: f64,
        contact2: f64,
    ) -> f64 {
        let (dr, dv) = Self::relative(h, ri, vi, shift, now);
        // Computed whole and selected at the end: whether a pair approaches is a coin toss
        // for the branch predictor. Approaching (b < 0) with D = b² − v² s > 0: the first
        // root s/(√D − b); overlapping by rounding (s <= 0): now.
        let b = dot(dr, dv);
        let s = dot(dr, dr) - contact2;
        let v2 = dot(dv, dv);
        let disc = b * b - v2 * s;
        let t = now + (s / (disc.max(0.0).sqrt() - b)).max(0.0);
        if b < 0.0 && disc > 0.0 {
            t
        } else {
            f64::INFINITY
        }
    }

    /// Earliest collision of i with the particles of the 27 cells around its own, better
    /// than `best`.
    #[inline]
    fn scan_full(&self, i: usize, now: f64, best: Best) -> Best {
        if self.mix.is_some() {
            self.scan::<3, 0, true>(i, now, best)
        } else {
            self.scan::<3, 0, false>(i, now, best)
        }
    }

    /// Earliest collision of i with the particles of the 9 cells at offset `dir` (±1) along
    /// `axis` from its cell (those that became adjacent when it entered), better than `best`.
    #[inline]
    pub(super) fn scan_slab(&self, i: usize, now: f64, axis: usize, dir: i32, best: Best) -> Best {
        if self.mix.is_some() {
            self.scan_slab_of::<true>(i, now, axis, dir, best)
        } else {
            self.scan_slab_of::<false>(i, now, axis, dir, best)
        }
    }

    #[inline(always)]
    fn scan_slab_of<const MIX: bool>(
        &self,
        i: usize,
        now: f64,
        axis: usize,
        dir: i32,
        best: Best,
    ) -> Best {
        // one instance per slab, so that each has its ranges as constants
        match (axis, dir > 0) {
            (0, false) => self.scan::<0, -1, MIX>(i, now, best),
            (0, true) => self.scan::<0, 1, MIX>(i, now, best),
            (1, false) => self.scan::<1, -1, MIX>(i, now, best),
            (1, true) => self.scan::<1, 1, MIX>(i, now, best),
            (_, false) => self.scan::<2, -1, MIX>(i, now, best),
            (_, true) => self.scan::<2, 1, MIX>(i, now, best),
        }
    }

    /// Earliest collision of i with the particles of the cells around its own, better than
    /// `best`: all 27 for `AXIS` = 3, else the 9 at offset `DIR` along `AXIS`; with `MIX`
    /// each pair at its own contact distance (the mixture's species), else at σ.
    #[inline(always)]
    fn scan<const AXIS: usize, const DIR: i32, const MIX: bool>(
        &self,
        i: usize,
        now: f64,
        mut best: Best,
    ) -> Best {
        // a mixture's row of σ_ij² for i's species, and the slots' species
        let (row, species): (&[f64], &[u8]) = match (&self.mix, MIX) {
            (Some(m), true) => {
                let s = m.species[i] as usize * m.ns;
                (&m.contact2[s..s + m.ns], &m.species)
            }
            _ => (&[], &[]),
        };
        let range = |k: usize| -> (usize, usize) {
            if AXIS == k {
                ((DIR + 1) as usize, (DIR + 1) as usize)
            } else {
                (0, 2)
            }
        };
        let ri = self.position_at(i, now);
        let vi = self.hot[i].v;
        let c = unpack(self.warm[i].cell);
        let nc = self.nc;
        let l = self.l;
        // Per axis, the cells at offsets −1, 0, +1 and their periodic shifts (nc >= 3: no
        // cell twice).
        let around = |x: usize| -> [(usize, f64); 3] {
            [
                if x == 0 { (nc - 1, -l) } else { (x - 1, 0.0) },
                (x, 0.0),
                if x + 1 == nc { (0, l) } else { (x + 1, 0.0) },
            ]
        };
        let (ax, ay, az) = (around(c[0]), around(c[1]), around(c[2]));
        // Pass 1: the occupied cells as a 27-bit mask, bit ix + 3 (iy + 3 iz) for the offsets
        // (ix − 1, iy − 1, iz − 1): one load per row of up to three cells. Per row k = iy +
        // 3 iz, its first cell's index and its shifts in y and z.
        let (x_lo, x_hi) = range(0);
        let width = (x_hi - x_lo + 1) as u32;
        let x0 = c[0] as isize + x_lo as isize - 1;
        let mut base = [0usize; 9];
        let mut shift_yz = [(0.0, 0.0); 9];
        let mut mask = 0u32;
        let (y_lo, y_hi) = range(1);
        let (z_lo, z_hi) = range(2);
        for iz in z_lo..z_hi + 1 {
            for iy in y_lo..y_hi + 1 {
                let row = az[iz].0 * nc + ay[iy].0;
                let k = iy + 3 * iz;
                base[k] = row * nc;
                shift_yz[k] = (ay[iy].1, az[iz].1);
                mask |= self.occupied.run(row, x0, width) << (x_lo + 3 * k);
            }
        }
        // Pass 2: their heads (independent loads), prefetching the first particles, so that
        // the misses overlap instead of following one another.
        let mut heads = [(NIL, 0u8); 27];
        let mut m = 0usize;
        while mask != 0 {
            let bit = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let h = self.cell_head[base[bit / 3] + ax[bit % 3].0];
            if let Some(p) = self.hot.get(h as usize) {
                prefetch(p);
            }
            heads[m] = (h, bit as u8);
            m += 1;
        }
        // Pass 3: the lists, skipping i itself in a full search (a prediction against itself
        // would find nothing: their relative position and velocity are exactly zero; the
        // test costs less than the prediction).
        for &(h, bit) in &heads[..m] {
            let bit = bit as usize;
            let (sy, sz) = shift_yz[bit / 3];
            let shift = [ax[bit % 3].1, sy, sz];
            let mut j = h;
            while j != NIL {
                let h = &self.hot[j as usize];
                if AXIS != 3 || j as usize != i {
                    let c2 = if MIX {
                        row[species[j as usize] as usize]
                    } else {
                        1.0
                    };
                    best.offer((Self::predict(h, ri, vi, shift, now, c2), j));
                }
                j = h.next;
            }
        }
        best
    }

    /// Next cell crossing of i: (time, axis, direction ±1). Direction 0: never.
    #[inline]
    pub(super) fn crossing(&self, i: usize) -> (f64, usize, i32) {
        let h = &self.hot[i];
        let c = unpack(self.warm[i].cell);
        let mut best = (f64::INFINITY, 0usize, 0i32);
        for k in 0..3 {
            let v = h.v[k];
            let up = v > 0.0;
            let face = (c[k] + up as usize) as f64 * self.cs;
            let dt = if v != 0.0 {
                (face - h.r[k]) / v
            } else {
                f64::INFINITY
            };
            if dt < best.0 {
                best = (dt, k, if up { 1 } else { -1 });
            }
        }
        if best.2 == 0 {
            return best;
        }
        (h.t + best.0.max(0.0), best.1, best.2)
    }

    /// Record `best` as i's collision candidates and return i's next event time.
    #[inline]
    fn record(&mut self, i: usize, best: Best) -> f64 {
        let (t, j) = best.first;
        let count = if j == NIL {
            0
        } else {
            self.hot[j as usize].count
        };
        self.warm[i].cand = Cand::new(t, j, count, best.others);
        self.cross_time(i).min(t).max(self.clock)
    }

    /// Time of i's next cell crossing, its axis kept with its cell for the event (so that
    /// the crossing and the prefetch of the event's data need not compute it again).
    #[inline]
    pub(super) fn cross_time(&mut self, i: usize) -> f64 {
        let (t, axis, dir) = self.crossing(i);
        let axis = if dir == 0 { 3 } else { axis as u32 };
        let w = &mut self.warm[i];
        w.cell = (w.cell & CELL_BITS) | (axis << 30);
        t
    }

    #[inline]
    pub(super) fn schedule(&mut self, i: usize, best: Best) {
        let t = self.record(i, best);
        self.queue.set(i, t);
    }

    pub(super) fn reschedule_full(&mut self, i: usize) {
        let best = self.scan_full(i, self.clock, Best::NONE);
        self.schedule(i, best);
    }

    /// What i's candidates still tell: the candidate if its partner has not collided since;
    /// nothing known (but nothing to search) if it was invalidated with no other collision
    /// found; None when a new search is needed.
    #[inline]
    pub(super) fn surviving(&self, i: usize) -> Option<Best> {
        let w = &self.warm[i];
        let c = w.cand;
        if c.partner == NIL {
            return Some(Best {
                first: (f64::INFINITY, NIL),
                others: c.others(),
            });
        }
        if c.current(self.hot[c.partner as usize].count) {
            Some(Best {
                first: (c.t, c.partner),
                others: c.others(),
            })
        } else if !c.others() {
            Some(Best::NONE)
        } else {
            None
        }
    }

    /// Predict every event afresh at the clock and rebuild the calendar, with a bucket width
    /// of 4 mean leads per bucket count (a few entries per bucket).
    pub(super) fn rebuild_events(&mut self) {
        let n = self.cfg.n;
        let now = self.clock;
        let mut times = vec![0.0; n];
        let (mut lead, mut finite) = (0.0, 0usize);
        for i in 0..n {
            let best = self.scan_full(i, now, Best::NONE);
            let t = self.record(i, best);
            times[i] = t;
            if t.is_finite() {
                lead += t - now;
                finite += 1;
            }
        }
        let nb = ((n / 2).max(64)).next_power_of_two();
        let mean = if finite > 0 {
            lead / finite as f64
        } else {
            1.0
        };
        let width = if mean > 0.0 && mean.is_finite() {
            4.0 * mean / nb as f64
        } else {
            1.0
        };
        self.queue = Calendar::new(n, nb, width, now);
        for (i, &t) in times.iter().enumerate() {
            self.queue.set(i, t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The candidate's tag: the flag never makes a stale candidate current or a current one
    /// stale, and any change of the counter's low 31 bits is seen.
    #[test]
    fn candidate_tag_keeps_counter_and_flag_apart() {
        for count in [0u32, 1, 12345, OTHERS - 1, OTHERS, u32::MAX] {
            for others in [false, true] {
                let c = Cand::new(1.0, 0, count, others);
                assert_eq!(c.others(), others);
                assert!(c.current(count));
                assert!(
                    c.current(count ^ OTHERS),
                    "bit 31 of the counter must not count"
                );
                for bit in 0..31 {
                    assert!(!c.current(count ^ (1 << bit)), "count {count} bit {bit}");
                }
                assert!(!c.current(count.wrapping_add(1)));
            }
        }
        assert!(!NO_CAND.others());
    }

    /// A search's flag: set by a second finite offer whatever the order, not by infinite
    /// ones.
    #[test]
    fn best_flags_other_collisions() {
        let mut b = Best::NONE;
        b.offer((f64::INFINITY, 3));
        assert!(!b.others && b.first.1 == NIL);
        b.offer((2.0, 5));
        assert!(!b.others && b.first == (2.0, 5));
        b.offer((1.0, 7));
        assert!(b.others && b.first == (1.0, 7));
        let mut b = Best::NONE;
        b.offer((1.0, 7));
        b.offer((2.0, 5));
        assert!(b.others && b.first == (1.0, 7));
    }
}
