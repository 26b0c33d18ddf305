//! DSMC of a mixture: one species is the monodisperse engine bit for bit, momentum and
//! energy balance with unequal masses, the pairs' collision frequencies at T0, checkpoints,
//! and the refusals.

use granulargas_core::dsmc::{Config, Dsmc, Mixture};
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

fn mixed(n: usize, mix: Mixture, seed: u64) -> Dsmc {
    let mut cfg = Config::new(n, mix.laws[0].clone(), seed);
    cfg.mixture = Some(mix);
    Dsmc::with_species(cfg, half_half(n)).unwrap()
}

fn bits(d: &Dsmc) -> Vec<u64> {
    d.particles()
        .iter()
        .flat_map(|p| p.v.iter().chain(p.r.iter()).map(|x| x.to_bits()))
        .collect()
}

#[test]
fn one_species_of_unit_mass_is_the_monodisperse_engine_bit_for_bit() {
    for model in [visco(0.2), constant(0.8)] {
        let mut cfg = Config::new(6000, model.clone(), 3);
        cfg.block_size = 1000;
        let mut mono = Dsmc::new(cfg.clone()).unwrap();
        cfg.mixture = Some(Mixture {
            masses: vec![1.0],
            diameters: vec![0.7],
            fractions: vec![1.0],
            laws: vec![model],
        });
        let mut one = Dsmc::with_species(cfg, vec![0; 6000]).unwrap();
        assert_eq!(bits(&mono), bits(&one));
        for t in [0.5, 3.0, 40.0] {
            mono.advance(t, u64::MAX).unwrap();
            one.advance(t, u64::MAX).unwrap();
            assert_eq!(mono.state_digest(), one.state_digest(), "t = {t}");
            assert_eq!(mono.collisions(), one.collisions());
        }
        let (a, b) = (
            mono.observe(50, 5.0).unwrap(),
            one.observe(50, 5.0).unwrap(),
        );
        assert_eq!(a, b);
        let s = one.observe_species(50, 5.0).unwrap().unwrap();
        // (summed in another order)
        assert!((s.u[0] / a.u - 1.0).abs() < 1e-12);
        for k in 0..4 {
            assert!((s.c_moments[0][k] / a.c_moments[k] - 1.0).abs() < 1e-12);
        }
        assert_eq!(s.pair_collisions, vec![a.collisions]);
    }
}

#[test]
fn unequal_masses_conserve_momentum_and_count_the_energy_lost() {
    let mix = binary(8.0, [2.0, 1.0], [visco(0.3), constant(0.7), visco(0.1)]);
    let masses = mix.masses.clone();
    let mut d = mixed(4000, mix, 9);
    let e0 = d.observe(10, 5.0).unwrap().energy;
    for t in [1.0, 10.0, 100.0] {
        d.advance(t, u64::MAX).unwrap();
        let o = d.observe(10, 5.0).unwrap();
        // momentum per particle against the rms momentum (T0 m̄)^{1/2} u^{1/2}
        let p = o.momentum.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(p < 1e-12 * o.u.sqrt().max(1e-3), "t = {t}: |p| = {p}");
        let lost = e0 - o.energy;
        assert!(
            (lost - o.energy_lost).abs() < 1e-10 * e0,
            "{lost} {}",
            o.energy_lost
        );
        // the energy from the particles and the masses
        let s = d.velocity_scale();
        let e: f64 = d
            .particles()
            .iter()
            .zip(d.species().unwrap())
            .map(|(q, &k)| {
                0.5 * masses[k as usize] * s * s * q.v.iter().map(|x| x * x).sum::<f64>()
            })
            .sum();
        assert!((e - o.energy).abs() < 1e-10 * e);
    }
}

#[test]
fn pair_collision_frequencies_at_t0_are_those_of_the_mixture() {
    // elastic: the Maxwellians at T0 stay; collisions of (i, j) per unit time, i != j:
    // N x_i ν_ij; i = j: N x_i ν_ii / 2
    for (ratio, d) in [(2.0, [1.0, 1.0]), (8.0, [2.0, 1.0]), (0.5, [1.0, 3.0])] {
        let mix = binary(ratio, d, [constant(1.0), constant(1.0), constant(1.0)]);
        let n = 20_000;
        let t = 2.0;
        let mut dd = mixed(n, mix.clone(), 4);
        dd.advance(t, u64::MAX).unwrap();
        let s = dd.observe_species(10, 5.0).unwrap().unwrap();
        let nf = n as f64;
        let expect = [
            0.5 * nf * 0.5 * mix.frequency(0, 0) * t,
            nf * 0.5 * mix.frequency(0, 1) * t,
            0.5 * nf * 0.5 * mix.frequency(1, 1) * t,
        ];
        let total: f64 = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| 0.5 * mix.frequency(i, j))
            .sum();
        assert!((total - 1.0).abs() < 1e-12, "Σ x_i ν_ij = {total}");
        for (k, &e) in expect.iter().enumerate() {
            let got = s.pair_collisions[k] as f64;
            // Poisson statistics with 5 standard deviations (and the O(1/N) block effect)
            assert!(
                (got - e).abs() < 5.0 * e.sqrt() + 1e-3 * e,
                "{ratio} {d:?} pair {k}: {got} vs {e}"
            );
        }
        assert!(
            (s.u[0] - 1.0).abs() < 0.05 && (s.u[1] - 1.0).abs() < 0.05,
            "{:?}",
            s.u
        );
    }
}

#[test]
fn a_mixture_resumes_from_its_checkpoint_bit_identically() {
    let dir = std::env::temp_dir().join(format!("gg-dsmc-mix-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mix.ckpt");
    let mix = binary(2.0, [1.0, 2.0], [visco(0.2), visco(0.3), visco(0.25)]);
    let mut a = mixed(5000, mix.clone(), 7);
    a.advance(5.0, u64::MAX).unwrap();
    a.save(&path, b"extra").unwrap();
    let (mut b, extra) = Dsmc::load(&path).unwrap();
    assert_eq!(extra, b"extra");
    assert_eq!(b.config().mixture.as_ref(), Some(&mix));
    assert_eq!(b.species(), a.species());
    for d in [&mut a, &mut b] {
        d.advance(30.0, u64::MAX).unwrap();
    }
    assert_eq!(a.state_digest(), b.state_digest());
    assert_eq!(
        a.observe_species(20, 5.0).unwrap(),
        b.observe_species(20, 5.0).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn name(e: Error) -> &'static str {
    match e {
        Error::InvalidParameter { name, .. } => name,
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_mixtures_and_a_drive_are_refused() {
    let good = binary(
        2.0,
        [1.0, 1.0],
        [constant(0.9), constant(0.9), constant(0.9)],
    );
    let build = |mix: Mixture, species: Vec<u8>, drive: Drive| {
        let mut cfg = Config::new(species.len(), constant(0.9), 1);
        cfg.mixture = Some(mix);
        cfg.drive = drive;
        Dsmc::with_species(cfg, species).map(|_| ())
    };
    let drive = Drive {
        friction: 0.0,
        noise: 0.1,
    };
    assert_eq!(
        name(build(good.clone(), half_half(100), drive).unwrap_err()),
        "drive"
    );
    let mut m = good.clone();
    m.fractions = vec![0.5, 0.6];
    assert_eq!(
        name(build(m, half_half(100), Drive::FREE).unwrap_err()),
        "fractions"
    );
    let mut m = good.clone();
    m.masses = vec![1.0, -1.0];
    assert_eq!(
        name(build(m, half_half(100), Drive::FREE).unwrap_err()),
        "masses"
    );
    let mut m = good.clone();
    m.masses = vec![2.0, 2.0];
    assert_eq!(
        name(build(m, half_half(100), Drive::FREE).unwrap_err()),
        "masses"
    );
    let mut m = good.clone();
    m.diameters = vec![1.0, 0.0];
    assert_eq!(
        name(build(m, half_half(100), Drive::FREE).unwrap_err()),
        "diameters"
    );
    let mut m = good.clone();
    m.laws.pop();
    assert_eq!(
        name(build(m, half_half(100), Drive::FREE).unwrap_err()),
        "pair_laws"
    );
    assert_eq!(
        name(build(good.clone(), vec![0; 100], Drive::FREE).unwrap_err()),
        "species"
    );
    assert_eq!(
        name(build(good.clone(), vec![2; 100], Drive::FREE).unwrap_err()),
        "species"
    );
    // a mixture is not built by the monodisperse constructors
    let mut cfg = Config::new(100, constant(0.9), 1);
    cfg.mixture = Some(good);
    assert_eq!(name(Dsmc::new(cfg).unwrap_err()), "mixture");
}
