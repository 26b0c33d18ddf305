//! DSMC engine: determinism, checkpoints, invariants, collision frequency.

use granulargas_core::dsmc::{Config, Dsmc};
use granulargas_core::restitution::law_table::{DEFAULT_V_MAX, DEFAULT_V_MIN};
use granulargas_core::restitution::{End, LawTable, Method, Model, Outside};
use granulargas_core::Error;
use std::sync::Arc;

fn visco(delta: f64) -> Model {
    Model::viscoelastic(delta, Method::Exact, End::Force).unwrap()
}

/// The table law of ε = min(1, (v/v_c)^−p), split at v_c, on [v_min, v_max].
fn power(v_c: f64, p: f64, v_min: f64, v_max: f64, outside: Outside) -> Model {
    let mut f = |v: &[f64]| Ok(v.iter().map(|&x| (x / v_c).powf(-p).min(1.0)).collect());
    Model::Table(Arc::new(
        LawTable::build(&mut f, &[v_c], v_min, v_max, outside).unwrap(),
    ))
}

fn run_with_threads(cfg: Config, t: f64, threads: usize) -> Dsmc {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut d = Dsmc::new(cfg).unwrap();
        d.advance(t, u64::MAX).unwrap();
        d
    })
}

fn bits(d: &Dsmc) -> Vec<u64> {
    d.particles()
        .iter()
        .flat_map(|p| p.v.iter().chain(p.r.iter()).map(|x| x.to_bits()))
        .collect()
}

#[test]
fn same_seed_same_result_for_any_thread_count() {
    let mut cfg = Config::new(20_000, visco(0.1), 11);
    cfg.block_size = 1000; // many blocks
    let a = run_with_threads(cfg.clone(), 30.0, 1);
    let b = run_with_threads(cfg.clone(), 30.0, 2);
    let c = run_with_threads(cfg.clone(), 30.0, 3);
    assert!(a.collisions() > 0);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&a), bits(&c));
    assert_eq!(a.time(), 30.0);
    let other = run_with_threads(Config { seed: 12, ..cfg }, 30.0, 2);
    assert_ne!(bits(&a), bits(&other));
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    let dir = std::env::temp_dir().join(format!("gg-dsmc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.ckpt");
    let mut cfg = Config::new(5000, visco(0.2), 5);
    cfg.block_size = 512;
    cfg.collisions_per_step = 2.0;
    let mut full = Dsmc::new(cfg.clone()).unwrap();
    full.advance(50.0, u64::MAX).unwrap();

    let mut part = Dsmc::new(cfg).unwrap();
    // stop in the middle of the advance, not at the target
    assert!(!part.advance(50.0, 2).unwrap());
    part.save(&path, b"records").unwrap();
    drop(part);
    let (mut resumed, extra) = Dsmc::load(&path).unwrap();
    assert_eq!(extra, b"records");
    resumed.advance(50.0, u64::MAX).unwrap();
    assert_eq!(bits(&full), bits(&resumed));
    assert_eq!(full.collisions(), resumed.collisions());
    let (a, b) = (
        full.observe(10, 5.0).unwrap(),
        resumed.observe(10, 5.0).unwrap(),
    );
    assert_eq!(a, b);

    // a truncated copy is refused, not loaded half-way
    let data = std::fs::read(&path).unwrap();
    std::fs::write(&path, &data[..data.len() / 2]).unwrap();
    let e = Dsmc::load(&path).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn momentum_is_conserved_and_energy_loss_is_exact() {
    // a table law too: ε from 1 (below v_c) to 0.04 (v = 1000), across rescalings of the
    // velocity unit, which the table sees as w = scale² w_stored
    for (model, t) in [
        (visco(0.3), 1000.0),
        (
            power(0.05, 0.4, DEFAULT_V_MIN, DEFAULT_V_MAX, Outside::Hold),
            300.0,
        ),
    ] {
        let mut cfg = Config::new(10_000, model, 3);
        cfg.block_size = 2048;
        let mut d = Dsmc::new(cfg).unwrap();
        let o0 = d.observe(4, 5.0).unwrap();
        d.advance(t, u64::MAX).unwrap();
        let o = d.observe(4, 5.0).unwrap();
        assert!(o.u < 0.05, "the gas cooled: u = {}", o.u);
        assert!(d.velocity_scale() < 1.0, "the velocities were rescaled");
        for k in 0..3 {
            // per-particle momentum: rounding of sums of O(1) numbers
            assert!(o.momentum[k].abs() < 1e-13, "{:?}", o.momentum);
        }
        let lost = o0.energy - o.energy;
        assert!(
            (lost - o.energy_lost).abs() < 1e-11 * o0.energy,
            "{lost} vs {}",
            o.energy_lost
        );
    }
}

#[test]
fn a_table_law_resumes_bit_identically_from_its_checkpoint() {
    let dir = std::env::temp_dir().join(format!("gg-dsmc-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.ckpt");
    let mut cfg = Config::new(5000, power(0.1, 0.234, 1e-6, 100.0, Outside::Hold), 5);
    cfg.block_size = 512;
    cfg.collisions_per_step = 2.0;
    let mut full = Dsmc::new(cfg.clone()).unwrap();
    full.advance(200.0, u64::MAX).unwrap();
    let mut part = Dsmc::new(cfg).unwrap();
    assert!(!part.advance(200.0, 7).unwrap());
    part.save(&path, b"records").unwrap();
    drop(part);
    let (mut resumed, _) = Dsmc::load(&path).unwrap();
    // the table comes back whole, coefficient for coefficient
    assert_eq!(resumed.config(), full.config());
    resumed.advance(200.0, u64::MAX).unwrap();
    assert!(full.velocity_scale() < 1.0, "the run crossed a rescaling");
    assert_eq!(full.state_digest(), resumed.state_digest());
    assert_eq!(bits(&full), bits(&resumed));
    assert_eq!(
        full.observe(10, 5.0).unwrap(),
        resumed.observe(10, 5.0).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_table_that_refuses_names_the_impact_speed_in_reduced_units() {
    // tabulated on [0, 2]·(T0/m)^{1/2}: a Maxwellian gas at T0 has faster impacts
    let cfg = Config::new(2000, power(0.1, 0.234, 1e-3, 2.0, Outside::Refuse), 1);
    let mut d = Dsmc::new(cfg).unwrap();
    let before = (d.state_digest(), d.time(), d.collisions());
    match d.advance(10.0, u64::MAX) {
        Err(e @ Error::OutOfRange { name: "v_imp", .. }) => {
            let m = e.to_string();
            assert!(m.contains("[0, 2]") && m.contains("refuses"), "{m}");
            let Error::OutOfRange { value, .. } = e else {
                unreachable!()
            };
            // refused above the table only (slower impacts than 1e-3 are held)
            assert!(value > 2.0, "{value}");
        }
        other => panic!("{other:?}"),
    }
    // a failed step leaves the state as it was before it
    if d.steps() == 0 {
        assert_eq!((d.state_digest(), d.time(), d.collisions()), before);
    }
}

#[test]
fn elastic_gas_keeps_its_energy_and_collides_once_per_unit_time() {
    let cfg = Config::new(100_000, Model::constant(1.0).unwrap(), 8);
    let mut d = Dsmc::new(cfg).unwrap();
    let e0 = d.observe(4, 5.0).unwrap().energy;
    d.advance(5.0, u64::MAX).unwrap();
    let o = d.observe(4, 5.0).unwrap();
    assert!((o.energy - e0).abs() < 1e-11 * e0);
    assert_eq!(o.energy_lost, 0.0);
    // 𝒩 = 2 C / N = t for a Maxwellian at T0; C is Poisson, sd √C ≈ 500 of 250 000
    let calls = 2.0 * o.collisions as f64 / 100_000.0;
    assert!((calls / 5.0 - 1.0).abs() < 0.01, "𝒩/t = {}", calls / 5.0);
    // the equilibrium distribution stays Maxwellian: ⟨c⁴⟩ = 15/4
    assert!(
        (o.c_moments[1] / 3.75 - 1.0).abs() < 0.02,
        "{:?}",
        o.c_moments
    );
}

#[test]
fn bad_parameters_are_refused() {
    let m = Model::constant(0.9).unwrap();
    assert!(Dsmc::new(Config::new(1, m.clone(), 0)).is_err());
    let mut c = Config::new(100, m.clone(), 0);
    c.collisions_per_step = 0.0;
    assert!(Dsmc::new(c.clone()).is_err());
    c.collisions_per_step = 1.0; // > block_size / 200 = 0.32 for blocks of 64
    c.block_size = 64;
    assert!(Dsmc::new(c).is_err());
    // no temperature, or a bulk flow without normalisation: refused
    let z = vec![[0.0; 3]; 100];
    assert!(Dsmc::from_velocities(Config::new(100, m.clone(), 0), &z, false).is_err());
    assert!(Dsmc::from_velocities(Config::new(100, m.clone(), 0), &z, true).is_err());
    let flow: Vec<[f64; 3]> = (0..100).map(|i| [1.0 + (i % 7) as f64, 0.0, 0.0]).collect();
    assert!(Dsmc::from_velocities(Config::new(100, m.clone(), 0), &flow, false).is_err());
    assert!(Dsmc::from_velocities(Config::new(100, m.clone(), 0), &flow, true).is_ok());
    let huge = vec![[1e200, -1e200, 0.0]; 100];
    assert!(Dsmc::from_velocities(Config::new(100, m.clone(), 0), &huge, true).is_err());
    let mut d = Dsmc::new(Config::new(100, m.clone(), 0)).unwrap();
    assert!(d.advance(f64::NAN, 1).is_err());
    d.advance(1.0, u64::MAX).unwrap();
    assert!(d.advance(0.5, 1).is_err());
    assert!(Dsmc::from_velocities(
        Config::new(2, m.clone(), 0),
        &[[0.0, 0.0, f64::NAN], [1.0; 3]],
        true
    )
    .is_err());
}
