//! Random-number streams keyed by (seed, step, stream), as in HOOMD-blue: every block of every
//! DSMC step (and every chunk of an initial state) draws from its own generator, derived from
//! the key alone. A run is then fully determined by its seed, whatever the thread count or the
//! order in which rayon schedules the blocks, and a resumed run needs no generator state.
//!
//! The generator is Xoshiro256++ (rand_xoshiro); its 256-bit state is filled by SplitMix64
//! from a 64-bit hash of the key (the standard seeding of the xoshiro family).

use rand_core::{RngCore, SeedableRng};
pub use rand_xoshiro::Xoshiro256PlusPlus as Rng;

/// Domain separators: keys of different purposes never coincide.
pub mod purpose {
    /// Collisions of one block in one step.
    pub const BLOCK: u64 = 1;
    /// The chunk permutation of one step.
    pub const SHUFFLE: u64 = 2;
    /// The initial velocities of one chunk.
    pub const INIT: u64 = 3;
    /// The vacant sites of an EDMD initial lattice.
    pub const LATTICE: u64 = 4;
    /// The velocities that melt an EDMD initial lattice.
    pub const MELT: u64 = 5;
    /// The forcing's kicks of one block (DSMC) or of one kick (EDMD).
    pub const DRIVE: u64 = 6;
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of stream (`seed`, `purpose`, `step`, `index`).
pub fn stream(seed: u64, purpose: u64, step: u64, index: u64) -> Rng {
    let key = mix(mix(mix(mix(seed) ^ purpose) ^ step) ^ index);
    Rng::seed_from_u64(key)
}

/// Uniform in [0, 1) with 53 random bits.
#[inline]
pub fn uniform(rng: &mut Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform integer in [0, n), n >= 1, without bias (Lemire, ACM TOMS 2019: multiply and reject
/// the few values that would make the low part uneven).
#[inline]
pub fn below(rng: &mut Rng, n: u32) -> u32 {
    let mut m = rng.next_u32() as u64 * n as u64;
    if (m as u32) < n {
        let threshold = n.wrapping_neg() % n;
        while (m as u32) < threshold {
            m = rng.next_u32() as u64 * n as u64;
        }
    }
    (m >> 32) as u32
}

/// Two distinct uniform indices in [0, n), n >= 2, from one 64-bit draw where possible
/// (each half by Lemire's method, redrawn on rejection).
#[inline]
pub fn pair(rng: &mut Rng, n: u32) -> (u32, u32) {
    let x = rng.next_u64();
    let mut mi = (x >> 32) * n as u64;
    let mut mj = (x & 0xffff_ffff) * (n - 1) as u64;
    if (mi as u32) < n {
        let threshold = n.wrapping_neg() % n;
        while (mi as u32) < threshold {
            mi = rng.next_u32() as u64 * n as u64;
        }
    }
    if (mj as u32) < n - 1 {
        let threshold = (n - 1).wrapping_neg() % (n - 1);
        while (mj as u32) < threshold {
            mj = rng.next_u32() as u64 * (n - 1) as u64;
        }
    }
    let i = (mi >> 32) as u32;
    let j = (mj >> 32) as u32;
    (i, j + u32::from(j >= i))
}

/// A point uniform on the unit sphere (Marsaglia 1972: one square root, no trigonometry).
#[inline]
pub fn unit_vector(rng: &mut Rng) -> [f64; 3] {
    loop {
        let x = 2.0 * uniform(rng) - 1.0;
        let y = 2.0 * uniform(rng) - 1.0;
        let s = x * x + y * y;
        if s < 1.0 {
            let f = 2.0 * (1.0 - s).sqrt();
            return [x * f, y * f, 1.0 - 2.0 * s];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| stream(7, 1, 2, 3).next_u64()).collect();
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(stream(7, 1, 2, 3).next_u64(), stream(7, 1, 2, 4).next_u64());
        assert_ne!(stream(7, 1, 2, 3).next_u64(), stream(7, 1, 3, 3).next_u64());
        assert_ne!(stream(7, 1, 2, 3).next_u64(), stream(8, 1, 2, 3).next_u64());
    }

    #[test]
    fn below_is_uniform() {
        let mut rng = stream(1, 0, 0, 0);
        let n = 7u32;
        let mut counts = [0u32; 7];
        let draws = 700_000;
        for _ in 0..draws {
            counts[below(&mut rng, n) as usize] += 1;
        }
        // each count is binomial(700000, 1/7): sd ≈ 293; 6 sd is a failure
        for c in counts {
            assert!((c as f64 - 100_000.0).abs() < 6.0 * 293.0, "{counts:?}");
        }
    }

    #[test]
    fn pairs_are_uniform_and_distinct() {
        let mut rng = stream(9, 0, 0, 0);
        let n = 5u32;
        let mut counts = [[0u32; 5]; 5];
        for _ in 0..400_000 {
            let (i, j) = pair(&mut rng, n);
            assert_ne!(i, j);
            counts[i as usize][j as usize] += 1;
        }
        // 20 ordered pairs, 20 000 expected each, sd ≈ 138
        for (i, row) in counts.iter().enumerate() {
            for (j, &c) in row.iter().enumerate() {
                if i != j {
                    assert!((c as f64 - 20_000.0).abs() < 6.0 * 138.0, "{counts:?}");
                }
            }
        }
    }

    #[test]
    fn unit_vectors_are_isotropic() {
        let mut rng = stream(2, 0, 0, 0);
        let n = 200_000;
        let (mut mz, mut mz2, mut mx) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let w = unit_vector(&mut rng);
            let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            assert!((norm - 1.0).abs() < 1e-15);
            mz += w[2];
            mz2 += w[2] * w[2];
            mx += w[0];
        }
        let nf = n as f64;
        // ⟨z⟩ = ⟨x⟩ = 0 (sd 1/√(3n) ≈ 1.3e-3), ⟨z²⟩ = 1/3 (sd ≈ 6.7e-4)
        assert!((mz / nf).abs() < 6e-3 && (mx / nf).abs() < 6e-3);
        assert!((mz2 / nf - 1.0 / 3.0).abs() < 4e-3);
    }
}
