//! EDMD of a mixture: one species is the monodisperse engine bit for bit, momentum and energy
//! balance with unequal masses and diameters, no overlaps at σ1/σ2 = 2, checkpoints resumed
//! bit for bit, and the refusals.

use granulargas_core::dsmc::Mixture;
use granulargas_core::edmd::species::{bmcsl, lattice_limit, MAX_DIAMETER_RATIO};
use granulargas_core::edmd::{Config, Edmd};
use granulargas_core::forcing::Drive;
use granulargas_core::restitution::{End, Method, Model};
use granulargas_core::Error;

fn constant(e: f64) -> Model {
    Model::constant(e).unwrap()
}

fn visco(delta: f64) -> Model {
    Model::viscoelastic(delta, Method::Exact, End::Force).unwrap()
}

/// A binary of masses m1/m2 = `ratio` (in the mean mass, x1 = x2 = 1/2), diameters d1, d2.
fn binary(ratio: f64, d: [f64; 2], laws: [Model; 3]) -> Mixture {
    let m2 = 2.0 / (1.0 + ratio);
    Mixture {
        masses: vec![ratio * m2, m2],
        diameters: d.to_vec(),
        fractions: vec![0.5, 0.5],
        laws: laws.to_vec(),
    }
}

fn half_half(n: usize) -> Vec<u8> {
    (0..n).map(|p| (p % 2) as u8).collect()
}

fn config(n: usize, phi: f64, mix: Mixture, seed: u64) -> Config {
    let mut cfg = Config::new(n, phi, mix.laws[0].clone(), seed);
    cfg.mixture = Some(mix);
    cfg
}

fn mixed(n: usize, phi: f64, mix: Mixture, seed: u64) -> Edmd {
    Edmd::with_species(config(n, phi, mix, seed), half_half(n)).unwrap()
}

fn visco_binary() -> Mixture {
    binary(8.0, [2.0, 1.0], [visco(0.1), visco(0.15), visco(0.2)])
}

/// A mixture of one species (any mass and diameter: they become the units) is the
/// monodisperse run, bit for bit, through the melt, the collisions and the rescalings.
#[test]
fn one_species_is_the_monodisperse_run_bit_for_bit() {
    let law = visco(0.2);
    let mono = Config::new(1500, 0.1, law.clone(), 5);
    let one = Mixture {
        masses: vec![1.0],
        diameters: vec![0.37],
        fractions: vec![1.0],
        laws: vec![law],
    };
    let mut a = Edmd::new(mono.clone()).unwrap();
    let mut b = Edmd::with_species(config(1500, 0.1, one, 5), vec![0; 1500]).unwrap();
    assert_eq!(a.config().omega0(), b.config().omega0());
    assert_eq!(a.state_digest(), b.state_digest());
    for t in [0.5, 3.0, 20.0] {
        a.advance(t, u64::MAX).unwrap();
        b.advance(t, u64::MAX).unwrap();
        assert_eq!(a.state_digest(), b.state_digest(), "t = {t}");
        let (oa, ob) = (a.observe(20, 4.0).unwrap(), b.observe(20, 4.0).unwrap());
        assert_eq!(oa, ob);
        let s = b.observe_species(20, 4.0).unwrap().unwrap();
        assert_eq!(s.pair_collisions, vec![a.collisions()]);
        assert!((s.u[0] - a.u()).abs() <= 1e-12 * a.u());
    }
    assert!(a.syncs() > 0);
}

/// Momentum stays zero to rounding, and the kinetic energy lost is the sum of the
/// collisions' losses, with unequal masses and diameters.
#[test]
fn momentum_and_energy_balance_with_unequal_masses() {
    let mut e = mixed(2000, 0.15, visco_binary(), 3);
    let o0 = e.observe(10, 4.0).unwrap();
    let p0: f64 = o0.momentum.iter().map(|x| x.abs()).sum();
    assert!(p0 < 1e-11 * 2000.0, "initial momentum {:?}", o0.momentum);
    assert!((e.u() - 1.0).abs() < 1e-13);
    let s0 = e.observe_species(10, 4.0).unwrap().unwrap();
    // T = Σ x_i T_i = T0
    assert!(
        (0.5 * (s0.u[0] + s0.u[1]) - 1.0).abs() < 1e-12,
        "{:?}",
        s0.u
    );
    e.advance(30.0, u64::MAX).unwrap();
    let o = e.observe(10, 4.0).unwrap();
    let p: f64 = o.momentum.iter().map(|x| x.abs()).sum();
    assert!(p < 1e-10 * 2000.0, "momentum {:?}", o.momentum);
    let lost = 1.5 * 2000.0 * (1.0 - e.u());
    assert!(e.u() < 0.9, "the gas cools: u = {}", e.u());
    assert!(
        (o.energy_lost - lost).abs() < 1e-9 * lost,
        "bookkeeping {} vs {}",
        o.energy_lost,
        lost
    );
    let s = e.observe_species(10, 4.0).unwrap().unwrap();
    assert_eq!(s.pair_collisions.iter().sum::<u64>(), e.collisions());
    assert!(s.pair_collisions.iter().all(|&c| c > 0));
    assert_eq!(s.counts, vec![1000, 1000]);
}

/// No two spheres overlap after many events at σ1/σ2 = 2, in a dense gas, for the elastic
/// melt and the inelastic run after it.
#[test]
fn no_overlaps_at_diameter_ratio_two() {
    let mix = binary(8.0, [2.0, 1.0], [visco(0.05), visco(0.05), visco(0.05)]);
    let mut e = mixed(1200, 0.3, mix, 11);
    assert!(e.min_distance() >= 1.0 - 1e-9);
    for t in [1.0, 10.0, 100.0] {
        e.advance(t, u64::MAX).unwrap();
        let d = e.min_distance();
        assert!(
            d >= 1.0 - 1e-9,
            "t = {t}: a pair at {d} of its contact distance"
        );
        assert!(d < 1.2, "pairs do touch: {d}");
    }
    assert!(e.events() > 50_000, "{} events", e.events());
}

/// The initial temperatures of the species are both T0 (up to sampling), and their
/// collision frequencies are in the Enskog proportions.
#[test]
fn species_start_at_t0_and_collide_at_the_enskog_rates() {
    let mix = binary(
        8.0,
        [2.0, 1.0],
        [constant(1.0), constant(1.0), constant(1.0)],
    );
    let mut e = mixed(4000, 0.05, mix.clone(), 2);
    let s = e.observe_species(10, 4.0).unwrap().unwrap();
    for u in &s.u {
        assert!((u - 1.0).abs() < 0.06, "{:?}", s.u);
    }
    e.advance(5.0, u64::MAX).unwrap();
    let s = e.observe_species(10, 4.0).unwrap().unwrap();
    // collisions per particle per τ_c(0) of the mixture: 1 per particle (elastic, T = T0)
    let per = 2.0 * e.collisions() as f64 / 4000.0 / 5.0;
    assert!((per - 1.0).abs() < 0.05, "collision frequency {per}");
    // the 1-1, 1-2, 2-2 shares: x_i x_j χ_ij σ_ij² μ_ij^{-1/2} (times 2 for i != j)
    let phi = 0.05;
    let m = &mix.masses;
    let w = |i: usize, j: usize, k: f64| {
        let mu = m[i] * m[j] / (m[i] + m[j]);
        let s = 0.5 * (mix.diameters[i] + mix.diameters[j]) / 2.0;
        k * 0.25 * bmcsl(&mix, phi, i, j) * s * s / mu.sqrt()
    };
    let expect = [w(0, 0, 1.0), w(0, 1, 2.0), w(1, 1, 1.0)];
    let tot: f64 = expect.iter().sum();
    let got: u64 = s.pair_collisions.iter().sum();
    for (k, (&c, &w)) in s.pair_collisions.iter().zip(&expect).enumerate() {
        let f = c as f64 / got as f64;
        assert!((f - w / tot).abs() < 0.02, "pair {k}: {f} vs {}", w / tot);
    }
}

/// A run saved, loaded and continued is the uninterrupted run bit for bit.
#[test]
fn checkpoint_resumes_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("gg-edmd-mix-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("c.ckpt");
    let mut a = mixed(1000, 0.1, visco_binary(), 8);
    let mut b = a.clone();
    a.advance(12.0, u64::MAX).unwrap();
    b.advance(4.0, u64::MAX).unwrap();
    b.advance(6.0, 7777).unwrap();
    b.save(&p, b"x").unwrap();
    let (mut c, extra) = Edmd::load(&p).unwrap();
    assert_eq!(extra, b"x");
    assert_eq!(c.state_digest(), b.state_digest());
    assert_eq!(c.config(), b.config());
    c.advance(12.0, u64::MAX).unwrap();
    assert_eq!(c.state_digest(), a.state_digest());
    assert_eq!(c.positions(), a.positions());
    assert_eq!(c.velocities(), a.velocities());
    assert_eq!(c.species(), a.species());
    assert_eq!(
        c.observe_species(10, 4.0).unwrap(),
        a.observe_species(10, 4.0).unwrap()
    );
    assert_eq!(c.observe(10, 4.0).unwrap(), a.observe(10, 4.0).unwrap());
    std::fs::remove_dir_all(&dir).ok();
}

fn refused(cfg: Config, species: Vec<u8>) -> String {
    match Edmd::with_species(cfg, species) {
        Err(e @ (Error::InvalidParameter { .. } | Error::OutOfRange { .. })) => e.to_string(),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted"),
    }
}

/// Bad mixtures are refused with the parameter named and its range.
#[test]
fn refusals_name_the_parameter() {
    let ok = binary(
        2.0,
        [2.0, 1.0],
        [constant(0.9), constant(0.9), constant(0.9)],
    );
    let n = 1000;
    let wide = binary(
        2.0,
        [4.5, 1.0],
        [constant(0.9), constant(0.9), constant(0.9)],
    );
    const { assert!(4.5 > MAX_DIAMETER_RATIO) };
    let e = refused(config(n, 0.1, wide, 0), half_half(n));
    assert!(e.contains("diameters") && e.contains("at most 4"), "{e}");
    let limit = lattice_limit(&ok);
    assert!(limit < 0.5);
    let e = refused(config(n, 0.45, ok.clone(), 0), half_half(n));
    assert!(
        e.contains("packing_fraction") && e.contains("for this mixture"),
        "{e}"
    );
    let mut driven = config(n, 0.1, ok.clone(), 0);
    driven.drive = Drive {
        friction: 0.0,
        noise: 1.0,
    };
    let e = refused(driven, half_half(n));
    assert!(e.contains("drive"), "{e}");
    let e = refused(config(n, 0.1, ok.clone(), 0), vec![0; n]);
    assert!(e.contains("species"), "{e}");
    let e = refused(config(n, 0.1, ok.clone(), 0), half_half(n - 1));
    assert!(e.contains("species"), "{e}");
    let mut bad = ok.clone();
    bad.fractions = vec![0.5, 0.6];
    let e = refused(config(n, 0.1, bad, 0), half_half(n));
    assert!(e.contains("fractions"), "{e}");
    // a mixture through the monodisperse constructors
    assert!(Edmd::new(config(n, 0.1, ok.clone(), 0)).is_err());
    let pos = vec![[0.0; 3]; n];
    assert!(Edmd::from_state(config(n, 0.1, ok, 0), &pos, &pos, true).is_err());
}
