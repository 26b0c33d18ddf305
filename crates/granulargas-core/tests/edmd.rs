//! EDMD engine: against an independent brute-force event-driven simulation, invariants,
//! checkpoints and bad input.

use granulargas_core::edmd::{Config, Edmd, CONTACT_TOLERANCE};
use granulargas_core::restitution::law_table::{DEFAULT_V_MAX, DEFAULT_V_MIN};
use granulargas_core::restitution::{End, LawTable, Method, Model, Outside};
use granulargas_core::{rules, Error};
use std::sync::Arc;

/// A table law of `f`, split at `breakpoints`, on the default range, holding its end values.
fn table(f: impl Fn(f64) -> f64, breakpoints: &[f64]) -> Model {
    let mut src = |v: &[f64]| Ok(v.iter().map(|&x| f(x)).collect());
    let t = LawTable::build(
        &mut src,
        breakpoints,
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    );
    Model::Table(Arc::new(t.unwrap()))
}

/// ε = min(1, (v/v_c)^−p) as a table law.
fn power(v_c: f64, p: f64) -> Model {
    table(move |v| (v / v_c).powf(-p).min(1.0), &[v_c])
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The simplest correct EDMD: every pair, every one of the 27 periodic images, the globally
/// earliest collision each time; no cells, no calendar, no lazy streaming. Time natural.
fn brute_force(
    mut r: Vec<[f64; 3]>,
    mut v: Vec<[f64; 3]>,
    l: f64,
    model: &Model,
    t_end: f64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, usize) {
    let n = r.len();
    let mut t = 0.0;
    let mut collisions = 0;
    loop {
        let mut best = (f64::INFINITY, 0, 0);
        for i in 0..n {
            for j in i + 1..n {
                for sx in -1..=1 {
                    for sy in -1..=1 {
                        for sz in -1..=1 {
                            let s = [sx as f64 * l, sy as f64 * l, sz as f64 * l];
                            let dr = [0, 1, 2].map(|k| r[j][k] + s[k] - r[i][k]);
                            let dv = [0, 1, 2].map(|k| v[j][k] - v[i][k]);
                            let b = dot(dr, dv);
                            if b >= 0.0 {
                                continue;
                            }
                            let c = dot(dr, dr) - 1.0;
                            let a = dot(dv, dv);
                            let disc = b * b - a * c;
                            if disc <= 0.0 {
                                continue;
                            }
                            let dt = (-b - disc.sqrt()) / a;
                            if dt < best.0 {
                                best = (dt.max(0.0), i, j);
                            }
                        }
                    }
                }
            }
        }
        let (dt, i, j) = best;
        if t + dt > t_end {
            for k in 0..n {
                for d in 0..3 {
                    r[k][d] += v[k][d] * (t_end - t);
                }
            }
            return (r, v, collisions);
        }
        t += dt;
        for k in 0..n {
            for d in 0..3 {
                // back into the box, so that the 27 images hold every pair's nearest
                r[k][d] = (r[k][d] + v[k][d] * dt).rem_euclid(l);
            }
        }
        // the pair is at contact: its nearest image is the colliding one
        let dr = [0, 1, 2].map(|k| {
            let d = r[j][k] - r[i][k];
            d - l * (d / l).round()
        });
        let dist = dot(dr, dr).sqrt();
        let e = dr.map(|x| x / dist);
        let g = [0, 1, 2].map(|k| v[i][k] - v[j][k]);
        let gne = dot(g, e);
        let eps = model.epsilon(gne).unwrap();
        let (mut vi, mut vj) = (v[i], v[j]);
        rules::collide(&mut vi, &mut vj, e.map(|x| x * gne), eps);
        v[i] = vi;
        v[j] = vj;
        collisions += 1;
    }
}

fn wrapped_diff(a: [f64; 3], b: [f64; 3], l: f64) -> f64 {
    let mut m: f64 = 0.0;
    for k in 0..3 {
        let mut d = a[k] - b[k];
        d -= l * (d / l).round();
        m = m.max(d.abs());
    }
    m
}

#[test]
fn matches_a_brute_force_simulation() {
    let models = [
        Model::constant(1.0).unwrap(),
        Model::constant(0.7).unwrap(),
        Model::viscoelastic(0.2, Method::Exact, End::Force).unwrap(),
    ];
    for (k, model) in models.iter().enumerate() {
        for phi in [0.05, 0.25] {
            let cfg = Config::new(60, phi, model.clone(), 7 + k as u64);
            let mut e = Edmd::new(cfg.clone()).unwrap();
            let (r0, v0) = (e.positions(), e.velocities());
            let t = 3.0; // τ_c(0): about 3 collisions per particle
            assert!(e.advance(t, u64::MAX).unwrap());
            let (rb, vb, nb) = brute_force(r0, v0, e.box_length(), model, t / cfg.omega0());
            assert_eq!(e.collisions() as usize, nb, "{model:?} φ = {phi}");
            assert!(nb > 60, "too few collisions to test anything: {nb}");
            let (re, ve) = (e.positions(), e.velocities());
            for i in 0..60 {
                assert!(
                    wrapped_diff(re[i], rb[i], e.box_length()) < 1e-8,
                    "{model:?} r {i}"
                );
                for d in 0..3 {
                    assert!((ve[i][d] - vb[i][d]).abs() < 1e-8, "{model:?} v {i}");
                }
            }
        }
    }
}

#[test]
fn elastic_gas_conserves_energy_and_momentum_without_overlaps() {
    let mut e = Edmd::new(Config::new(1000, 0.3, Model::constant(1.0).unwrap(), 3)).unwrap();
    assert!(e.min_distance() >= 1.0 - CONTACT_TOLERANCE);
    let o0 = e.observe(10, 5.0).unwrap();
    // ~1.3e6 collisions; the clock restarts every ~2400 τ_c(0) at φ = 0.3
    assert!(e.advance(2600.0, u64::MAX).unwrap());
    let o = e.observe(10, 5.0).unwrap();
    assert!(e.syncs() > 0);
    assert!(((o.energy - o0.energy) / o0.energy).abs() < 1e-11, "{o:?}");
    assert!(
        o.momentum.iter().all(|p| p.abs() < 1e-13),
        "{:?}",
        o.momentum
    );
    assert!(
        e.min_distance() >= 1.0 - CONTACT_TOLERANCE,
        "{}",
        e.min_distance()
    );
    assert_eq!(o.energy_lost, 0.0);
}

#[test]
fn inelastic_energy_loss_is_accounted_collision_by_collision() {
    for model in [
        Model::constant(0.6).unwrap(),
        Model::viscoelastic(0.3, Method::Pade, End::Force).unwrap(),
        power(0.05, 0.4),
    ] {
        let mut e = Edmd::new(Config::new(2000, 0.1, model.clone(), 5)).unwrap();
        let e0 = e.observe(10, 5.0).unwrap().energy;
        assert!(e.advance(200.0, u64::MAX).unwrap());
        let o = e.observe(10, 5.0).unwrap();
        assert!(o.u < 0.2, "{model:?}: the gas should cool, u = {}", o.u);
        let balance = (e0 - o.energy - o.energy_lost) / e0;
        assert!(balance.abs() < 1e-10, "{model:?}: {balance}");
        assert!(o.momentum.iter().all(|p| p.abs() < 1e-12));
        assert!(e.min_distance() >= 1.0 - CONTACT_TOLERANCE);
        // stored velocities were rescaled by powers of two as T fell
        assert!(e.velocity_scale() < 1.0 && e.velocity_scale().log2().fract() == 0.0);
    }
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    let dir = std::env::temp_dir().join(format!("gg-edmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("run.ckpt");
    for (model, tc) in [
        (
            Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap(),
            0.0,
        ),
        (Model::constant(0.5).unwrap(), 1e-3),
        (power(0.1, 0.234), 0.0),
    ] {
        let mut cfg = Config::new(1500, 0.2, model, 11);
        cfg.tc = tc;
        let mut a = Edmd::new(cfg).unwrap();
        let mut b = a.clone();
        assert!(a.advance(400.0, u64::MAX).unwrap());
        assert!(b.advance(37.5, u64::MAX).unwrap());
        // stop mid-interval too (max_events), save, load
        assert!(!b.advance(90.0, 500).unwrap());
        b.save(&p, b"extra").unwrap();
        let (mut c, extra) = Edmd::load(&p).unwrap();
        assert_eq!(extra, b"extra");
        assert_eq!(c.config(), a.config());
        assert!(c.advance(400.0, u64::MAX).unwrap());
        let (oa, oc) = (a.observe(20, 5.0).unwrap(), c.observe(20, 5.0).unwrap());
        assert_eq!(oa, oc);
        assert!(a.syncs() > 0);
        let bits = |e: &Edmd| -> Vec<u64> {
            e.positions()
                .iter()
                .chain(e.velocities().iter())
                .flatten()
                .map(|x| x.to_bits())
                .collect()
        };
        assert_eq!(bits(&a), bits(&c));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inelastic_collapse_is_an_error_that_names_the_tc_model() {
    // constant ε = 0.2 at φ = 0.3: the collisions pile up near t ≈ 86 (seed 1), where the
    // run used to stall; a table law holding ε = 0.2 at small speeds collapses alike
    for (model, slow) in [
        (
            Model::constant(0.2).unwrap(),
            "ε = 0.2 as the impact speed vanishes",
        ),
        (
            table(|v| 0.2 + 0.1 * v / (1.0 + v), &[]),
            "ε = 0.2000000000",
        ),
    ] {
        let mut cfg = Config::new(1000, 0.3, model, 1);
        let mut plain = Edmd::new(cfg.clone()).unwrap();
        assert!(plain.advance(60.0, u64::MAX).unwrap());
        let err = plain.advance(1000.0, u64::MAX).unwrap_err();
        let m = err.to_string();
        assert!(matches!(err, Error::Collapse(_)), "{m}");
        assert!(
            m.contains("inelastic collapse") && m.contains("tc > 0"),
            "{m}"
        );
        assert!(m.contains(slow), "{m}");
        assert!(plain.time() < 200.0, "{}", plain.time());
        // every later call fails the same way
        assert!(plain.advance(1000.0, u64::MAX).is_err());
        cfg.tc = 1e-3;
        let mut tc = Edmd::new(cfg).unwrap();
        assert!(tc.advance(1000.0, u64::MAX).unwrap());
    }
    // laws that are elastic as the impact speed vanishes cool without collapse
    for model in [
        power(0.1, 0.234),
        Model::viscoelastic(0.3, Method::Exact, End::Force).unwrap(),
    ] {
        let mut e = Edmd::new(Config::new(1000, 0.3, model, 1)).unwrap();
        assert!(e.advance(3000.0, u64::MAX).unwrap());
        assert!(e.u() < 0.05, "{}", e.u());
    }
}

#[test]
fn tc_model_makes_close_collisions_elastic() {
    let model = Model::constant(0.3).unwrap();
    let mut cfg = Config::new(1000, 0.25, model, 2);
    let mut plain = Edmd::new(cfg.clone()).unwrap();
    cfg.tc = 1e9; // every particle's second collision, and all later ones, are elastic
    let mut tc = Edmd::new(cfg).unwrap();
    assert!(plain.advance(20.0, u64::MAX).unwrap());
    assert!(tc.advance(20.0, u64::MAX).unwrap());
    let (op, ot) = (plain.observe(5, 5.0).unwrap(), tc.observe(5, 5.0).unwrap());
    assert_eq!(op.engine.tc_elastic, 0);
    assert!(ot.engine.tc_elastic > ot.collisions / 2, "{ot:?}");
    // at most one inelastic collision per particle pair... per particle: N of them
    assert!(ot.collisions - ot.engine.tc_elastic <= 1000);
    assert!(ot.u > 0.5 && op.u < 0.1, "{} {}", ot.u, op.u);
}

#[test]
fn from_state_validates_and_bad_input_is_refused() {
    let m = Model::constant(1.0).unwrap();
    let cases = [
        (Config::new(1000, 0.5, m.clone(), 0), "packing_fraction"),
        (
            Config::new(1000, f64::NAN, m.clone(), 0),
            "packing_fraction",
        ),
        (Config::new(1000, -0.1, m.clone(), 0), "packing_fraction"),
        (Config::new(1, 0.1, m.clone(), 0), "n_particles"),
        (Config::new(4, 0.1, m.clone(), 0), "n_particles"),
        (
            Config {
                cell: 0.5,
                ..Config::new(1000, 0.1, m.clone(), 0)
            },
            "cell",
        ),
        (
            Config {
                tc: f64::NAN,
                ..Config::new(1000, 0.1, m.clone(), 0)
            },
            "tc",
        ),
    ];
    for (cfg, name) in cases {
        let err = Edmd::new(cfg).unwrap_err().to_string();
        assert!(err.contains(name), "{err} should name {name}");
    }
    let cfg = Config::new(100, 0.1, m.clone(), 0);
    let e = Edmd::new(cfg.clone()).unwrap();
    let (mut r, v) = (e.positions(), e.velocities());
    let ok = Edmd::from_state(cfg.clone(), &r, &v, false).unwrap();
    assert_eq!(ok.positions().len(), 100);
    r[1] = [r[0][0] + 0.5, r[0][1], r[0][2]];
    let err = Edmd::from_state(cfg.clone(), &r, &v, false)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("positions") && err.contains("overlapping"),
        "{err}"
    );
    let mut vb = v.clone();
    vb[3][0] = f64::NAN;
    let err = Edmd::from_state(cfg.clone(), &e.positions(), &vb, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("velocities"), "{err}");
    let mut e2 = e.clone();
    let err = e2.advance(-1.0, 10).unwrap_err().to_string();
    assert!(err.contains("t ="), "{err}");
}

/// Centre distance of a pair, minimum image.
fn distance(a: [f64; 3], b: [f64; 3], l: f64) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let mut d = b[k] - a[k];
        d -= l * (d / l).round();
        d2 += d * d;
    }
    d2.sqrt()
}

#[test]
fn simultaneous_and_grazing_events_keep_the_spheres_apart() {
    let model = Model::constant(1.0).unwrap();
    // A → B ← C on a line: both collisions at exactly the same time (t = 2 σ/v); then a
    // pair passing at an impact parameter of σ (1 − 1e-15) and one at σ (1 + 1e-15).
    let positions = vec![
        [1.0, 5.0, 5.0],
        [4.0, 5.0, 5.0],
        [7.0, 5.0, 5.0],
        [1.0, 9.0, 2.0],
        [7.0, 10.0 - 1e-15, 2.0],
        [1.0, 9.0, 8.0],
        [7.0, 10.0 + 1e-15, 8.0],
    ];
    let velocities = vec![
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
    ];
    // a box of edge ≈ 14 σ
    let phi = 7.0 * std::f64::consts::PI / (6.0 * 14.0f64.powi(3));
    let cfg = Config::new(7, phi, model, 0);
    let mut e = Edmd::from_state(cfg.clone(), &positions, &velocities, false).unwrap();
    let l = e.box_length();
    let energy = |v: &[[f64; 3]]| v.iter().map(|x| dot(*x, *x)).sum::<f64>();
    let e0 = energy(&e.velocities());
    // advance in small steps through the events, checking every pair each time
    for k in 1..=400 {
        assert!(e.advance(k as f64 * 0.01 * cfg.omega0(), u64::MAX).unwrap());
        let r = e.positions();
        for i in 0..7 {
            for j in i + 1..7 {
                assert!(
                    distance(r[i], r[j], l) >= 1.0 - 1e-12,
                    "{i} {j} at step {k}"
                );
            }
        }
    }
    let v = e.velocities();
    assert!((energy(&v) - e0).abs() < 1e-12);
    // the middle sphere was hit from both sides at once: the outer ones come back
    assert!(v[0][0] < 0.0 && v[2][0] > 0.0, "{v:?}");
    assert!(e.collisions() >= 3);
}

#[test]
fn dense_gas_has_no_overlap_at_any_check() {
    // A lost collision lets two spheres pass through each other. An early version that
    // trusted a collision candidate added after another had been dropped overlapped here at
    // t = 21 (seed 3) and t = 80 (seed 2).
    for seed in 1..=4 {
        let cfg = Config::new(2000, 0.3, Model::constant(1.0).unwrap(), seed);
        let mut e = Edmd::new(cfg).unwrap();
        for k in 1..=100 {
            assert!(e.advance(k as f64, u64::MAX).unwrap());
            let d = e.min_distance();
            assert!(d >= 1.0 - CONTACT_TOLERANCE, "seed {seed}: {d} at t = {k}");
        }
    }
}

/// Offsets in an EDMD checkpoint of `n` particles without TC and with empty extra bytes:
/// the payload starts at 32; 67 bytes of parameters and cell count, then 12 f64 and 9 u64.
const PAYLOAD: usize = 32;
const WIDTH_AT: usize = PAYLOAD + 67 + 11 * 8;
const ARRAYS_AT: usize = PAYLOAD + 235 + 8;

/// Re-seal a modified checkpoint with a valid CRC (a crafted file, not a corrupted one).
fn reseal(mut d: Vec<u8>) -> Vec<u8> {
    let body = d.len() - 4;
    let crc = crc32fast::hash(&d[..body]);
    d[body..].copy_from_slice(&crc.to_le_bytes());
    d
}

#[test]
fn crafted_checkpoints_with_inconsistent_events_are_refused() {
    let dir = std::env::temp_dir().join(format!("gg-edmd-crafted-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let n = 500;
    let mut e = Edmd::new(Config::new(n, 0.2, Model::constant(1.0).unwrap(), 1)).unwrap();
    assert!(e.advance(3.0, u64::MAX).unwrap());
    let p = dir.join("a.ckpt");
    e.save(&p, b"").unwrap();
    let good = std::fs::read(&p).unwrap();
    let refuse = |d: Vec<u8>, what: &str| {
        let q = dir.join("crafted.ckpt");
        std::fs::write(&q, reseal(d)).unwrap();
        let err = Edmd::load(&q).expect_err("a crafted checkpoint must be refused");
        assert!(err.to_string().contains(what), "{err} lacks {what:?}");
    };
    // a particle moved far from its cell (next to another one, hiding an overlap)
    let mut d = good.clone();
    let x = f64::from_le_bytes(d[ARRAYS_AT..ARRAYS_AT + 8].try_into().unwrap());
    let moved = (x + 0.5 * e.box_length()).rem_euclid(e.box_length());
    d[ARRAYS_AT..ARRAYS_AT + 8].copy_from_slice(&moved.to_le_bytes());
    refuse(d, "outside its cell");
    // a bucket width so small that no event time has a finite bucket: a frozen calendar
    let mut d = good.clone();
    d[WIDTH_AT..WIDTH_AT + 8].copy_from_slice(&5e-324f64.to_le_bytes());
    refuse(d, "bucket width");
    // an event time after the particle's next cell crossing
    let mut d = good.clone();
    let times_at = ARRAYS_AT + 8 * (7 * n + 2 * n);
    d[times_at..times_at + 8].copy_from_slice(&1e300f64.to_le_bytes());
    refuse(d, "after a cell crossing");
    // a particle count far beyond the file: refused before anything is allocated, by the
    // arrays it implies (the cell grid is checked once a mixture section may have changed
    // the box, after the arrays)
    let mut d = good.clone();
    d[PAYLOAD..PAYLOAD + 8].copy_from_slice(&((1u64 << 31) - 1).to_le_bytes());
    refuse(d.clone(), "exceeds the file");
    // ... also with the cell count that n implies (1023 per axis): the arrays are missing
    d[PAYLOAD + 59..PAYLOAD + 67].copy_from_slice(&1023u64.to_le_bytes());
    refuse(d, "exceeds the file");
    // a cell grid that does not match the parameters, the arrays intact
    let mut d = good.clone();
    let nc = u64::from_le_bytes(d[PAYLOAD + 59..PAYLOAD + 67].try_into().unwrap());
    d[PAYLOAD + 59..PAYLOAD + 67].copy_from_slice(&(nc + 1).to_le_bytes());
    refuse(d, "cell grid");
    std::fs::remove_dir_all(&dir).unwrap();
}
