//! Event-driven molecular dynamics (EDMD) of N viscoelastic hard spheres, of one species or a
//! mixture, in a periodic cubic box: the actual dynamics of the gas, without the molecular chaos
//! DSMC and the kinetic theory assume.
//!
//! # Units
//! Lengths in σ, masses m = 1, velocities in (T0/m)^{1/2}: the "natural" time unit is
//! σ (m/T0)^{1/2}. The public time is in τ_c(0), the Enskog mean collision time of the
//! initial state, τ_c(0)^{-1} = ω0 = 4 π^{1/2} g2(σ) n σ² (T0/m)^{1/2} with the
//! Carnahan–Starling g2(σ) = (1 − φ/2)/(1 − φ)³ (as in [`crate::dsmc`] and the kinetic theory),
//! so that results of the three lie on the same axes.
//!
//! # Mixtures
//! [`Edmd::with_species`] runs spheres of several species ([`species`]): lengths in the
//! largest diameter σ_max (the cells, sized by it, keep this scheme), masses in the mean mass
//! m̄, velocities in (T0/m̄)^{1/2}, time in τ_c(0) of the mixture's Enskog frequency with the
//! BMCSL contact values; each pair touches at σ_ij and collides with its own law and the
//! masses' shares of the momentum exchange; the engine stores Σ m v² where one species stores
//! Σ v². The species of each storage slot is looked up per prediction (one byte per particle,
//! beside the cache line of `Hot`, which is full). A one-species mixture is this engine, bit
//! for bit.
//!
//! # Algorithm
//! * **Cells**: the box is cut into nc³ cubic cells of edge ≥ σ (target [`Config::cell`]);
//!   each cell keeps a singly linked list of its particles. A particle's possible partners
//!   are in the 27 cells around it; crossing a cell face is an event, after which only the
//!   9 newly adjacent cells are searched.
//! * **Events**: each particle has one scheduled event, the earlier of its next cell crossing
//!   and the earliest collision found in its neighbourhood, with that partner's collision
//!   counter at prediction (DynamO's scheme). An event whose partner has collided since is
//!   stale: the particle's neighbourhood is searched again. The events sit in a calendar
//!   queue ([`calendar`]): O(1) per event.
//! * **Lazy streaming**: a particle's position is stored at the time of its last event and
//!   advanced only when an event touches it (or at a synchronisation).
//! * **Collisions**: eq. `directcoll` ([`rules::collide`]) with ε(|g·e|) of any restitution
//!   [`Model`](crate::restitution::Model) with 0 < ε <= 1; optionally the TC model of Luding
//!   & McNamara: a collision within `tc` of either partner's previous collision is elastic.
//! * **Inelastic collapse**: a law with ε < 1 at vanishing impact speed (a constant ε, a table
//!   that holds a low-end value below 1) lets the collisions of a few particles pile up
//!   without bound in a finite time (McNamara & Young), and the run would stall; at a
//!   synchronisation due to the event count the engine stops such a run with an error that
//!   says so and names the TC model, when those events took less than
//!   [`COLLAPSE_MEAN_FREE_TIMES`] mean free times. Viscoelastic spheres, and any law that is
//!   elastic as the impact speed vanishes, do not collapse.
//! * **Synchronisations**: when the internal clock passes [`CLOCK_MAX`] or the stored
//!   temperature drops below 1/4, every particle is advanced to the clock, the clock restarts
//!   at 0, the velocities are multiplied by a power of two (exact) so that the stored
//!   temperature returns to [1/4, 1], and all events are predicted afresh. Nothing
//!   underflows however far the gas cools, and the clock keeps full precision.
//!
//! # Robustness
//! Collision times are computed in the cancellation-free form s/(√D − b); an approaching
//! pair found overlapping by rounding collides at once; the collision rule and the
//! prediction share one expression for the relative position, so a pair found separating at
//! contact is never predicted again (no livelock at grazing incidence). Ties are broken by
//! particle index, so simultaneous events are processed in a fixed order.
//!
//! # Determinism and checkpoints
//! The run is a function of the configuration (seed) alone; there is no randomness after
//! the initial state. A checkpoint holds the whole state, including every particle's
//! scheduled event; the calendar releases events in (time, index) order whatever its
//! layout, so a loaded run continues bit for bit.
//!
//! # Layout
//! This file holds the state and the event loop (events, synchronisations) and the
//! observables; the events are predicted (the searches of the cells around a particle, its
//! next cell crossing, its candidate) in `prediction`; [`Config`] and the initial state are
//! set up in `setup`, checkpoints and the per-particle arrays are written and read in
//! `state`; the event queue is [`calendar`], the cells' occupancy bits `occupancy`.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

pub(crate) mod calendar;
pub mod drive;
mod occupancy;
mod prediction;
mod setup;
pub mod species;
mod state;
pub mod structure;

use crate::error::{Error, Result};
use crate::mem::prefetch;
use crate::observables::{self, Sums, Totals};
use crate::rules::{self, Restitution};
use calendar::Calendar;
use occupancy::Occupancy;
use prediction::{Cand, NO_CAND};
use std::f64::consts::PI;

pub use setup::Config;
pub use structure::Structure;

/// Kind bytes of an EDMD checkpoint.
pub const CHECKPOINT_KIND: &[u8; 8] = b"EDMD\0\0\0\0";
/// Default target cell edge, σ (measured fastest at φ = 0.1; see docs/benchmarks.md).
pub const DEFAULT_CELL: f64 = 1.0;
/// Default elastic collisions per particle that melt the initial lattice.
pub const DEFAULT_EQUILIBRATION: f64 = 20.0;
/// Largest internal clock before a synchronisation (natural units scaled by the stored
/// velocity unit): keeps the clock's rounding below 6e-14.
pub const CLOCK_MAX: f64 = 256.0;
/// Events per particle between synchronisations that restore the spatial order of the
/// storage (about 17 collisions per particle at φ = 0.1).
pub const SORT_EVENTS_PER_PARTICLE: u64 = 64;
/// The fewest mean free times, at the current temperature, that [`SORT_EVENTS_PER_PARTICLE`]
/// events per particle may take before the run is stopped as an inelastic collapse: 10⁻³.
/// A gas takes about one mean free time per 1.5–4 events per particle (φ = 0.3 … 0.1), dense
/// clusters some 50 times less (at a local φ of 0.6 the Enskog collision frequency is about 50
/// times that of φ = 0.1): 64 events per particle take 0.3 mean free times or more, and 10⁻³
/// is 300 times below that. In an inelastic collapse the collisions of a few particles pile
/// up without bound while the time converges: the window shrinks towards 0.
pub const COLLAPSE_MEAN_FREE_TIMES: f64 = 1e-3;
/// The closest approach accepted in an initial state or a checkpoint, σ: 1 − 1e-9.
pub const CONTACT_TOLERANCE: f64 = 1e-9;
const NIL: u32 = u32::MAX;
const MAX_CELLS_PER_AXIS: usize = 1023;
/// Target edge of the coarse grid of the density-variance clustering indicator, σ.
const DENSITY_GRID_EDGE: f64 = 4.0;

/// The hot per-particle data: one cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Hot {
    /// Position at time `t`, σ (the cell index, not `r`, decides the cell).
    r: [f64; 3],
    /// Velocity, in the stored unit (see [`Edmd::velocity_scale`]).
    v: [f64; 3],
    /// Internal time of `r`.
    t: f64,
    /// Collisions of this particle (wrapping): detects stale events.
    count: u32,
    /// Next particle in the same cell, NIL at the end.
    next: u32,
}

/// The per-particle data of the event bookkeeping: 24 bytes (the periodic images, needed
/// only at the box's edge and by the observables, are kept apart).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Warm {
    /// The earliest collision found.
    cand: Cand,
    /// Cell coordinates x | y << 10 | z << 20, and in bits 30–31 the axis of the next cell
    /// crossing (3: none), set with the event (see [`Edmd::record`]).
    cell: u32,
}

impl Default for Warm {
    fn default() -> Warm {
        Warm {
            cand: NO_CAND,
            cell: 0,
        }
    }
}

/// What only the EDMD engine observes (in [`Observation::engine`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Extras {
    /// Collisions made elastic by the TC rule since t = 0.
    pub tc_elastic: u64,
    /// Events processed since t = 0: collisions, cell crossings, stale events, and
    /// grazing contacts found separating.
    pub events: u64,
    /// Cell crossings since t = 0.
    pub crossings: u64,
    /// Stale events since t = 0.
    pub stale: u64,
    /// Collisional virial Σ σ |Δp| since t = 0, σ (m T0)^{1/2}.
    pub virial: f64,
    /// ∫ E dt since t = 0, T0 σ (m/T0)^{1/2}: with `virial`, the compressibility factor
    /// over an interval is Z = 1 + ΔW / (2 Δ∫E dt).
    pub energy_time: f64,
    /// ∫ u^{1/2} dt since t = 0, τ_c(0): the collision frequency over an interval in units of
    /// the Enskog value is 2 ΔC / (N Δ∫u^{1/2} dt).
    pub sqrt_u_time: f64,
    /// Clustering: variance / mean of the particle counts on a coarse grid of edge ≈ 4 σ
    /// (NaN when the box holds fewer than 2 grid cells per axis).
    pub density_variance: f64,
    /// Clustering: S(k) at the smallest wave vectors 2π/L along x, y, z, averaged.
    pub s_k_min: f64,
}

/// An observation of the EDMD gas (see [`crate::observables`]).
pub type Observation = observables::Observation<Extras>;

/// An EDMD run: its parameters and its whole state.
#[derive(Clone, Debug)]
pub struct Edmd {
    cfg: Config,
    /// ω0 = 1/τ_c(0) of `cfg` (derived once: it converts times at every event).
    omega0: f64,
    l: f64,
    nc: usize,
    cs: f64,
    hot: Vec<Hot>,
    /// Per-particle event data, one struct.
    warm: Vec<Warm>,
    /// Periodic images crossed since t = 0.
    image: Vec<[i32; 3]>,
    cell_head: Vec<u32>,
    /// One bit per cell: occupied. Scans skip empty cells without touching their heads
    /// (at φ = 0.1 four cells in five are empty; the bits stay in cache).
    occupied: Occupancy,
    /// Particle identity of each storage slot (slots are reordered by cell).
    id: Vec<u32>,
    /// Events since the last synchronisation.
    since_sync: u64,
    /// Unwrapped positions at t = 0, σ.
    r0: Vec<[f64; 3]>,
    /// Internal time of each particle's last collision (the TC model only; else empty).
    last: Vec<f64>,
    queue: Calendar,
    /// Internal time of the last event.
    clock: f64,
    /// Stored velocity unit, (T0/m)^{1/2}: a power of two.
    vs: f64,
    /// Natural time at clock = 0, σ (m/T0)^{1/2}.
    t_base: f64,
    /// Time of the state, τ_c(0).
    t_state: f64,
    /// Σ v² in stored units.
    sum_v2: f64,
    /// Internal time up to which `energy_time` is summed.
    et_mark: f64,
    collisions: u64,
    tc_elastic: u64,
    events: u64,
    crossings: u64,
    stale: u64,
    syncs: u64,
    epsilon_sum: f64,
    energy_lost: f64,
    virial: f64,
    energy_time: f64,
    /// ∫ u^{1/2} dt, natural units.
    sqrt_u_time: f64,
    /// The lattice is being melted: collisions are elastic.
    melting: bool,
    /// The ε evaluator of the current velocity unit (derived; not part of the state).
    rest: Restitution,
    /// The drive's next kick ([`drive::Kicks::NONE`] without a drive: at t = +inf).
    kicks: drive::Kicks,
    /// The species' part of a mixture (None: one species).
    mix: Option<species::Mix>,
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn unpack(c: u32) -> [usize; 3] {
    [
        (c & 1023) as usize,
        ((c >> 10) & 1023) as usize,
        ((c >> 20) & 1023) as usize,
    ]
}

#[inline]
fn pack(c: [usize; 3]) -> u32 {
    (c[0] | (c[1] << 10) | (c[2] << 20)) as u32
}

/// The cell-coordinate bits of [`Warm::cell`].
const CELL_BITS: u32 = (1 << 30) - 1;

/// The axis of the next crossing stored in [`Warm::cell`] (3: none).
#[inline]
fn crossing_axis(cell: u32) -> usize {
    (cell >> 30) as usize
}

impl Edmd {
    /// Cell of every particle from its position; cell lists rebuilt.
    fn assign_cells(&mut self) {
        let nc = self.nc;
        let inv = 1.0 / self.cs;
        for i in 0..self.cfg.n {
            let r = self.hot[i].r;
            let c = r.map(|x| ((x * inv).floor().max(0.0) as usize).min(nc - 1));
            self.warm[i].cell = pack(c);
        }
        self.rebuild_cell_lists();
    }

    fn rebuild_cell_lists(&mut self) {
        self.cell_head.iter_mut().for_each(|h| *h = NIL);
        self.occupied.clear_all();
        for i in (0..self.cfg.n).rev() {
            let cc = unpack(self.warm[i].cell);
            let c = self.cell_index(cc);
            self.hot[i].next = self.cell_head[c];
            self.cell_head[c] = i as u32;
            self.occupied.set(cc[2] * self.nc + cc[1], cc[0], true);
        }
    }

    /// Reorder the storage slots by cell (x fastest), so that particles of neighbouring
    /// cells lie close in memory. Call with every particle at the same time (a
    /// synchronisation); the events are then predicted afresh by the caller.
    fn sort_by_cell(&mut self) {
        let n = self.cfg.n;
        let ncell = self.cell_head.len();
        let mut start = vec![0u32; ncell + 1];
        for w in &self.warm {
            start[self.cell_index(unpack(w.cell)) + 1] += 1;
        }
        for k in 0..ncell {
            start[k + 1] += start[k];
        }
        let mut slot = vec![0u32; n];
        for i in 0..n {
            let c = self.cell_index(unpack(self.warm[i].cell));
            slot[i] = start[c];
            start[c] += 1;
        }
        fn permute<T: Copy>(v: &mut Vec<T>, slot: &[u32]) {
            if v.is_empty() {
                return;
            }
            let mut out = v.clone();
            for (i, x) in v.iter().enumerate() {
                out[slot[i] as usize] = *x;
            }
            *v = out;
        }
        permute(&mut self.hot, &slot);
        permute(&mut self.warm, &slot);
        permute(&mut self.image, &slot);
        permute(&mut self.r0, &slot);
        permute(&mut self.last, &slot);
        permute(&mut self.id, &slot);
        if let Some(m) = &mut self.mix {
            permute(&mut m.species, &slot);
        }
        self.rebuild_cell_lists();
    }

    #[inline]
    fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.nc + c[1]) * self.nc + c[0]
    }

    /// Position of particle `i` at internal time `now`.
    #[inline]
    fn position_at(&self, i: usize, now: f64) -> [f64; 3] {
        let h = &self.hot[i];
        let dt = now - h.t;
        [
            h.r[0] + h.v[0] * dt,
            h.r[1] + h.v[1] * dt,
            h.r[2] + h.v[2] * dt,
        ]
    }

    /// Hint the processor to fetch what the event of particle `k` will read: its cell's
    /// neighbourhood's heads and its candidate partner (both its lines: a collision searches
    /// the partner's neighbourhood too). Not the occupancy bits: at under a byte per
    /// particle they stay in L2 (measured: their nine prefetches cost 3 % of the instructions
    /// and saved no time at N = 10⁴ … 10⁶).
    #[inline]
    fn prefetch_neighbourhood(&self, k: usize) {
        let w = &self.warm[k];
        let c = unpack(w.cell);
        let nc = self.nc;
        // the periodic neighbours by comparison, not `%` (an integer division each)
        let around = |x: usize| {
            [
                if x == 0 { nc - 1 } else { x - 1 },
                x,
                if x + 1 == nc { 0 } else { x + 1 },
            ]
        };
        for z in around(c[2]) {
            for y in around(c[1]) {
                let row = z * nc + y;
                prefetch(&self.cell_head[row * nc + c[0]]);
            }
        }
        let p = w.cand.partner as usize;
        if let (Some(h), Some(w)) = (self.hot.get(p), self.warm.get(p)) {
            prefetch(h);
            prefetch(w);
        }
    }

    /// Process the next event if it is at internal time <= `limit`; false when there is none.
    fn process(&mut self, limit: f64) -> Result<bool> {
        let (hot, warm) = (&self.hot, &self.warm);
        let Some((t, i)) = self.queue.peek_with(|k| {
            prefetch(&hot[k]);
            prefetch(&warm[k]);
        }) else {
            return Ok(false);
        };
        if t > limit {
            return Ok(false);
        }
        if let Some(k) = self.queue.look_ahead() {
            prefetch(&self.hot[k]);
            prefetch(&self.warm[k]);
        }
        if let Some(k) = self.queue.second() {
            self.prefetch_neighbourhood(k);
        }
        let i = i as usize;
        let c0 = self.warm[i].cand;
        if t == c0.t && c0.partner != NIL {
            let j = c0.partner as usize;
            if !c0.current(self.hot[j].count) {
                self.clock = t;
                self.stale += 1;
                match self.surviving(i) {
                    Some(best) => self.schedule(i, best),
                    None => self.reschedule_full(i),
                }
            } else {
                self.collide(i, j, t)?;
            }
        } else {
            self.clock = t;
            self.crossings += 1;
            self.cross(i, t);
        }
        self.events += 1;
        Ok(true)
    }

    fn collide(&mut self, i: usize, j: usize, t: f64) -> Result<()> {
        let ri = self.position_at(i, t);
        let rj = self.position_at(j, t);
        let l = self.l;
        // the periodic image of j nearest i (partners in contact are far less than L/2
        // apart): by comparison, not `round` (a libm call per component)
        let shift = [0, 1, 2].map(|k| {
            let d = rj[k] - ri[k];
            if d > 0.5 * l {
                -l
            } else if d < -0.5 * l {
                l
            } else {
                0.0
            }
        });
        let vi = self.hot[i].v;
        let (dr, dv) = Self::relative(&self.hot[j], ri, vi, shift, t);
        let b = dot(dr, dv);
        if b >= 0.0 {
            // grazing contact found separating at contact: no collision (the prediction uses
            // the same expression, so the pair is not predicted again)
            self.clock = t;
            self.reschedule_full(i);
            return Ok(());
        }
        let dist = dot(dr, dr).sqrt();
        // e from i to j: g = v_i − v_j approaches along e, g·e = −b/|dr| > 0
        let e = dr.map(|x| x / dist);
        let gne = -b / dist;
        let v_imp_sq = gne * gne;
        let tc_on = !self.last.is_empty();
        let elastic_tc = tc_on && {
            let tc = self.cfg.tc / self.omega0 * self.vs;
            t - self.last[i] < tc || t - self.last[j] < tc
        };
        let mut vi = self.hot[i].v;
        let mut vj = self.hot[j].v;
        let gn = e.map(|x| x * gne);
        let vs = self.vs;
        // (ε, the change of Σ m v², the energy lost, the virial's term)
        let (eps, change, lost, virial) = if let Some(m) = &mut self.mix {
            let pc = m.pairs[m.species[i] as usize * m.ns + m.species[j] as usize];
            let eps = if elastic_tc {
                1.0
            } else {
                m.rests[pc.pair].epsilon_sq(v_imp_sq)?
            };
            let (mi, mj) = (m.mass(i), m.mass(j));
            let before = mi * dot(vi, vi) + mj * dot(vj, vj);
            let (fi, fj) = (pc.wi * (1.0 + eps), pc.wj * (1.0 + eps));
            for k in 0..3 {
                vi[k] -= fi * gn[k];
                vj[k] += fj * gn[k];
            }
            let after = mi * dot(vi, vi) + mj * dot(vj, vj);
            m.pair_collisions[pc.pair] += 1;
            (
                eps,
                after - before,
                vs * vs * (pc.half_mred * (1.0 - eps * eps) * v_imp_sq),
                vs * pc.mred * (1.0 + eps) * gne * pc.sigma,
            )
        } else {
            let eps = if elastic_tc {
                1.0
            } else {
                self.rest.epsilon_sq(v_imp_sq)?
            };
            let before = dot(vi, vi) + dot(vj, vj);
            rules::collide(&mut vi, &mut vj, gn, eps);
            let after = dot(vi, vi) + dot(vj, vj);
            (
                eps,
                after - before,
                vs * vs * rules::energy_loss(eps, v_imp_sq),
                vs * 0.5 * (1.0 + eps) * gne,
            )
        };
        self.clock = t;
        // ∫E dt and ∫u^{1/2} dt up to now, then the energy change
        self.integrate_to(t);
        self.sum_v2 += change;
        self.energy_lost += lost;
        self.epsilon_sum += eps;
        self.virial += virial;
        self.collisions += 1;
        self.tc_elastic += elastic_tc as u64;
        for (k, r, v) in [(i, ri, vi), (j, rj, vj)] {
            let h = &mut self.hot[k];
            h.r = r;
            h.t = t;
            h.v = v;
            h.count = h.count.wrapping_add(1);
        }
        if tc_on {
            self.last[i] = t;
            self.last[j] = t;
        }
        self.reschedule_full(i);
        self.reschedule_full(j);
        Ok(())
    }

    fn cross(&mut self, i: usize, t: f64) {
        let axis = crossing_axis(self.warm[i].cell);
        debug_assert_eq!(axis, self.crossing(i).1);
        let dir = if self.hot[i].v[axis] > 0.0 { 1 } else { -1 };
        let r = self.position_at(i, t);
        let old = unpack(self.warm[i].cell);
        // unlink i from its cell (lists hold a particle or two: a walk is cheapest)
        let oc = self.cell_index(old);
        let nc = self.nc;
        if self.cell_head[oc] == i as u32 {
            self.cell_head[oc] = self.hot[i].next;
            if self.cell_head[oc] == NIL {
                self.occupied.set(old[2] * nc + old[1], old[0], false);
            }
        } else {
            let mut p = self.cell_head[oc] as usize;
            while self.hot[p].next != i as u32 {
                p = self.hot[p].next as usize;
            }
            self.hot[p].next = self.hot[i].next;
        }
        let mut c = old;
        let mut r = r;
        if dir > 0 {
            if c[axis] + 1 == nc {
                c[axis] = 0;
                r[axis] -= self.l;
                self.image[i][axis] += 1;
            } else {
                c[axis] += 1;
            }
        } else if c[axis] == 0 {
            c[axis] = nc - 1;
            r[axis] += self.l;
            self.image[i][axis] -= 1;
        } else {
            c[axis] -= 1;
        }
        self.warm[i].cell = pack(c);
        let nci = self.cell_index(c);
        let h = &mut self.hot[i];
        h.r = r;
        h.t = t;
        h.next = self.cell_head[nci];
        self.cell_head[nci] = i as u32;
        self.occupied.set(c[2] * nc + c[1], c[0], true);
        let Some(best) = self.surviving(i) else {
            self.reschedule_full(i);
            return;
        };
        // only the slab of cells that just became adjacent
        let best = self.scan_slab(i, t, axis, dir, best);
        self.schedule(i, best);
    }

    /// The integrals of E and u^{1/2} over time, from `et_mark` to internal time `t`, for
    /// piecewise constant energy: E dt_nat = vs Σv²/2 dt_int, u^{1/2} dt_nat =
    /// (Σv²/3N)^{1/2} dt_int.
    fn integrals_to(&self, t: f64) -> (f64, f64) {
        let dt = (t - self.et_mark).max(0.0);
        (
            self.energy_time + self.vs * 0.5 * self.sum_v2 * dt,
            self.sqrt_u_time + (self.sum_v2 / (3.0 * self.cfg.n as f64)).sqrt() * dt,
        )
    }

    fn integrate_to(&mut self, t: f64) {
        (self.energy_time, self.sqrt_u_time) = self.integrals_to(t);
        self.et_mark = t;
    }

    fn maybe_sync(&mut self) -> Result<()> {
        self.since_sync += 1;
        let crowded = self.since_sync > SORT_EVENTS_PER_PARTICLE * self.cfg.n as u64;
        if self.clock > CLOCK_MAX || self.sum_v2 < 0.75 * self.cfg.n as f64 || crowded {
            if crowded && !self.melting {
                self.check_collapse()?;
            }
            self.sync();
        }
        Ok(())
    }

    /// At a synchronisation due to the event count: an error if those events (64 per
    /// particle) took less than [`COLLAPSE_MEAN_FREE_TIMES`] mean free times. The clock is
    /// the internal time since the last synchronisation, over which the collision frequency
    /// is ω0 √T_s per unit of internal time with T_s = Σv²/(3N) the stored temperature, which
    /// only falls between synchronisations (ε <= 1): ω0 √T_s(now) × clock is at most the mean
    /// free times passed.
    fn check_collapse(&self) -> Result<()> {
        let n = self.cfg.n as f64;
        let times = self.omega0 * (self.sum_v2 / (3.0 * n)).sqrt() * self.clock;
        if times >= COLLAPSE_MEAN_FREE_TIMES {
            return Ok(());
        }
        let slow = match self.cfg.model.epsilon(0.0) {
            Ok(e) => format!(
                "ε = {} as the impact speed vanishes",
                crate::error::number(e)
            ),
            Err(_) => "ε below 1 at small impact speeds".to_string(),
        };
        let now = (self.t_base + self.clock / self.vs) * self.omega0;
        Err(Error::Collapse(format!(
            "inelastic collapse at t = {} τ_c(0): the last {} events per particle took {:.2e} \
             mean free times, the collisions of some particles pile up without bound; a law \
             with {slow} collapses without the TC model: give tc > 0 (e.g. 1e-4 τ_c(0))",
            crate::error::number(now),
            SORT_EVENTS_PER_PARTICLE,
            times
        )))
    }

    /// Advance every particle to the clock, restart the clock at 0, rescale velocities by a
    /// power of two to a stored temperature in [1/4, 1] when below 1/4, predict afresh.
    fn sync(&mut self) {
        let c = self.clock;
        self.integrate_to(c);
        for h in &mut self.hot {
            for k in 0..3 {
                h.r[k] += h.v[k] * (c - h.t);
            }
            h.t = 0.0;
        }
        self.t_base += c / self.vs;
        let n = self.cfg.n as f64;
        let mut sum_v2 = self.sum_mv2();
        let mut lambda = 1.0;
        while sum_v2 * lambda * lambda < 0.75 * n && lambda < 2f64.powi(500) {
            lambda *= 2.0;
        }
        while sum_v2 * lambda * lambda > 12.0 * n && lambda > 2f64.powi(-500) {
            lambda *= 0.5;
        }
        if lambda != 1.0 {
            for h in &mut self.hot {
                h.v = h.v.map(|x| x * lambda);
            }
            self.vs /= lambda;
            sum_v2 = self.sum_mv2();
            if !self.melting {
                self.set_laws();
            }
        }
        for x in &mut self.last {
            *x = (*x - c) / lambda;
        }
        self.sum_v2 = sum_v2;
        self.clock = 0.0;
        self.et_mark = 0.0;
        self.syncs += 1;
        self.since_sync = 0;
        self.sort_by_cell();
        self.rebuild_events();
    }

    /// Σ m v² in stored units (Σ v² for one species).
    fn sum_mv2(&self) -> f64 {
        match &self.mix {
            None => self.hot.iter().map(|h| dot(h.v, h.v)).sum(),
            Some(m) => self
                .hot
                .iter()
                .zip(&m.species)
                .map(|(h, &s)| m.masses[s as usize] * dot(h.v, h.v))
                .sum(),
        }
    }

    /// The ε evaluators of the law (and of each pair's) for the current velocity unit.
    fn set_laws(&mut self) {
        self.rest = Restitution::new(&self.cfg.model, self.vs);
        if let (Some(m), Some(mix)) = (&mut self.mix, &self.cfg.mixture) {
            m.rests = mix
                .laws
                .iter()
                .map(|l| Restitution::new(l, self.vs))
                .collect();
        }
    }

    /// Elastic collisions for the melting of the lattice.
    fn set_elastic(&mut self) {
        self.rest = Restitution::Constant(1.0);
        if let Some(m) = &mut self.mix {
            m.rests
                .iter_mut()
                .for_each(|r| *r = Restitution::Constant(1.0));
        }
    }

    /// Internal time of τ_c(0)-time `t`.
    fn internal(&self, t: f64) -> f64 {
        (t / self.omega0 - self.t_base) * self.vs
    }

    /// Advance to time `t_target` (τ_c(0), >= the current time), processing at most
    /// `max_events` events; returns whether `t_target` was reached. On error (a collision
    /// outside the restitution law's range) the state is that before the failed event; on an
    /// inelastic collapse (see the module documentation) that after the last event, and
    /// every later call fails the same way.
    pub fn advance(&mut self, t_target: f64, max_events: u64) -> Result<bool> {
        crate::error::check_target_time(t_target, self.t_state)?;
        let mut done = 0u64;
        loop {
            if done >= max_events {
                let now = (self.t_base + self.clock / self.vs) * self.omega0;
                self.t_state = now.max(self.t_state).min(t_target);
                return Ok(false);
            }
            // a drive's kick due by t_target: the events up to it, then the kick (a free
            // run's next kick is at +inf: the free-cooling path)
            let kick_at = self.kicks.t;
            if kick_at <= t_target {
                if !self.process(self.internal(kick_at))? {
                    self.kick();
                    // a kick predicts every event afresh: the work of about N events
                    done += self.cfg.n as u64;
                    continue;
                }
            } else if !self.process(self.internal(t_target))? {
                break;
            }
            done += 1;
            self.maybe_sync()?;
        }
        self.t_state = t_target;
        Ok(true)
    }

    /// The run's parameters.
    pub fn config(&self) -> &Config {
        &self.cfg
    }
    /// Time of the state, τ_c(0).
    pub fn time(&self) -> f64 {
        self.t_state
    }
    /// Collisions since t = 0.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }
    /// Events processed since t = 0.
    pub fn events(&self) -> u64 {
        self.events
    }
    /// Synchronisations since t = 0.
    pub fn syncs(&self) -> u64 {
        self.syncs
    }
    /// Temperature u = T/T0.
    pub fn u(&self) -> f64 {
        self.vs * self.vs * self.sum_v2 / (3.0 * self.cfg.n as f64)
    }
    /// Box edge L, σ.
    pub fn box_length(&self) -> f64 {
        self.l
    }
    /// Cells per axis.
    pub fn cells_per_axis(&self) -> usize {
        self.nc
    }
    /// The stored velocity unit, (T0/m)^{1/2} (a power of two).
    pub fn velocity_scale(&self) -> f64 {
        self.vs
    }
    /// Heap bytes of the state, per particle.
    pub fn bytes_per_particle(&self) -> f64 {
        let b = self.hot.capacity() * std::mem::size_of::<Hot>()
            + self.warm.capacity() * std::mem::size_of::<Warm>()
            + self.image.capacity() * std::mem::size_of::<[i32; 3]>()
            + (self.cell_head.capacity() + self.id.capacity()) * 4
            + self.occupied.bytes()
            + self.last.capacity() * 8
            + self.mix.as_ref().map_or(0, |m| m.species.capacity())
            + self.r0.capacity() * 24
            + self.queue.bytes();
        b as f64 / self.cfg.n as f64
    }

    /// The observables now; the histogram has `bins` equal bins of c = v/v0 on [0, `c_max`).
    pub fn observe(&self, bins: usize, c_max: f64) -> Result<Observation> {
        let totals = Totals {
            t: self.t_state,
            n: self.cfg.n,
            vscale: self.vs,
            sum_v2: self.sum_v2,
            collisions: self.collisions,
            epsilon_sum: self.epsilon_sum,
            energy_lost: self.energy_lost,
        };
        let speeds = totals.speeds(bins, c_max)?;
        let n = self.cfg.n;
        let nf = n as f64;
        let now = self.internal(self.t_state).max(self.clock);
        let l = self.l;
        let mg = (l / DENSITY_GRID_EDGE).floor() as usize;
        let mut grid = vec![0u32; if mg >= 2 { mg * mg * mg } else { 0 }];
        let mut sums = Sums::new(&speeds);
        let mut sk = [[0.0f64; 2]; 3];
        let kk = 2.0 * PI / l;
        for i in 0..n {
            let x = self.position_at(i, now);
            let mut d2 = 0.0;
            for k in 0..3 {
                let d = x[k] + self.image[i][k] as f64 * l - self.r0[i][k];
                d2 += d * d;
                let (s, c) = (kk * x[k]).sin_cos();
                sk[k][0] += c;
                sk[k][1] += s;
            }
            match &self.mix {
                None => sums.add(self.hot[i].v, d2, &speeds),
                Some(m) => sums.add_mass(self.hot[i].v, m.mass(i), d2, &speeds),
            }
            if mg >= 2 {
                let g = x.map(|y| {
                    let w = y.rem_euclid(l);
                    ((w / l * mg as f64) as usize).min(mg - 1)
                });
                grid[(g[2] * mg + g[1]) * mg + g[0]] += 1;
            }
        }
        let integrals = self.integrals_to(now);
        let density_variance = if mg >= 2 {
            let mean = nf / grid.len() as f64;
            let var =
                grid.iter().map(|&c| (c as f64 - mean).powi(2)).sum::<f64>() / grid.len() as f64;
            var / mean
        } else {
            f64::NAN
        };
        let s_k_min = sk
            .iter()
            .map(|a| (a[0] * a[0] + a[1] * a[1]) / nf)
            .sum::<f64>()
            / 3.0;
        let engine = Extras {
            tc_elastic: self.tc_elastic,
            events: self.events,
            crossings: self.crossings,
            stale: self.stale,
            virial: self.virial,
            energy_time: integrals.0,
            sqrt_u_time: integrals.1 * self.omega0,
            density_variance,
            s_k_min,
        };
        Ok(totals.observation(sums, engine))
    }
}
