//! The DSMC engine's throughput harness for A/B comparisons, the Rust-only counterpart of
//! `granulargas bench dsmc`: a Maxwellian gas with the exact viscoelastic ε (δ = 0.1, fast
//! table), one warm-up collision per particle, then `cpp` collisions per particle timed, on
//! all cores (rayon's pool).
//!
//! `cargo run --release -p granulargas-core --example dsmc_quick -- [N] [cpp] [seed]`
//! (defaults 10⁶, 10, 1); `LAW=table` evaluates the same law through the table law
//! (`LawTable`, sampled from it, no breakpoints), `LAW=knots` through a table split at 32
//! breakpoints per octave of v on [10⁻⁴, 100] (as a tabulated law's points split it; see
//! [`granulargas_core::restitution::law_table::table_of`]). Prints the rate
//! (accepted collisions/s), the time of the set-up
//! and two digests: a CRC-32 of the final particle state and one of an observation (equal
//! digests: the same trajectory and the same observables, for checking that a change of the
//! engine leaves them bit-identical). The benchmark of record is `granulargas bench dsmc`.
use granulargas_core::dsmc::{Config, Dsmc};
use granulargas_core::restitution::law_table::table_of;
use granulargas_core::restitution::{End, Method, Model};
use std::time::Instant;

fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("numbers: N cpp seed"))
        .collect();
    let arg = |i: usize, default: f64| a.get(i).copied().unwrap_or(default);
    let (n, cpp, seed) = (arg(0, 1e6) as usize, arg(1, 10.0), arg(2, 1.0) as u64);
    let model = Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
    let model = match std::env::var("LAW").as_deref() {
        Ok("table") => table_of(&model, 0),
        Ok("knots") => table_of(&model, 32),
        _ => model,
    };
    let t0 = Instant::now();
    let mut d = Dsmc::new(Config::new(n, model, seed)).unwrap();
    d.advance(1.0, u64::MAX).unwrap();
    let init = t0.elapsed().as_secs_f64();
    let c0 = d.collisions();
    let t0 = Instant::now();
    let t = d.time() + cpp / d.u().sqrt();
    d.advance(t, u64::MAX).unwrap();
    let s = t0.elapsed().as_secs_f64();
    // the digest written out here, not `Dsmc::state_digest`: the harness must also build at
    // commits before the core had it (the A/B baseline of a change)
    let mut h = crc32fast::Hasher::new();
    for p in d.particles() {
        for x in p.v.iter().chain(&p.r) {
            h.update(&x.to_le_bytes());
        }
    }
    let state = h.finalize();
    let o = d.observe(100, 5.0).unwrap();
    let mut h = crc32fast::Hasher::new();
    let floats = [o.t, o.u, o.msd, o.epsilon_sum, o.energy_lost, o.energy];
    for x in floats.iter().chain(&o.c_moments).chain(&o.momentum) {
        h.update(&x.to_le_bytes());
    }
    for k in o
        .histogram
        .iter()
        .chain([&o.overflow, &o.collisions, &o.engine.candidates])
    {
        h.update(&k.to_le_bytes());
    }
    println!(
        "n {} rate {:.4e} init {:.2} s state {:08x} observation {:08x}",
        n,
        (d.collisions() - c0) as f64 / s,
        init,
        state,
        h.finalize()
    );
}
