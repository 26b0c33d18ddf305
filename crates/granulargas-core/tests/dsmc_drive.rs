//! DSMC with a drive: determinism, momentum, checkpoints, the steady temperature.

use granulargas_core::dsmc::{Config, Dsmc};
use granulargas_core::forcing::Drive;
use granulargas_core::restitution::Model;

fn bits(d: &Dsmc) -> Vec<u64> {
    d.particles()
        .iter()
        .flat_map(|p| p.v.iter().chain(p.r.iter()).map(|x| x.to_bits()))
        .collect()
}

fn driven(n: usize, eps: f64, drive: Drive, seed: u64) -> Config {
    let mut cfg = Config::new(n, Model::Constant { epsilon: eps }, seed);
    cfg.block_size = 1000;
    cfg.drive = drive;
    cfg
}

fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

const WHITE: Drive = Drive {
    friction: 0.0,
    noise: 0.05,
};
const BATH: Drive = Drive {
    friction: 0.5,
    noise: 2.0 * 0.5 * 0.3,
};

#[test]
fn a_driven_run_is_the_same_for_any_thread_count_and_conserves_momentum() {
    for drive in [WHITE, BATH] {
        let cfg = driven(10_000, 0.8, drive, 4);
        let run = |threads| {
            with_threads(threads, || {
                let mut d = Dsmc::new(cfg.clone()).unwrap();
                d.advance(20.0, u64::MAX).unwrap();
                d
            })
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(bits(&a), bits(&b));
        let o = a.observe(10, 5.0).unwrap();
        let speed = (3.0 * a.u()).sqrt();
        for p in o.momentum {
            // per particle, relative to the thermal speed: rounding only
            assert!(p.abs() < 1e-13 * speed, "{:?}", o.momentum);
        }
    }
    // another drive, another trajectory; the free run draws no kicks
    let mut d = Dsmc::new(driven(2000, 0.8, WHITE, 4)).unwrap();
    let mut f = Dsmc::new(driven(2000, 0.8, Drive::FREE, 4)).unwrap();
    d.advance(5.0, u64::MAX).unwrap();
    f.advance(5.0, u64::MAX).unwrap();
    assert_ne!(bits(&d), bits(&f));
}

#[test]
fn a_driven_checkpoint_resumes_bit_identically_and_keeps_its_drive() {
    let dir = std::env::temp_dir().join(format!("gg-dsmc-drive-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.ckpt");
    let cfg = driven(3000, 0.7, BATH, 9);
    let mut full = Dsmc::new(cfg.clone()).unwrap();
    full.advance(30.0, u64::MAX).unwrap();
    let mut part = Dsmc::new(cfg).unwrap();
    assert!(!part.advance(30.0, 5).unwrap());
    part.save(&path, b"x").unwrap();
    drop(part);
    let (mut resumed, _) = Dsmc::load(&path).unwrap();
    assert_eq!(resumed.config().drive, BATH);
    resumed.advance(30.0, u64::MAX).unwrap();
    assert_eq!(bits(&full), bits(&resumed));
    // a free run's checkpoint loads free
    let free = Dsmc::new(driven(500, 0.7, Drive::FREE, 1)).unwrap();
    free.save(&path, b"").unwrap();
    assert!(Dsmc::load(&path).unwrap().0.config().drive.is_free());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_drives_are_refused() {
    for drive in [
        Drive {
            friction: -1.0,
            noise: 0.0,
        },
        Drive {
            friction: 0.0,
            noise: f64::NAN,
        },
    ] {
        let e = Dsmc::new(driven(100, 0.9, drive, 0)).unwrap_err();
        assert!(e.to_string().contains("friction") || e.to_string().contains("noise"));
    }
}

#[test]
fn the_step_follows_the_temperature_and_the_drive() {
    let d = Dsmc::new(driven(1000, 0.9, WHITE, 2)).unwrap();
    // at u = 1: 4/√u = 4 against 4/16/(0.05/1) = 5: the collisions set the step
    assert!((d.step_length() - 4.0).abs() < 1e-12);
    let strong = Drive {
        friction: 0.0,
        noise: 2.0,
    };
    let d2 = Dsmc::new(driven(1000, 0.9, strong, 2)).unwrap();
    assert!((d2.step_length() - 0.25 / 2.0).abs() < 1e-14);
    // heated towards u ≈ 2.1: the step follows the actual temperature
    let hot = Drive {
        friction: 0.0,
        noise: 0.2,
    };
    let mut d = Dsmc::new(driven(1000, 0.9, hot, 2)).unwrap();
    d.advance(100.0, u64::MAX).unwrap();
    let u = d.u();
    let want = (4.0 / u.sqrt()).min(0.25 * u / 0.2);
    assert!(
        u > 1.5 && (d.step_length() / want - 1.0).abs() < 1e-12,
        "{u}"
    );
}

#[test]
fn white_noise_holds_the_maxwellian_estimate_of_the_steady_temperature() {
    // ξ0² = (1 − ε²)/3 u^{3/2} (Haff's cooling of the Maxwellian, balanced by the noise);
    // at ε = 0.9 the a2 correction of the cooling rate is 0.2 %
    let (eps, xi2): (f64, f64) = (0.9, 0.05);
    let u_st = (3.0 * xi2 / (1.0 - eps * eps)).powf(2.0 / 3.0);
    let mut d = Dsmc::new(driven(20_000, eps, WHITE, 3)).unwrap();
    d.advance(60.0, u64::MAX).unwrap();
    let (mut sum, mut k) = (0.0, 0);
    for i in 1..=40 {
        d.advance(60.0 + 2.0 * i as f64, u64::MAX).unwrap();
        sum += d.u();
        k += 1;
    }
    let u = sum / k as f64;
    assert!((u / u_st - 1.0).abs() < 0.02, "u = {u}, estimate {u_st}");
}
