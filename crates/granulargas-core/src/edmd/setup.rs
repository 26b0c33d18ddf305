//! The set-up of an EDMD run: its parameters ([`Config`]: their checks and what they derive,
//! the box, the cells, ω0, the memory a gas needs), the allocation of a state, the initial
//! configuration (the spheres on a lattice with vacancies, melted by elastic collisions, then
//! given Maxwellian velocities) or a given one checked (finite, no overlaps, zero momentum),
//! and the start at t = 0.

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::calendar::Calendar;
use super::occupancy::Occupancy;
use super::{
    dot, Edmd, Hot, Warm, CONTACT_TOLERANCE, DEFAULT_CELL, DEFAULT_EQUILIBRATION,
    MAX_CELLS_PER_AXIS, NIL,
};
use crate::dsmc::Mixture;
use crate::error::{try_filled, Error, Result};
use crate::forcing::Drive;
use crate::restitution::Model;
use crate::rng::{self, purpose};
use crate::rules::Restitution;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::PI;

/// Parameters of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Number of particles, >= 2 (and enough for a box edge of 3 σ).
    pub n: usize,
    /// Packing fraction φ = N π σ³ / (6 L³), in (0, 0.5).
    pub packing_fraction: f64,
    /// The restitution law.
    pub model: Model,
    /// Seed of the initial state.
    pub seed: u64,
    /// TC time, τ_c(0): collisions within `tc` of a partner's previous one are elastic
    /// (0: off).
    pub tc: f64,
    /// Target cell edge, σ, >= 1.
    pub cell: f64,
    /// Elastic collisions per particle melting the initial lattice (ignored for a given
    /// initial state).
    pub equilibration: f64,
    /// The forcing ([`Drive::FREE`]: free cooling); see [`super::drive`].
    pub drive: Drive,
    /// The interval of the drive's kicks, τ_c(0); 0: chosen at each kick from the
    /// temperature ([`super::drive`]). Only with a drive.
    pub kick_interval: f64,
    /// The species and their pair laws (None: one species of diameter σ and mass m); see
    /// [`super::species`] for the units. Built with [`Edmd::with_species`].
    pub mixture: Option<Mixture>,
}

impl Config {
    /// A configuration with the defaults: no TC, default cells and equilibration.
    pub fn new(n: usize, packing_fraction: f64, model: Model, seed: u64) -> Config {
        Config {
            n,
            packing_fraction,
            model,
            seed,
            tc: 0.0,
            cell: DEFAULT_CELL,
            equilibration: DEFAULT_EQUILIBRATION,
            drive: Drive::FREE,
            kick_interval: 0.0,
            mixture: None,
        }
    }

    /// Σ x_i σ_i³ of the mixture in σ_max³ (1 for one species).
    fn third_moment(&self) -> f64 {
        self.mixture
            .as_ref()
            .map_or(1.0, |m| super::species::moment(m, 3))
    }

    /// Box edge L, σ (σ_max for a mixture): (N π Σ x_i σ_i³ / (6 φ))^{1/3}.
    pub fn box_length(&self) -> f64 {
        (self.n as f64 * PI * self.third_moment() / (6.0 * self.packing_fraction)).cbrt()
    }

    /// Number density n σ³ = 6 φ / π (n σ_max³ = 6 φ/(π Σ x_i σ_i³) for a mixture).
    pub fn density(&self) -> f64 {
        6.0 * self.packing_fraction / (PI * self.third_moment())
    }

    /// Carnahan–Starling contact value g2(σ) = (1 − φ/2)/(1 − φ)³ (for a mixture the BMCSL
    /// value of the pair of the largest species, [`super::species::contact_value`]).
    pub fn g2(&self) -> f64 {
        match &self.mixture {
            None => carnahan_starling(self.packing_fraction),
            Some(m) => {
                let big = super::species::largest(m);
                super::species::contact_value(m, self.packing_fraction, big, big)
            }
        }
    }

    /// ω0 = 1/τ_c(0) = 4 π^{1/2} g2 n σ², in (T0/m)^{1/2}/σ; for a mixture the Enskog
    /// frequency of [`super::species`] in (T0/m̄)^{1/2}/σ_max.
    pub fn omega0(&self) -> f64 {
        match &self.mixture {
            None => 4.0 * PI.sqrt() * self.g2() * self.density(),
            Some(m) => {
                4.0 * PI.sqrt()
                    * super::species::frequency_sum(m, self.packing_fraction)
                    * self.density()
            }
        }
    }

    /// Check every parameter: the errors name the parameter and its allowed range.
    pub(super) fn validate(&self) -> Result<()> {
        crate::error::check_particle_count(self.n, i32::MAX as usize, "integer in [2, 2^31 − 1]")?;
        let p = self.packing_fraction;
        if !(p.is_finite() && p > 0.0 && p < 0.5) {
            return Err(Error::InvalidParameter {
                name: "packing_fraction",
                value: p,
                allowed: "(0, 0.5)",
            });
        }
        if self.box_length() < 3.0 {
            return Err(Error::InvalidParameter {
                name: "n_particles",
                value: self.n as f64,
                allowed: "at least 162 φ/(π v) particles, v = Σ x_i σ_i³/σ_max³ (1 for one \
                          species): a box edge of 3 σ_max or more",
            });
        }
        crate::error::check_nonnegative("tc", self.tc)?;
        if !(self.cell.is_finite() && (1.0..=1e6).contains(&self.cell)) {
            return Err(Error::InvalidParameter {
                name: "cell",
                value: self.cell,
                allowed: "[1, 1e6] (σ)",
            });
        }
        if !(self.equilibration.is_finite() && (0.0..=1e6).contains(&self.equilibration)) {
            return Err(Error::InvalidParameter {
                name: "equilibration",
                value: self.equilibration,
                allowed: "[0, 1e6] collisions per particle",
            });
        }
        self.drive.validate()?;
        super::drive::check_kick_interval(self.kick_interval, &self.drive)?;
        if let Some(m) = &self.mixture {
            super::species::validate(m, self)?;
        }
        self.model.validate()
    }

    /// Heap bytes per particle while the gas is built (an estimate of the most a run holds at
    /// once, for a check against the machine's memory before a large gas is built): the
    /// per-particle arrays and the calendar's, the cells and their occupancy bits, and the
    /// lattice sites and positions of the set-up.
    pub fn peak_bytes_per_particle(&self) -> f64 {
        use std::mem::size_of;
        let per_particle = size_of::<Hot>()
            + size_of::<Warm>()
            + size_of::<[i32; 3]>() // images
            + size_of::<[f64; 3]>() // r0
            + 4 // id
            + if self.tc > 0.0 { 8 } else { 0 } // last collision times
            + 8 + 3 * 4 // calendar: time, loc, next, prev
            + size_of::<[f64; 3]>() + 2 * 4; // set-up: positions, lattice sites (<= 2 N)
        let nc = self.cells_per_axis() as f64;
        per_particle as f64 + nc * nc * nc * (4.0 + 0.125) / self.n.max(1) as f64
    }

    /// Cells per axis: the most with an edge >= max(σ, `cell`), at least 3, at most 1023.
    pub(super) fn cells_per_axis(&self) -> usize {
        let l = self.box_length();
        let mut nc = ((l / self.cell).floor() as usize).clamp(3, MAX_CELLS_PER_AXIS);
        while nc > 3 && l / (nc as f64) < 1.0 {
            nc -= 1;
        }
        nc
    }
}

/// Carnahan–Starling contact value (1 − φ/2)/(1 − φ)³. Never inlined: the one code of the
/// monodisperse g2 and of a one-species mixture's (a `powi` folded at compile time may round
/// otherwise than the run-time one).
#[inline(never)]
pub(super) fn carnahan_starling(p: f64) -> f64 {
    (1.0 - 0.5 * p) / (1.0 - p).powi(3)
}

/// The smallest centre distance of any pair of `pos` (σ) in a periodic box of edge `l`, on a
/// grid of `nc`³ cells of its own (so that it checks the engine's cell bookkeeping rather
/// than relying on it), in units of the pair's contact distance (`contact2(i, j)` its
/// square); +inf when no two particles are in neighbouring cells.
pub(super) fn min_distance_of(
    pos: &[[f64; 3]],
    l: f64,
    nc: usize,
    contact2: impl Fn(usize, usize) -> f64,
) -> f64 {
    let cell = |x: [f64; 3]| -> [usize; 3] {
        x.map(|y| ((y.rem_euclid(l) / l * nc as f64) as usize).min(nc - 1))
    };
    let index = |c: [usize; 3]| (c[2] * nc + c[1]) * nc + c[0];
    let mut head = vec![NIL; nc * nc * nc];
    let mut next = vec![NIL; pos.len()];
    for (i, &x) in pos.iter().enumerate() {
        let c = index(cell(x));
        next[i] = head[c];
        head[c] = i as u32;
    }
    let mut best = f64::INFINITY;
    for (i, &x) in pos.iter().enumerate() {
        let c = cell(x);
        for dz in [nc - 1, 0, 1] {
            for dy in [nc - 1, 0, 1] {
                for dx in [nc - 1, 0, 1] {
                    let cc = [(c[0] + dx) % nc, (c[1] + dy) % nc, (c[2] + dz) % nc];
                    let mut j = head[index(cc)];
                    while j != NIL {
                        let ju = j as usize;
                        if ju > i {
                            let mut d2 = 0.0;
                            for k in 0..3 {
                                let mut d = pos[ju][k] - x[k];
                                d -= l * (d / l).round();
                                d2 += d * d;
                            }
                            best = best.min(d2 / contact2(i, ju));
                        }
                        j = next[ju];
                    }
                }
            }
        }
    }
    best.sqrt()
}

impl Edmd {
    /// The state of `cfg` with every array allocated and nothing placed or scheduled (the
    /// start of [`Edmd::new`], [`Edmd::from_state`] and [`Edmd::load`]).
    pub(super) fn empty(cfg: Config) -> Result<Edmd> {
        cfg.validate()?;
        let n = cfg.n;
        let l = cfg.box_length();
        let nc = cfg.cells_per_axis();
        let omega0 = cfg.omega0();
        let rest = Restitution::new(&cfg.model, 1.0);
        let tc_on = cfg.tc > 0.0;
        Ok(Edmd {
            cfg,
            omega0,
            l,
            nc,
            cs: l / nc as f64,
            hot: try_filled("the EDMD particles", n, Hot::default())?,
            warm: try_filled("the EDMD particles' event data", n, Warm::default())?,
            image: try_filled("the EDMD periodic images", n, [0; 3])?,
            cell_head: vec![NIL; nc * nc * nc],
            occupied: Occupancy::new(nc),
            id: (0..n as u32).collect(),
            since_sync: 0,
            r0: try_filled("the EDMD initial positions", n, [0.0; 3])?,
            last: if tc_on {
                vec![f64::NEG_INFINITY; n]
            } else {
                Vec::new()
            },
            queue: Calendar::new(n, 64, 1.0, 0.0),
            clock: 0.0,
            vs: 1.0,
            t_base: 0.0,
            t_state: 0.0,
            sum_v2: 0.0,
            et_mark: 0.0,
            collisions: 0,
            tc_elastic: 0,
            events: 0,
            crossings: 0,
            stale: 0,
            syncs: 0,
            epsilon_sum: 0.0,
            energy_lost: 0.0,
            virial: 0.0,
            energy_time: 0.0,
            sqrt_u_time: 0.0,
            melting: false,
            rest,
            kicks: super::drive::Kicks::NONE,
            mix: None,
        })
    }

    /// A gas in equilibrium at packing fraction φ: the spheres are put on the lattice (simple
    /// cubic, bcc or fcc, whichever leaves the widest gaps) with vacancies at random sites,
    /// melted by `cfg.equilibration` elastic collisions per particle, and then given fresh
    /// Maxwellian velocities with zero momentum and T = T0; t = 0 from there.
    pub fn new(cfg: Config) -> Result<Edmd> {
        if cfg.mixture.is_some() {
            return Err(Error::InvalidParameter {
                name: "mixture",
                value: 0.0,
                allowed: "none (a mixture is built with Edmd::with_species)",
            });
        }
        Edmd::build(cfg, None)
    }

    /// [`Edmd::new`], with the species' part `mix` of a mixture.
    pub(super) fn build(cfg: Config, mix: Option<super::species::Mix>) -> Result<Edmd> {
        let target = (cfg.equilibration * cfg.n as f64 / 2.0).ceil() as u64;
        let mut e = Edmd::empty(cfg)?;
        e.mix = mix;
        let pos = e.lattice()?;
        for (h, p) in e.hot.iter_mut().zip(&pos) {
            h.r = *p;
        }
        e.maxwellian(purpose::MELT);
        e.assign_cells();
        e.melting = true;
        e.set_elastic();
        e.rebuild_events();
        while e.collisions < target {
            if !e.process(f64::INFINITY)? {
                break;
            }
            e.maybe_sync()?;
        }
        e.melting = false;
        e.start_from_here(purpose::INIT);
        Ok(e)
    }

    /// A gas with the given positions (σ; wrapped into the box) and velocities
    /// ((T0/m)^{1/2}), non-overlapping to [`CONTACT_TOLERANCE`]. With `normalise` the mean
    /// velocity is removed and T set to T0; otherwise it must be zero.
    pub fn from_state(
        cfg: Config,
        positions: &[[f64; 3]],
        velocities: &[[f64; 3]],
        normalise: bool,
    ) -> Result<Edmd> {
        let n = cfg.n;
        if cfg.mixture.is_some() {
            return Err(Error::InvalidParameter {
                name: "positions",
                value: n as f64,
                allowed: "none with a mixture (it starts from the engine's own lattice)",
            });
        }
        let mut e = Edmd::empty(cfg)?;
        if positions.len() != n || velocities.len() != n {
            return Err(Error::InvalidParameter {
                name: "positions",
                value: positions.len().min(velocities.len()) as f64,
                allowed: "one row (x, y, z) and one (vx, vy, vz) per particle",
            });
        }
        crate::error::check_finite("positions", positions)?;
        crate::error::check_finite("velocities", velocities)?;
        let l = e.l;
        for (h, (p, v)) in e.hot.iter_mut().zip(positions.iter().zip(velocities)) {
            h.r = p.map(|x| {
                let w = x.rem_euclid(l);
                if w >= l {
                    0.0
                } else {
                    w
                }
            });
            h.v = *v;
        }
        e.assign_cells();
        let d = e.min_distance();
        if d < 1.0 - CONTACT_TOLERANCE {
            return Err(Error::InvalidParameter {
                name: "positions",
                value: d,
                allowed: "non-overlapping spheres: every centre distance >= σ (1 − 1e-9)",
            });
        }
        let nf = n as f64;
        let sum_v2: f64 = e.hot.iter().map(|h| dot(h.v, h.v)).sum();
        if !(sum_v2.is_finite() && sum_v2 / nf >= 1e-200 && sum_v2 / nf <= 1e200) {
            return Err(Error::InvalidParameter {
                name: "velocities",
                value: sum_v2 / nf,
                allowed: "a mean v² (3T/m) in [1e-200, 1e200]",
            });
        }
        if normalise {
            e.normalise_velocities()?;
        } else {
            crate::error::check_zero_mean(e.momentum_sum(), sum_v2, n)?;
        }
        e.start_from_here(u64::MAX);
        Ok(e)
    }

    /// Sites of the widest-gap lattice with at least N sites, N of them chosen at random
    /// (sorted, for memory locality).
    fn lattice(&self) -> Result<Vec<[f64; 3]>> {
        let n = self.cfg.n;
        let l = self.l;
        let bases: [&[[f64; 3]]; 3] = [
            &[[0.0, 0.0, 0.0]],
            &[[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            &[
                [0.0, 0.0, 0.0],
                [0.0, 0.5, 0.5],
                [0.5, 0.0, 0.5],
                [0.5, 0.5, 0.0],
            ],
        ];
        let nn_factor = [1.0, 3f64.sqrt() / 2.0, 0.5f64.sqrt()];
        let mut best: Option<(f64, usize, usize)> = None;
        for (k, basis) in bases.iter().enumerate() {
            let b = basis.len();
            let mut m = 1usize;
            while b * m * m * m < n {
                m += 1;
            }
            let gap = l / m as f64 * nn_factor[k];
            if best.map_or(true, |(g, _, _)| gap > g) {
                best = Some((gap, k, m));
            }
        }
        let (gap, k, m) = best.expect("three lattices were tried");
        if gap < 1.0 + 1e-6 {
            if let Some(mix) = &self.cfg.mixture {
                return Err(Error::OutOfRange {
                    name: "packing_fraction",
                    value: self.cfg.packing_fraction,
                    allowed: format!(
                        "below {} for this mixture and n_particles (its spheres of the \
                         largest diameter must fit a lattice in the box; the limit of many \
                         particles is {})",
                        crate::error::number(self.cfg.packing_fraction * gap.powi(3)),
                        crate::error::number(super::species::lattice_limit(mix))
                    ),
                });
            }
            return Err(Error::InvalidParameter {
                name: "packing_fraction",
                value: self.cfg.packing_fraction,
                allowed: "low enough that n_particles spheres fit on a lattice in the box \
                          (use more particles or a lower φ, or give an initial state)",
            });
        }
        let basis = bases[k];
        let sites = basis.len() * m * m * m;
        // choose N of the sites: a partial Fisher–Yates shuffle of the site indices
        let mut idx: Vec<u32> = (0..sites as u32).collect();
        let mut r = rng::stream(self.cfg.seed, purpose::LATTICE, 0, 0);
        for i in 0..n {
            let j = i + rng::below(&mut r, (sites - i) as u32) as usize;
            idx.swap(i, j);
        }
        idx.truncate(n);
        idx.sort_unstable();
        let a = l / m as f64;
        Ok(idx
            .iter()
            .map(|&s| {
                let s = s as usize;
                let (c, b) = (s / basis.len(), s % basis.len());
                let cell = [c % m, (c / m) % m, c / (m * m)];
                // a quarter spacing off the origin: no site on the box faces
                [0, 1, 2].map(|d| (cell[d] as f64 + basis[b][d] + 0.25) * a)
            })
            .collect())
    }

    /// Maxwellian velocities at T0 with zero momentum, from stream `purpose` of the seed
    /// (per chunk of 16 particles, as in DSMC).
    fn maxwellian(&mut self, purpose: u64) {
        for (c, chunk) in self.hot.chunks_mut(16).enumerate() {
            let mut r = rng::stream(self.cfg.seed, purpose, 0, c as u64);
            for h in chunk {
                for k in 0..3 {
                    h.v[k] = StandardNormal.sample(&mut r);
                }
            }
        }
        // a mixture's: the draws divided by m_i^{1/2} (each species at T0)
        if let Some(m) = &self.mix {
            let inv_root: Vec<f64> = m.masses.iter().map(|x| 1.0 / x.sqrt()).collect();
            for (h, &s) in self.hot.iter_mut().zip(&m.species) {
                let f = inv_root[s as usize];
                h.v = h.v.map(|x| x * f);
            }
        }
        self.normalise_velocities()
            .expect("Gaussian velocities have a positive temperature");
    }

    /// Σ m v (stored units; Σ v for one species).
    fn momentum_sum(&self) -> [f64; 3] {
        let mut p = [0.0; 3];
        match &self.mix {
            None => {
                for h in &self.hot {
                    for k in 0..3 {
                        p[k] += h.v[k];
                    }
                }
            }
            Some(m) => {
                for (i, h) in self.hot.iter().enumerate() {
                    let w = m.mass(i);
                    for k in 0..3 {
                        p[k] += w * h.v[k];
                    }
                }
            }
        }
        p
    }

    /// The centre-of-mass velocity removed, Σ m v² set to 3N (T = T0).
    fn normalise_velocities(&mut self) -> Result<()> {
        let nf = self.cfg.n as f64;
        let total_mass = match &self.mix {
            None => nf,
            Some(m) => (0..self.cfg.n).map(|i| m.mass(i)).sum(),
        };
        let p = self.momentum_sum().map(|x| x / total_mass);
        for h in &mut self.hot {
            for k in 0..3 {
                h.v[k] -= p[k];
            }
        }
        let s2 = self.sum_mv2();
        if !(s2.is_finite() && s2 / nf >= 1e-200) {
            return Err(Error::InvalidParameter {
                name: "velocities",
                value: s2 / nf,
                allowed: "not all equal (a positive temperature about the mean)",
            });
        }
        let f = (3.0 * nf / s2).sqrt();
        for h in &mut self.hot {
            h.v = h.v.map(|x| x * f);
        }
        Ok(())
    }

    /// Make the current configuration the state at t = 0: particles advanced to the clock,
    /// new velocities from stream `purpose` (u64::MAX: keep them), counters cleared.
    fn start_from_here(&mut self, purpose: u64) {
        let c = self.clock;
        for h in &mut self.hot {
            for k in 0..3 {
                h.r[k] += h.v[k] * (c - h.t);
            }
            h.t = 0.0;
        }
        // velocities in the stored unit 1: undo a rescaling of the melt
        if purpose != u64::MAX {
            self.maxwellian(purpose);
        }
        for i in 0..self.cfg.n {
            self.r0[i] = self.hot[i].r;
            self.image[i] = [0; 3];
        }
        self.vs = 1.0;
        self.clock = 0.0;
        self.t_base = 0.0;
        self.t_state = 0.0;
        self.et_mark = 0.0;
        self.sum_v2 = self.sum_mv2();
        self.collisions = 0;
        self.tc_elastic = 0;
        self.events = 0;
        self.crossings = 0;
        self.stale = 0;
        self.syncs = 0;
        self.epsilon_sum = 0.0;
        self.energy_lost = 0.0;
        self.virial = 0.0;
        self.energy_time = 0.0;
        self.sqrt_u_time = 0.0;
        for x in &mut self.last {
            *x = f64::NEG_INFINITY;
        }
        if let Some(m) = &mut self.mix {
            m.pair_collisions.iter_mut().for_each(|c| *c = 0);
        }
        self.set_laws();
        self.since_sync = 0;
        self.sort_by_cell();
        self.rebuild_events();
        self.start_kicks();
    }

    /// The smallest centre distance of any pair at the state's time, σ (>= 1 up to rounding
    /// in a valid state; +inf when no two particles are in neighbouring cells); for a mixture
    /// the smallest ratio of a pair's centre distance to its contact distance σ_ij.
    pub fn min_distance(&self) -> f64 {
        let now = self.internal(self.t_state).max(self.clock);
        let pos: Vec<[f64; 3]> = (0..self.cfg.n).map(|i| self.position_at(i, now)).collect();
        match &self.mix {
            None => min_distance_of(&pos, self.l, self.nc, |_, _| 1.0),
            Some(m) => min_distance_of(&pos, self.l, self.nc, |i, j| {
                m.contact2[m.species[i] as usize * m.ns + m.species[j] as usize]
            }),
        }
    }
}
