//! The forcing of a driven gas, as the engines apply it: a Fokker–Planck operator on every
//! particle's velocity,
//!
//! ∂f/∂t |_drive = γ ∇_v·(v f) + (ξ0²/2) ∇_v² f,
//!
//! known by its two numbers only, the friction γ [1/τ_c(0)] and the noise ξ0²
//! [(T0/m)/τ_c(0)] (`granulargas.forcing` in Python: white noise is γ = 0, a Langevin bath
//! ξ0² = 2γT_b). The engines never see the drive's type.
//!
//! # The update
//! Over a time dt the process is the Ornstein–Uhlenbeck process, integrated exactly: each
//! component becomes v e^{−γdt} + σ N(0, 1) with σ² = ξ0² (1 − e^{−2γdt})/(2γ) (→ ξ0² dt as
//! γ → 0; `expm1` keeps the digits when γdt is small). A group of M particles that is kicked
//! together (a DSMC block, the whole EDMD gas) has the kicks' mean removed, so that its total
//! momentum is unchanged (to rounding) — and the kicks are multiplied by (M/(M − 1))^{1/2},
//! which the removal of the mean takes away again: the heating is exactly ξ0² per τ_c(0) per
//! component in expectation, ⟨(n_i − n̄)²⟩ = (M − 1)/M.

use crate::error::{Error, Result};
use crate::rng::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The largest friction and noise the engines take (far beyond any use; keeps every product
/// of the step finite).
pub const MAX_RATE: f64 = 1e100;

/// A forcing by its Fokker–Planck numbers (see the module docs); all zero: free cooling.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drive {
    /// γ, 1/τ_c(0): the drag −γv.
    pub friction: f64,
    /// ξ0², (T0/m)/τ_c(0): the growth of ⟨v_x²⟩ per unit time from the noise alone.
    pub noise: f64,
}

impl Drive {
    /// No forcing.
    pub const FREE: Drive = Drive {
        friction: 0.0,
        noise: 0.0,
    };

    /// Whether the drive does nothing.
    pub fn is_free(&self) -> bool {
        self.friction == 0.0 && self.noise == 0.0
    }

    /// Both numbers finite, >= 0 and at most [`MAX_RATE`].
    pub fn validate(&self) -> Result<()> {
        for (name, x) in [("friction", self.friction), ("noise", self.noise)] {
            if !(x.is_finite() && (0.0..=MAX_RATE).contains(&x)) {
                return Err(Error::InvalidParameter {
                    name,
                    value: x,
                    allowed: "finite, in [0, 1e100]",
                });
            }
        }
        Ok(())
    }

    /// (a, σ) of the exact update over `dt` >= 0: v ← a v + σ N(0, 1) per component, in
    /// (T0/m)^{1/2}.
    pub fn ou(&self, dt: f64) -> (f64, f64) {
        let g = self.friction;
        let a = (-g * dt).exp();
        let var = if g * dt == 0.0 {
            self.noise * dt
        } else {
            // (1 − e^{−2γdt})/(2γ) = −expm1(−2γdt)/(2γ): no cancellation for small γdt
            self.noise * (-(-2.0 * g * dt).exp_m1()) / (2.0 * g)
        };
        (a, var.sqrt())
    }

    /// The gross relative rate at which the drive alone changes u = T/T0 at the temperature
    /// `u`: ξ0²/u (the noise's growth) + 2γ (the friction's loss), in 1/τ_c(0). The engines
    /// bound (this rate) × (step) so that the splitting of collisions and drive stays accurate.
    pub fn relative_rate(&self, u: f64) -> f64 {
        self.noise / u + 2.0 * self.friction
    }
}

/// Apply the exact update v ← a v + c (n − n̄), c = σ (M/(M − 1))^{1/2}, to the M >= 2
/// velocities of a group (`velocity(item)` gives each one, in the unit in which σ is given),
/// with the Gaussian numbers n from `rng` (three per item, in the items' order). `moved(item,
/// dv)` is told each change of a velocity (first by a v + c n − v, then by −c n̄), e.g. to
/// correct positions. A group of one particle is left alone (it cannot be kicked without
/// changing its momentum). The group's momentum a Σv is kept to rounding.
pub fn kick<T>(
    items: &mut [T],
    a: f64,
    sigma: f64,
    rng: &mut Rng,
    velocity: impl Fn(&mut T) -> &mut [f64; 3],
    mut moved: impl FnMut(&mut T, [f64; 3]),
) {
    let m = items.len();
    if m < 2 {
        return;
    }
    let c = sigma * (m as f64 / (m as f64 - 1.0)).sqrt();
    let mut sum = [0.0f64; 3];
    for it in items.iter_mut() {
        let v = velocity(it);
        let mut dv = [0.0; 3];
        for k in 0..3 {
            let n: f64 = StandardNormal.sample(rng);
            sum[k] += n;
            let w = a * v[k] + c * n;
            dv[k] = w - v[k];
            v[k] = w;
        }
        moved(it, dv);
    }
    let mean = sum.map(|s| c * s / m as f64);
    let back = mean.map(|x| -x);
    for it in items.iter_mut() {
        let v = velocity(it);
        for k in 0..3 {
            v[k] -= mean[k];
        }
        moved(it, back);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn ou_coefficients_are_exact_and_continuous_at_zero_friction() {
        let white = Drive {
            friction: 0.0,
            noise: 0.3,
        };
        assert_eq!(white.ou(0.5), (1.0, (0.15f64).sqrt()));
        // γ → 0: σ² → ξ0² dt to relative O(γ dt)
        let slow = Drive {
            friction: 1e-12,
            noise: 0.3,
        };
        let (a, s) = slow.ou(0.5);
        assert!((a - 1.0).abs() < 1e-12 && (s * s / 0.15 - 1.0).abs() < 1e-11);
        let bath = Drive {
            friction: 2.0,
            noise: 2.0 * 2.0 * 1.5,
        };
        let (a, s) = bath.ou(0.25);
        assert_eq!(a, (-0.5f64).exp());
        let want = 6.0 * (1.0 - (-1.0f64).exp()) / 4.0;
        assert!((s * s / want - 1.0).abs() < 1e-15);
        // over a long time the bath holds its temperature: σ² → T_b = ξ0²/(2γ)
        let (a, s) = bath.ou(100.0);
        assert!(a < 1e-80 && (s * s - 1.5).abs() < 1e-14);
    }

    #[test]
    fn bad_drives_are_refused() {
        for (f, n) in [
            (-1.0, 0.0),
            (0.0, -1e-300),
            (f64::NAN, 0.0),
            (0.0, f64::INFINITY),
        ] {
            let d = Drive {
                friction: f,
                noise: n,
            };
            assert!(d.validate().is_err(), "{d:?}");
        }
        assert!(Drive::FREE.validate().is_ok() && Drive::FREE.is_free());
    }

    fn sum3(v: &[[f64; 3]]) -> [f64; 3] {
        let mut s = [0.0; 3];
        for x in v {
            for k in 0..3 {
                s[k] += x[k];
            }
        }
        s
    }

    #[test]
    fn one_kick_conserves_momentum_to_rounding() {
        let mut r = stream(3, 0, 0, 0);
        let m = 1000;
        let mut v: Vec<[f64; 3]> = (0..m)
            .map(|_| {
                [0, 1, 2].map(|_| {
                    let x: f64 = StandardNormal.sample(&mut r);
                    x
                })
            })
            .collect();
        let p0 = sum3(&v).map(|x| x / m as f64);
        for row in v.iter_mut() {
            for k in 0..3 {
                row[k] -= p0[k];
            }
        }
        let before = sum3(&v);
        let mut moved = [0.0; 3];
        kick(
            &mut v,
            0.9,
            0.7,
            &mut r,
            |x| x,
            |_, d| {
                for k in 0..3 {
                    moved[k] += d[k];
                }
            },
        );
        let after = sum3(&v);
        for k in 0..3 {
            // a Σv, to rounding of sums of O(1) terms
            assert!((after[k] - 0.9 * before[k]).abs() < 1e-11, "{after:?}");
            assert!((moved[k] - (after[k] - before[k])).abs() < 1e-10);
        }
    }

    #[test]
    fn one_step_has_the_mean_and_variance_of_the_exact_process() {
        // many groups of M = 4 particles, all at v = (1, −2, 0.5): after one update every
        // component has mean a v and variance σ² (the (M/(M−1))^{1/2} undoes the mean's removal)
        let drive = Drive {
            friction: 0.7,
            noise: 0.9,
        };
        let dt = 0.3;
        let (a, s) = drive.ou(dt);
        let v0 = [1.0, -2.0, 0.5];
        let groups = 200_000;
        let mut r = stream(11, 0, 0, 0);
        let (mut m1, mut m2) = ([0.0f64; 3], [0.0f64; 3]);
        for _ in 0..groups {
            let mut g = [v0; 4];
            kick(&mut g, a, s, &mut r, |x| x, |_, _| {});
            for x in g {
                for k in 0..3 {
                    m1[k] += x[k];
                    m2[k] += (x[k] - a * v0[k]).powi(2);
                }
            }
        }
        let n = 4.0 * groups as f64;
        for k in 0..3 {
            let mean = m1[k] / n;
            let var = m2[k] / n;
            // the group means are exact (a v0); the variance's sd is ≈ σ² (2/n)^{1/2}·(4/3)^{1/2}
            assert!((mean - a * v0[k]).abs() < 1e-12, "mean {mean}");
            let tol = 6.0 * s * s * (2.0 / n).sqrt() * 1.2;
            assert!((var - s * s).abs() < tol, "var {var} vs {}", s * s);
        }
    }
}
