//! The mixture's throughput harness, the Rust-only counterpart of `granulargas bench dsmc
//! --mixture`: the bench's binary (σ1/σ2 = 2, m1/m2 = 8, x1 = 1/2, the exact viscoelastic ε
//! of δ = 0.1 for every pair, the species spread evenly) and the monodisperse gas at the same
//! N, one warm-up collision per particle each, then `rounds` stretches of `cpp` collisions
//! per particle timed, monodisperse and binary interleaved, on all cores (rayon's pool).
//!
//! `cargo run --release -p granulargas-core --example dsmc_mixture_quick -- [N] [cpp]
//! [rounds] [seed]` (defaults 10⁶, 10, 3, 1); `ONE=1` runs a one-species mixture (the
//! species path of one species) in place of the binary. Prints each round's two rates and
//! their ratio, and the ratio of the rates per CPU second (the threads' run time from /proc,
//! steadier than the wall clock on a shared machine), the best-over-best ratio (the bench's `mixture_over_monodisperse`), the
//! binary's acceptance, and a CRC-32 of the binary's final particles and species (equal
//! digests: the same trajectory).
use granulargas_core::dsmc::{Config, Dsmc, Mixture};
use granulargas_core::restitution::{End, Method, Model};
use std::time::Instant;

/// The CPU time of all the process's threads so far (s; Linux, from /proc: the time they
/// ran, not the time they waited for a core, so less sensitive to other jobs than the wall
/// clock), 0 where unavailable.
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    let mut ns = 0u64;
    for t in tasks.flatten() {
        if let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) {
            ns += s
                .split_whitespace()
                .next()
                .and_then(|x| x.parse().ok())
                .unwrap_or(0);
        }
    }
    ns as f64 * 1e-9
}

/// Collisions per wall-clock second and per CPU second of a stretch of `cpp`.
fn stretch(d: &mut Dsmc, cpp: f64) -> (f64, f64) {
    let c0 = d.collisions();
    let t = d.time() + cpp / d.u().sqrt();
    let (t0, c_0) = (Instant::now(), cpu_seconds());
    d.advance(t, u64::MAX).unwrap();
    let (s, cs) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c_0);
    let c = (d.collisions() - c0) as f64;
    if std::env::var("VERBOSE").is_ok() {
        println!("  {c} collisions in {s:.3} s, {cs:.3} CPU s");
    }
    (c / s, c / cs)
}

fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("numbers: N cpp rounds seed"))
        .collect();
    let arg = |i: usize, default: f64| a.get(i).copied().unwrap_or(default);
    let (n, cpp) = (arg(0, 1e6) as usize, arg(1, 10.0));
    let (rounds, seed) = (arg(2, 3.0) as usize, arg(3, 1.0) as u64);
    let model = Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
    let one = std::env::var("ONE").is_ok();
    let (mix, species) = if one {
        let mix = Mixture {
            masses: vec![1.0],
            diameters: vec![1.0],
            fractions: vec![1.0],
            laws: vec![model.clone()],
        };
        (mix, vec![0u8; n])
    } else {
        // m1/m2 = 8 with x1 = x2 = 1/2 and Σ x m = 1: m2 = 2/9, m1 = 16/9
        let mix = Mixture {
            masses: vec![16.0 / 9.0, 2.0 / 9.0],
            diameters: vec![2.0, 1.0],
            fractions: vec![0.5, 0.5],
            laws: vec![model.clone(); 3],
        };
        // spread evenly, as the Python engine assigns them: 0, 1, 0, 1, …
        let sp = (0..n).map(|p| (p % 2) as u8).collect();
        (mix, sp)
    };
    let mut mono = Dsmc::new(Config::new(n, model.clone(), seed)).unwrap();
    let mut cfg = Config::new(n, model, seed);
    cfg.mixture = Some(mix);
    let mut bin = Dsmc::with_species(cfg, species).unwrap();
    mono.advance(1.0, u64::MAX).unwrap();
    bin.advance(1.0, u64::MAX).unwrap();
    let (c0, k0) = (
        bin.collisions(),
        bin.observe(10, 5.0).unwrap().engine.candidates,
    );
    let (mut best_m, mut best_b) = (0.0f64, 0.0f64);
    // ONLY=mono or ONLY=mixture times one of the two (for perf stat; its ratio is then
    // meaningless), ONLY=none neither (the set-up alone)
    let only = std::env::var("ONLY").unwrap_or_default();
    let (do_m, do_b) = (
        only.is_empty() || only == "mono",
        only.is_empty() || only == "mixture",
    );
    for k in 0..rounds {
        let (rm, cm) = if do_m {
            stretch(&mut mono, cpp)
        } else {
            (1.0, 1.0)
        };
        let (rb, cb) = if do_b {
            stretch(&mut bin, cpp)
        } else {
            (1.0, 1.0)
        };
        best_m = best_m.max(rm);
        best_b = best_b.max(rb);
        println!(
            "round {k} mono {rm:.4e} mixture {rb:.4e} cpu_ratio {:.3} ratio {:.3}",
            cb / cm,
            rb / rm
        );
    }
    let k1 = bin.observe(10, 5.0).unwrap().engine.candidates;
    let mut h = crc32fast::Hasher::new();
    for p in bin.particles() {
        for x in p.v.iter().chain(&p.r) {
            h.update(&x.to_le_bytes());
        }
    }
    h.update(bin.species().unwrap());
    println!(
        "n {n} best mono {best_m:.4e} best mixture {best_b:.4e} mixture_over_monodisperse {:.3} \
         acceptance {:.3} state {:08x}",
        best_b / best_m,
        (bin.collisions() - c0) as f64 / (k1 - k0).max(1) as f64,
        h.finalize()
    );
}
