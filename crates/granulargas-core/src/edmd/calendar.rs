//! The event calendar of [`super::Edmd`]: one entry per particle (its next event time), with
//! O(1) expected cost per update, as in the queues of Paul (J. Comput. Phys. 221, 615 (2007))
//! and Smallenburg's EDMD.
//!
//! Time is cut into buckets of width Δ. Entries of the current bucket (and any in the past)
//! sit in a small array sorted latest first, so that the earliest is the last; entries of
//! the next `nb` buckets in per-bucket intrusive doubly linked lists; later ones in one "far"
//! list, swept into the buckets once per revolution. When the array runs empty the next
//! bucket is moved into it and sorted. Δ is chosen by the engine so that a bucket holds a few
//! entries.
//!
//! Why a sorted array and not a binary heap: the current bucket is filled once (a handful of
//! entries, sorted in one go) and then almost only emptied from its end, in O(1); an entry
//! enters it later only when it is scheduled within the current bucket, and leaves from its
//! middle only when a partner's event is rescheduled there, both rare (a new event's lead is
//! about a bucket count of widths). A heap pays O(log k) moves, each with a position update,
//! on every fill and every release. The price is O(k) for those rare entries, which stays
//! small because Δ keeps k small: the largest current bucket seen was 22 entries in a gas of
//! 10⁴ at φ = 0.2 with ε = 0.5 and 35 at φ = 0.3 with ε = 0.2, both deep into clustering.
//!
//! The order in which entries leave is the total order of (time, particle index), whatever
//! Δ, the bucket count or the current bucket: an entry's bucket is a monotone function of its
//! time. A calendar rebuilt from the per-particle times (after loading a checkpoint) therefore
//! releases the events in exactly the order of the original. Hand-written because no crate
//! offers an indexed calendar queue with that guarantee and update-in-place.

use crate::mem::prefetch;

const NIL: u32 = u32::MAX;
/// `loc` values: CURRENT the current bucket's array, BUCKET + b bucket b, FAR the far list,
/// OUT none.
const CURRENT: u32 = 0;
const BUCKET: u32 = 1 << 31;
const FAR: u32 = u32::MAX;
const OUT: u32 = u32::MAX - 1;

#[derive(Clone, Debug)]
pub(crate) struct Calendar {
    time: Vec<f64>,
    loc: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    heads: Vec<u32>,
    far: u32,
    /// The current bucket's entries (time, particle), latest first.
    current: Vec<(f64, u32)>,
    width: f64,
    inv_width: f64,
    mask: u64,
    base: u64,
    in_buckets: usize,
    in_far: usize,
    /// A node of the next bucket's list, walked one node per event ([`Calendar::look_ahead`])
    /// so that the walk of that list when it moves into the current array finds its nodes in
    /// cache (the walk is a chain of dependent loads, one cache miss per node otherwise).
    ahead: u32,
}

#[inline]
fn less(a: (f64, u32), b: (f64, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

impl Calendar {
    /// An empty calendar for `n` particles with `nb` buckets (a power of two) of `width`,
    /// the current bucket being the one of time `now`.
    pub(crate) fn new(n: usize, nb: usize, width: f64, now: f64) -> Calendar {
        debug_assert!(nb.is_power_of_two() && nb < (1 << 30));
        let mut c = Calendar {
            time: vec![f64::INFINITY; n],
            loc: vec![OUT; n],
            next: vec![NIL; n],
            prev: vec![NIL; n],
            heads: vec![NIL; nb],
            far: NIL,
            current: Vec::with_capacity(64),
            width,
            inv_width: 1.0 / width,
            mask: nb as u64 - 1,
            base: 0,
            in_buckets: 0,
            in_far: 0,
            ahead: NIL,
        };
        c.base = c.key(now);
        c
    }

    /// Bucket width Δ.
    pub(crate) fn width(&self) -> f64 {
        self.width
    }
    /// Number of buckets.
    pub(crate) fn buckets(&self) -> usize {
        self.heads.len()
    }
    /// The current bucket.
    pub(crate) fn base(&self) -> u64 {
        self.base
    }
    /// Set the current bucket (when rebuilding a saved calendar; before any insertion).
    pub(crate) fn set_base(&mut self, base: u64) {
        self.base = base;
    }
    /// All scheduled times.
    pub(crate) fn times(&self) -> &[f64] {
        &self.time
    }
    /// Heap bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.time.capacity() * 8
            + (self.loc.capacity() + self.next.capacity() + self.prev.capacity()) * 4
            + self.heads.capacity() * 4
            + self.current.capacity() * 16
    }

    /// The current bucket's entry after the earliest: the event after the next unless the
    /// next one schedules an earlier one (a guess, for prefetching).
    #[inline]
    pub(crate) fn second(&self) -> Option<usize> {
        let n = self.current.len();
        n.checked_sub(2).map(|k| self.current[k].1 as usize)
    }

    /// One step of the walk of the next bucket's list: a particle whose event is among the
    /// next few (the engine prefetches its data), or None. Only a hint: entries that moved
    /// since may lead the walk astray, which costs nothing but a useless prefetch.
    #[inline]
    pub(crate) fn look_ahead(&mut self) -> Option<usize> {
        let i = self.ahead as usize;
        let n = *self.next.get(i)?;
        self.ahead = n;
        self.touch(n as usize);
        Some(i)
    }

    #[inline]
    fn touch(&self, i: usize) {
        if let (Some(n), Some(t), Some(l)) = (self.next.get(i), self.time.get(i), self.loc.get(i)) {
            prefetch(n);
            prefetch(t);
            prefetch(l);
        }
    }

    #[inline]
    fn key(&self, t: f64) -> u64 {
        // t >= 0; saturating: +inf (never) maps to u64::MAX
        (t * self.inv_width) as u64
    }

    /// Schedule particle `i` at time `t` (>= 0, or +inf for never), replacing its entry.
    #[inline]
    pub(crate) fn set(&mut self, i: usize, t: f64) {
        self.remove(i);
        self.insert(i, t);
    }

    fn insert(&mut self, i: usize, t: f64) {
        self.time[i] = t;
        let k = self.key(t);
        if k <= self.base {
            self.current_insert(i, t);
        } else if k - self.base <= self.mask {
            let b = (k & self.mask) as usize;
            let h = self.heads[b];
            Self::link(&mut self.next, &mut self.prev, &mut self.heads[b], h, i);
            self.loc[i] = BUCKET + b as u32;
            self.in_buckets += 1;
        } else {
            let h = self.far;
            Self::link(&mut self.next, &mut self.prev, &mut self.far, h, i);
            self.loc[i] = FAR;
            self.in_far += 1;
        }
    }

    #[inline]
    fn link(next: &mut [u32], prev: &mut [u32], head: &mut u32, h: u32, i: usize) {
        next[i] = h;
        prev[i] = NIL;
        if h != NIL {
            prev[h as usize] = i as u32;
        }
        *head = i as u32;
    }

    #[inline]
    fn unlink(next: &mut [u32], prev: &mut [u32], head: &mut u32, i: usize) {
        let (p, n) = (prev[i], next[i]);
        if p == NIL {
            *head = n;
        } else {
            next[p as usize] = n;
        }
        if n != NIL {
            prev[n as usize] = p;
        }
    }

    fn remove(&mut self, i: usize) {
        let l = self.loc[i];
        match l {
            OUT => return,
            FAR => {
                Self::unlink(&mut self.next, &mut self.prev, &mut self.far, i);
                self.in_far -= 1;
            }
            l if l >= BUCKET => {
                let b = (l - BUCKET) as usize;
                Self::unlink(&mut self.next, &mut self.prev, &mut self.heads[b], i);
                self.in_buckets -= 1;
            }
            _ => self.current_remove(i),
        }
        self.loc[i] = OUT;
    }

    /// The earliest entry (time, particle), or None when nothing is ever scheduled.
    /// `soon(i)` is called for each particle whose entry moves into the current array: its
    /// event is among the next few (the engine prefetches its data).
    #[inline]
    pub(crate) fn peek_with(&mut self, soon: impl Fn(usize)) -> Option<(f64, u32)> {
        if let Some(&e) = self.current.last() {
            return Some(e);
        }
        self.refill(soon)
    }

    /// The earliest entry (time, particle), or None when nothing is ever scheduled.
    #[cfg(test)]
    pub(crate) fn peek(&mut self) -> Option<(f64, u32)> {
        self.peek_with(|_| {})
    }

    #[inline(never)]
    fn refill(&mut self, soon: impl Fn(usize)) -> Option<(f64, u32)> {
        loop {
            if !self.current.is_empty() {
                // a bucket's entries arrive in list order: sort them once, latest first (the
                // order of `less`, reversed; Equal only for an entry against itself)
                self.current.sort_unstable_by(|a, b| {
                    if less(*b, *a) {
                        std::cmp::Ordering::Less
                    } else if less(*a, *b) {
                        std::cmp::Ordering::Greater
                    } else {
                        std::cmp::Ordering::Equal
                    }
                });
                return self.current.last().copied();
            }
            if self.in_buckets == 0 {
                // nothing within the horizon: jump to the earliest far entry
                let mut kmin = u64::MAX;
                let mut i = self.far;
                while i != NIL {
                    kmin = kmin.min(self.key(self.time[i as usize]));
                    i = self.next[i as usize];
                }
                if kmin == u64::MAX {
                    return None;
                }
                self.base = kmin;
                self.sweep_far();
                continue;
            }
            self.base += 1;
            if self.base & self.mask == 0 {
                self.sweep_far();
            }
            let b = (self.base & self.mask) as usize;
            let mut i = self.heads[b];
            self.heads[b] = NIL;
            while i != NIL {
                let n = self.next[i as usize];
                self.in_buckets -= 1;
                soon(i as usize);
                self.current.push((self.time[i as usize], i));
                self.loc[i as usize] = CURRENT;
                i = n;
            }
            self.ahead = self.heads[(b + 1) & self.mask as usize];
            self.touch(self.ahead as usize);
        }
    }

    /// Move far entries that are now within the horizon to their buckets (or the current
    /// array).
    fn sweep_far(&mut self) {
        let mut i = self.far;
        while i != NIL {
            let n = self.next[i as usize];
            let k = self.key(self.time[i as usize]);
            if k == u64::MAX || k - self.base.min(k) > self.mask {
                i = n;
                continue;
            }
            let t = self.time[i as usize];
            self.remove(i as usize);
            self.insert(i as usize, t);
            i = n;
        }
    }

    /// Put i (at `t`) into the current bucket's array at its place (latest first).
    fn current_insert(&mut self, i: usize, t: f64) {
        let e = (t, i as u32);
        let c = &mut self.current;
        let mut p = c.len();
        c.push(e);
        while p > 0 && less(c[p - 1], e) {
            c[p] = c[p - 1];
            p -= 1;
        }
        c[p] = e;
        self.loc[i] = CURRENT;
    }

    /// Take i out of the current bucket's array: at its end, unless i is not the earliest.
    fn current_remove(&mut self, i: usize) {
        let c = &mut self.current;
        if c.last().is_some_and(|e| e.1 as usize == i) {
            c.pop();
            return;
        }
        let p = c
            .iter()
            .rposition(|e| e.1 as usize == i)
            .expect("an entry marked current is in the current bucket");
        c.remove(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    /// Against a sorted reference: random updates, including past times, equal times and
    /// +inf, in any bucket configuration, release entries in (time, index) order.
    #[test]
    fn releases_in_time_then_index_order() {
        for (nb, width) in [(64usize, 0.01), (64, 10.0), (1024, 0.0003), (64, 1e-9)] {
            let n = 500;
            let mut r = rng::stream(11, 0, nb as u64, 0);
            let mut cal = Calendar::new(n, nb, width, 0.0);
            let mut reference = vec![f64::INFINITY; n];
            let mut now = 0.0;
            for i in 0..n {
                let t = now + 3.0 * rng::uniform(&mut r);
                cal.set(i, t);
                reference[i] = t;
            }
            for step in 0..20_000 {
                let (t, i) = cal.peek().unwrap();
                let expect = (0..n).map(|k| (reference[k], k as u32)).fold(
                    (f64::INFINITY, u32::MAX),
                    |a, b| if less(b, a) { b } else { a },
                );
                assert_eq!((t, i), expect, "step {step}");
                // the entry after the earliest, when the current bucket holds it, is the
                // second in the order
                if let Some(k) = cal.second() {
                    let second = (0..n)
                        .filter(|&q| q != i as usize)
                        .map(|q| (reference[q], q as u32))
                        .fold(
                            (f64::INFINITY, u32::MAX),
                            |a, b| if less(b, a) { b } else { a },
                        );
                    assert_eq!(k as u32, second.1, "step {step}");
                }
                // the walk ahead is only a hint: it must not change what is released
                if let Some(k) = cal.look_ahead() {
                    assert!(k < n);
                }
                assert!(t >= now);
                now = t;
                // reschedule the popped entry and a random other one
                let dt = match step % 7 {
                    0 => 0.0,
                    1 => f64::INFINITY,
                    2 => 50.0 * rng::uniform(&mut r),
                    _ => rng::uniform(&mut r),
                };
                let t_new = now + dt;
                cal.set(i as usize, t_new);
                reference[i as usize] = t_new;
                let k = rng::below(&mut r, n as u32) as usize;
                if reference[k].is_finite() || step % 3 == 0 {
                    let t2 = now + rng::uniform(&mut r);
                    cal.set(k, t2);
                    reference[k] = t2;
                }
            }
        }
    }

    /// Undisturbed, the walk ahead visits exactly the entries of the bucket after the
    /// current one.
    #[test]
    fn look_ahead_walks_the_next_bucket() {
        let (n, nb, width) = (2000, 256, 0.01);
        let mut r = rng::stream(12, 0, 0, 0);
        let mut cal = Calendar::new(n, nb, width, 0.0);
        let mut times: Vec<f64> = (0..n).map(|_| 2.0 * rng::uniform(&mut r)).collect();
        for (i, &t) in times.iter().enumerate() {
            cal.set(i, t);
        }
        // empty the current bucket (its entries went straight to the current array), so that the
        // next peek moves a bucket into the current array and starts the walk
        let b0 = cal.base();
        for i in 0..n {
            if cal.key(times[i]) == b0 {
                times[i] = f64::INFINITY;
                cal.set(i, f64::INFINITY);
            }
        }
        cal.peek().unwrap();
        let next = cal.base() + 1;
        let mut want: Vec<usize> = (0..n).filter(|&i| cal.key(times[i]) == next).collect();
        let mut got: Vec<usize> = std::iter::from_fn(|| cal.look_ahead()).collect();
        want.sort_unstable();
        got.sort_unstable();
        assert!(
            want.len() > 2,
            "a test with an empty next bucket tests nothing"
        );
        assert_eq!(got, want);
    }

    #[test]
    fn only_never_entries_give_none() {
        let mut cal = Calendar::new(3, 64, 1.0, 0.0);
        for i in 0..3 {
            cal.set(i, f64::INFINITY);
        }
        assert!(cal.peek().is_none());
        cal.set(1, 1e6);
        assert_eq!(cal.peek(), Some((1e6, 1)));
    }
}
