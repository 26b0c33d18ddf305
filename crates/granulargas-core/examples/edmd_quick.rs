//! The EDMD engine's throughput harness behind the A/B comparisons of docs/benchmarks.md:
//! an equilibrated gas at φ = 0.1, then `cpp` collisions per particle timed, on one core.
//!
//! `cargo run --release -p granulargas-core --example edmd_quick -- N cpp seed [cell]
//! [equilibration]`; `EPS=0.9` for constant ε instead of elastic spheres; `LAW=visco` for
//! viscoelastic spheres (δ = 0.1, exact ε), `LAW=table` for that law through the table law
//! (`LawTable`, sampled from it, no breakpoints), `LAW=knots` through a table split at 32
//! breakpoints per octave of v on [10⁻⁴, 100]. Prints the rate
//! (collisions/s), the events per collision, the time of the set-up and a digest of the
//! final positions (equal digests: the same trajectory, for checking that a change of the
//! engine leaves it bit-identical). The benchmark of record is `granulargas bench edmd`.
use granulargas_core::edmd::{Config, Edmd};
use granulargas_core::restitution::law_table::table_of;
use granulargas_core::restitution::{End, Method, Model};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a
        .get(1)
        .map_or(97556, |s| s.parse::<f64>().unwrap() as usize);
    let cpp: f64 = a.get(2).map_or(20.0, |s| s.parse().unwrap());
    let seed: u64 = a.get(3).map_or(1, |s| s.parse().unwrap());
    let eps: f64 = std::env::var("EPS").map_or(1.0, |s| s.parse().unwrap());
    let visco = || Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
    let model = match std::env::var("LAW").as_deref() {
        Ok("visco") => visco(),
        Ok("table") => table_of(&visco(), 0),
        Ok("knots") => table_of(&visco(), 32),
        _ => Model::constant(eps).unwrap(),
    };
    let mut cfg = Config::new(n, 0.1, model, seed);
    if let Some(c) = a.get(4) {
        cfg.cell = c.parse().unwrap();
    }
    if let Some(c) = a.get(5) {
        cfg.equilibration = c.parse().unwrap();
    }
    let t0 = Instant::now();
    let mut e = Edmd::new(cfg).unwrap();
    let init = t0.elapsed().as_secs_f64();
    let c0 = e.collisions();
    let ev0 = e.events();
    let target = c0 as f64 + cpp * n as f64 / 2.0;
    let t0 = Instant::now();
    while (e.collisions() as f64) < target {
        let rem = 2.0 * (target - e.collisions() as f64) / n as f64;
        let t = e.time() + rem.max(1e-3) / e.u().max(1e-300).sqrt();
        e.advance(t, u64::MAX).unwrap();
    }
    let s = t0.elapsed().as_secs_f64();
    let c = (e.collisions() - c0) as f64;
    eprintln!("syncs {} u {:.4}", e.syncs(), e.u());
    println!(
        "n {} rate {:.4e} ev/coll {:.3} init {:.2} s digest-ish {:.12e}",
        n,
        c / s,
        (e.events() - ev0) as f64 / c,
        init,
        e.positions().iter().map(|r| r[0]).sum::<f64>()
    );
}
