//! EDMD with a drive: checkpoints (bit-identical resumes, the drive and the next kick kept, a
//! free run's file without them), determinism, bad drives refused by name.

use granulargas_core::edmd::{Config, Edmd};
use granulargas_core::forcing::Drive;
use granulargas_core::restitution::{End, Method, Model};

fn driven(drive: Drive, interval: f64) -> Config {
    let mut cfg = Config::new(
        1500,
        0.08,
        Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap(),
        9,
    );
    cfg.drive = drive;
    cfg.kick_interval = interval;
    cfg
}

const BATH: Drive = Drive {
    friction: 0.4,
    noise: 2.0 * 0.4 * 1.5,
};

#[test]
fn a_driven_checkpoint_resumes_bit_identically_and_keeps_its_drive() {
    let dir = std::env::temp_dir().join(format!("gg-edmd-drive-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for interval in [0.0, 0.07] {
        let mut full = Edmd::new(driven(BATH, interval)).unwrap();
        full.advance(12.0, u64::MAX).unwrap();
        let mut part = Edmd::new(driven(BATH, interval)).unwrap();
        // stop mid-way between events and kicks, and also after a partial advance
        part.advance(4.321, u64::MAX).unwrap();
        part.advance(12.0, 777).unwrap();
        let path = dir.join("driven.ckpt");
        part.save(&path, b"x").unwrap();
        let (mut back, extra) = Edmd::load(&path).unwrap();
        assert_eq!(extra, b"x");
        assert_eq!(back.config(), part.config());
        assert_eq!(
            (back.kicks(), back.next_kick()),
            (part.kicks(), part.next_kick())
        );
        back.advance(12.0, u64::MAX).unwrap();
        assert_eq!(
            back.state_digest(),
            full.state_digest(),
            "interval {interval}"
        );
        assert!(full.kicks() > 40);
    }
    // a free run's checkpoint holds no drive: 6 × 8 bytes fewer than a driven one's
    let (a, b) = (dir.join("free.ckpt"), dir.join("drv.ckpt"));
    let free = Edmd::new(driven(Drive::FREE, 0.0)).unwrap();
    free.save(&a, b"").unwrap();
    let drv = Edmd::new(driven(BATH, 0.0)).unwrap();
    drv.save(&b, b"").unwrap();
    let size = |p: &std::path::Path| std::fs::metadata(p).unwrap().len();
    assert_eq!(size(&b), size(&a) + 48);
    let (back, _) = Edmd::load(&a).unwrap();
    assert_eq!(back.config().drive, Drive::FREE);
    assert_eq!(back.next_kick(), f64::INFINITY);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_drives_are_refused_naming_the_parameter() {
    for (f, n, name) in [
        (-1.0, 0.0, "friction"),
        (0.0, f64::NAN, "noise"),
        (0.0, f64::INFINITY, "noise"),
    ] {
        let d = Drive {
            friction: f,
            noise: n,
        };
        let err = Edmd::new(driven(d, 0.0)).unwrap_err().to_string();
        assert!(err.contains(name), "{err}");
    }
}

#[test]
fn the_kicks_heat_an_elastic_gas_as_the_exact_process() {
    // ε = 1: <u>(t) = T_b + (1 − T_b) e^{−2γt} at any interval; sd ≈ u (2/(3N))^{1/2}
    let mut cfg = driven(BATH, 0.2);
    cfg.model = Model::Constant { epsilon: 1.0 };
    cfg.n = 6000;
    let mut e = Edmd::new(cfg).unwrap();
    for t in [1.0, 3.0, 6.0] {
        e.advance(t, u64::MAX).unwrap();
        let want = 1.5 - 0.5 * (-0.8f64 * t).exp();
        assert!(
            (e.u() / want - 1.0).abs() < 0.04,
            "{t}: {} vs {want}",
            e.u()
        );
    }
}
