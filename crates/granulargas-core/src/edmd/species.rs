//! EDMD of a granular mixture: spheres of several species, each with its diameter and mass,
//! and one restitution [`Model`] per unordered pair of species ([`Mixture`], shared with
//! DSMC).
//!
//! # Units
//! Lengths in the largest diameter σ_max (the mixture's diameters are divided by it), so that
//! the cells, sized by σ_max, keep the monodisperse scheme; masses in the mean mass
//! m̄ = Σ x_i m_i; velocities in (T0/m̄)^{1/2}, T0 the initial temperature of the mixture,
//! T = Σ_i x_i T_i with T_i = m_i⟨v_i²⟩/3. The packing fraction is φ = (π/6) n Σ x_i σ_i³.
//! Time in τ_c(0) = 1/ν0 with the Enskog frequency of the mixture at T0,
//!
//!   ν0 = n Σ_ij x_i x_j χ_ij σ_ij² (8π T0/μ_ij)^{1/2},  σ_ij = (σ_i + σ_j)/2,
//!   μ_ij = m_i m_j/(m_i + m_j),
//!
//! χ_ij the BMCSL contact value ([`bmcsl`]), which for equal diameters is exactly the
//! Carnahan–Starling (1 − φ/2)/(1 − φ)³ (and is computed as that, so that a mixture of one
//! species has the monodisperse ω0 bit for bit). The fractions x_i are the mixture's; the
//! particles' species are given apart (n_i = round(x_i N) by the Python layer).
//!
//! # Dynamics
//! A pair (p, q) of species (i, j) touches at σ_ij; it collides with ε_ij at its normal
//! impact speed g_n (the pair's law rescaled with the stored velocity unit as the single law
//! is):
//!
//!   v_p' = v_p − μ_ji (1 + ε_ij) g_n n̂,  v_q' = v_q + μ_ij (1 + ε_ij) g_n n̂,
//!   μ_ji = m_j/(m_i + m_j),
//!
//! which conserves the momentum to rounding and loses (1 − ε²) (μ_ij/2) g_n² of kinetic
//! energy, summed collision by collision. The engine stores Σ m v² where the monodisperse one
//! stores Σ v², so that u = T/T0 and the rescaling by powers of two are unchanged. For one
//! species (m = 1, σ = 1) every operation is the monodisperse one: such a mixture is the
//! monodisperse run bit for bit.
//!
//! # Limits
//! The cells are sized by σ_max, so the small spheres crowd them: the diameter ratio is at
//! most [`MAX_DIAMETER_RATIO`]. The initial lattice holds spheres of σ_max, so φ must stay
//! below the close packing of σ_max spheres, [`lattice_limit`]. A drive, and a given initial
//! state, are refused for a mixture.
//!
//! # State
//! The species of each storage slot (u8) moves with the particle through the reordering by
//! cell; the collisions of each pair are counted. A checkpoint holds, after the particles,
//! [`MIXTURE_TAG`], the mixture (as given) and these arrays (see `docs/checkpoints.md`).

// Three-vector arithmetic reads best with an index over the components.
#![allow(clippy::needless_range_loop)]

use super::Edmd;
use crate::checkpoint::Writer;
use crate::dsmc::{check_species, observe_species, Mixture, SpeciesObservation, MAX_SPECIES};
use crate::error::{Error, Result};
use crate::observables::Sums;
use crate::rules::Restitution;
use std::f64::consts::PI;

/// The largest diameter ratio σ_max/σ_min a mixture may have: 4. The cells are sized by
/// σ_max, so a cell holds up to (σ_max/σ_min)³ times as many small spheres as a
/// monodisperse gas of the same φ would have in it; at ratio 4 and the highest φ (1/2) that
/// is 6 φ r³/π ≈ 61 small spheres per cell, some 1650 in the 27 cells a search visits, where a
/// monodisperse gas at φ = 0.1 has about 5. Beyond that the searches cost more than cells of
/// the small spheres with a larger neighbourhood would.
pub const MAX_DIAMETER_RATIO: f64 = 4.0;

/// The tag of a checkpoint's mixture section: DSMC's (a quiet NaN's bits, "MIXTUR": no
/// drive's friction is a NaN); the section itself is written and read by DSMC's functions.
pub use crate::dsmc::state::MIXTURE_TAG;

/// Σ x_i (σ_i/σ_max)^k.
pub fn moment(m: &Mixture, k: i32) -> f64 {
    let big = m.diameters.iter().cloned().fold(0.0, f64::max);
    m.fractions
        .iter()
        .zip(&m.diameters)
        .map(|(x, d)| x * (d / big).powi(k))
        .sum()
}

/// The index of the largest species (the first of equal ones).
pub fn largest(m: &Mixture) -> usize {
    let mut best = 0;
    for (i, &d) in m.diameters.iter().enumerate() {
        if d > m.diameters[best] {
            best = i;
        }
    }
    best
}

/// The diameters in σ_max.
pub fn reduced_diameters(m: &Mixture) -> Vec<f64> {
    let big = m.diameters.iter().cloned().fold(0.0, f64::max);
    m.diameters.iter().map(|d| d / big).collect()
}

/// The BMCSL (Boublík, Mansoori–Carnahan–Starling–Leland) contact value χ_ij of a hard-sphere
/// mixture at packing fraction φ: with ξ_k = (π/6) n Σ x_l σ_l^k (ξ3 = φ) and
/// d = σ_i σ_j/(σ_i + σ_j),
/// χ_ij = 1/(1 − ξ3) + 3 ξ2 d/(1 − ξ3)² + 2 ξ2² d²/(1 − ξ3)³.
pub fn bmcsl(m: &Mixture, phi: f64, i: usize, j: usize) -> f64 {
    let s = reduced_diameters(m);
    let xi2 = phi * moment(m, 2) / moment(m, 3);
    let d = s[i] * s[j] / (s[i] + s[j]);
    let w = 1.0 - phi;
    1.0 / w + 3.0 * xi2 * d / (w * w) + 2.0 * xi2 * xi2 * d * d / (w * w * w)
}

/// The contact value χ_ij the engine uses: [`bmcsl`], computed as the Carnahan–Starling
/// (1 − φ/2)/(1 − φ)³ it equals when all diameters are equal.
pub fn contact_value(m: &Mixture, phi: f64, i: usize, j: usize) -> f64 {
    if m.diameters.iter().all(|&d| d == m.diameters[0]) {
        super::setup::carnahan_starling(phi)
    } else {
        bmcsl(m, phi, i, j)
    }
}

/// Σ_ij x_i x_j χ_ij σ_ij² (2 μ_ij)^{-1/2} (σ in σ_max, masses in m̄): ν0 = 4 π^{1/2} n σ_max²
/// times this (the monodisperse g2 for one species, exactly).
pub fn frequency_sum(m: &Mixture, phi: f64) -> f64 {
    let s = reduced_diameters(m);
    let ns = m.n_species();
    let mut sum = 0.0;
    for i in 0..ns {
        for j in 0..ns {
            let (mi, mj) = (m.masses[i], m.masses[j]);
            let mred = mi * mj / (mi + mj);
            let sij = 0.5 * (s[i] + s[j]);
            sum += m.fractions[i]
                * m.fractions[j]
                * contact_value(m, phi, i, j)
                * (sij * sij)
                * (1.0 / (2.0 * mred)).sqrt();
        }
    }
    sum
}

/// The highest packing fraction at which N spheres of σ_max fit a lattice: the close packing
/// (π √2/6) of spheres of σ_max, in the mixture's φ, (π √2/6) Σ x_i σ_i³/σ_max³ (the engine's
/// lattices with N sites reach somewhat less at small N).
pub fn lattice_limit(m: &Mixture) -> f64 {
    PI * 2f64.sqrt() / 6.0 * moment(m, 3)
}

/// The mixture's checks for an EDMD run of `cfg`.
pub(super) fn validate(m: &Mixture, cfg: &super::Config) -> Result<()> {
    m.validate()?;
    if m.n_species() > MAX_SPECIES {
        return Err(Error::InvalidParameter {
            name: "mixture",
            value: m.n_species() as f64,
            allowed: "1 to 32 species",
        });
    }
    let big = m.diameters.iter().cloned().fold(0.0, f64::max);
    let small = m.diameters.iter().cloned().fold(f64::INFINITY, f64::min);
    if big / small > MAX_DIAMETER_RATIO {
        return Err(Error::InvalidParameter {
            name: "diameters",
            value: big / small,
            allowed: "a ratio σ_max/σ_min of at most 4 (the cells are sized by the largest \
                      diameter: smaller spheres crowd them)",
        });
    }
    if !cfg.drive.is_free() {
        return Err(Error::InvalidParameter {
            name: "drive",
            value: cfg.drive.noise,
            allowed: "none with a mixture (free cooling only)",
        });
    }
    let limit = lattice_limit(m);
    if cfg.packing_fraction >= limit {
        return Err(Error::OutOfRange {
            name: "packing_fraction",
            value: cfg.packing_fraction,
            allowed: format!(
                "below {} for this mixture (the initial lattice holds spheres of the largest \
                 diameter: (π √2/6) Σ x_i σ_i³/σ_max³)",
                crate::error::number(limit)
            ),
        });
    }
    Ok(())
}

/// What a collision needs of an ordered pair of species (i, j).
#[derive(Clone, Copy, Debug)]
pub(super) struct PairConst {
    /// μ_ji = m_j/(m_i + m_j): the share of the exchange of the first particle.
    pub(super) wi: f64,
    /// μ_ij = m_i/(m_i + m_j).
    pub(super) wj: f64,
    /// The reduced mass m_i m_j/(m_i + m_j).
    pub(super) mred: f64,
    /// Half the reduced mass.
    pub(super) half_mred: f64,
    /// σ_ij, σ_max.
    pub(super) sigma: f64,
    /// The unordered pair's index.
    pub(super) pair: usize,
}

/// The species' part of an EDMD state.
#[derive(Clone, Debug)]
pub(super) struct Mix {
    /// Number of species S.
    pub(super) ns: usize,
    /// The species of each storage slot.
    pub(super) species: Vec<u8>,
    /// m_i/m̄.
    pub(super) masses: Vec<f64>,
    /// σ_ij² of each ordered pair, index i S + j.
    pub(super) contact2: Vec<f64>,
    /// The constants of each ordered pair, index i S + j.
    pub(super) pairs: Vec<PairConst>,
    /// Collisions of each unordered pair since t = 0.
    pub(super) pair_collisions: Vec<u64>,
    /// The pairs' ε evaluators of the current velocity unit (derived; not part of the state).
    pub(super) rests: Vec<Restitution>,
}

impl Mix {
    pub(super) fn new(m: &Mixture, species: Vec<u8>, vs: f64) -> Mix {
        let ns = m.n_species();
        let s = reduced_diameters(m);
        let mut pairs = Vec::with_capacity(ns * ns);
        let mut contact2 = Vec::with_capacity(ns * ns);
        for i in 0..ns {
            for j in 0..ns {
                let (mi, mj) = (m.masses[i], m.masses[j]);
                let tot = mi + mj;
                let sigma = 0.5 * (s[i] + s[j]);
                contact2.push(sigma * sigma);
                let mred = mi * mj / tot;
                pairs.push(PairConst {
                    wi: mj / tot,
                    wj: mi / tot,
                    mred,
                    half_mred: 0.5 * mred,
                    sigma,
                    pair: m.pair_index(i, j),
                });
            }
        }
        Mix {
            ns,
            species,
            masses: m.masses.clone(),
            contact2,
            pairs,
            pair_collisions: vec![0; m.n_pairs()],
            rests: m.laws.iter().map(|l| Restitution::new(l, vs)).collect(),
        }
    }

    /// The mass of storage slot `i`.
    #[inline]
    pub(super) fn mass(&self, i: usize) -> f64 {
        self.masses[self.species[i] as usize]
    }
}

impl Edmd {
    /// A mixture in equilibrium at packing fraction φ (`cfg.mixture` must be given): particle
    /// p of species `species[p]` (each species present), the spheres put on the lattice of
    /// [`Edmd::new`] (its sites taken in particle order), melted by elastic collisions, then
    /// given Maxwellian velocities of each species at T0 (the monodisperse draws divided by
    /// m_i^{1/2}), the centre-of-mass velocity removed and T set to T0. A mixture of one
    /// species is [`Edmd::new`], bit for bit.
    pub fn with_species(cfg: super::Config, species: Vec<u8>) -> Result<Edmd> {
        cfg.validate()?;
        let Some(mix) = cfg.mixture.clone() else {
            return Err(Error::InvalidParameter {
                name: "mixture",
                value: 0.0,
                allowed: "given (Edmd::new runs one species)",
            });
        };
        check_species(&mix, &species, cfg.n)?;
        Edmd::build(cfg, Some(Mix::new(&mix, species, 1.0)))
    }

    /// The species of each particle, in particle order (None for a monodisperse gas).
    pub fn species(&self) -> Option<Vec<u8>> {
        self.mix.as_ref().map(|m| self.by_id(|s| m.species[s]))
    }

    /// The per-species observables (None for a monodisperse gas); the histograms have `bins`
    /// equal bins of c = v/v0_i on [0, `c_max`), v0_i = (2 T_i/m_i)^{1/2}.
    pub fn observe_species(&self, bins: usize, c_max: f64) -> Result<Option<SpeciesObservation>> {
        let Some(ms) = &self.mix else {
            return Ok(None);
        };
        let v = |k: usize| self.hot[k].v;
        let at = (self.t_state, self.vs);
        let (sp, pairs) = (&ms.species, &ms.pair_collisions);
        observe_species(at, &ms.masses, sp, v, pairs, bins, c_max, |speeds| {
            let mut sums: Vec<Sums> = speeds.iter().map(Sums::new).collect();
            for (h, &s) in self.hot.iter().zip(sp) {
                let s = s as usize;
                sums[s].add(h.v, 0.0, &speeds[s]);
            }
            sums
        })
        .map(Some)
    }

    /// The mixture section of a checkpoint (after the particles): the DSMC engine's
    /// ([`crate::dsmc::state::write_mixture`]).
    pub(super) fn write_mixture(&self, w: &mut Writer) {
        if let (Some(ms), Some(mix)) = (&self.mix, &self.cfg.mixture) {
            crate::dsmc::state::write_mixture(w, mix, &ms.species, &ms.pair_collisions);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::restitution::Model;

    fn mixture(diameters: Vec<f64>, masses: Vec<f64>, fractions: Vec<f64>) -> Mixture {
        let s = diameters.len();
        Mixture {
            masses,
            diameters,
            fractions,
            laws: vec![Model::Constant { epsilon: 0.9 }; s * (s + 1) / 2],
        }
    }

    /// For one species BMCSL is Carnahan–Starling, and the engine's contact value is that
    /// formula exactly; for equal diameters every pair's is.
    #[test]
    fn bmcsl_of_one_species_is_carnahan_starling() {
        let one = mixture(vec![0.7], vec![1.0], vec![1.0]);
        let two = mixture(vec![2.0, 2.0], vec![1.5, 0.5], vec![0.5, 0.5]);
        for phi in [1e-3, 0.05, 0.2, 0.4, 0.49] {
            let cs = super::super::setup::carnahan_starling(phi);
            let b = bmcsl(&one, phi, 0, 0);
            assert!(
                (b - cs).abs() <= 4.0 * f64::EPSILON * cs,
                "φ {phi}: {b} vs {cs}"
            );
            assert_eq!(contact_value(&one, phi, 0, 0), cs);
            assert!((bmcsl(&two, phi, 0, 1) - cs).abs() <= 4.0 * f64::EPSILON * cs);
            assert_eq!(frequency_sum(&one, phi), cs);
        }
    }

    /// BMCSL grows with the pair's size at fixed φ (the large pair is the most crowded).
    #[test]
    fn bmcsl_orders_the_pairs_by_size() {
        let m = mixture(vec![2.0, 1.0], vec![1.6, 0.4], vec![0.5, 0.5]);
        let (a, b, c) = (
            bmcsl(&m, 0.2, 0, 0),
            bmcsl(&m, 0.2, 0, 1),
            bmcsl(&m, 0.2, 1, 1),
        );
        assert!(a > b && b > c && c > 1.0, "{a} {b} {c}");
    }
}
