//! Collision rules of eq. `directcoll` (paper, section 3), shared by the engines.
//!
//! For unit masses, a collision with unit vector e along the line of centres and relative
//! velocity g = v1 − v2 (approaching: g·e > 0) changes
//!
//!   v1' = v1 − (1 + ε)/2 (g·e) e,   v2' = v2 + (1 + ε)/2 (g·e) e,
//!
//! with ε = ε(|g·e|): momentum is conserved and the kinetic energy drops by
//! (1 − ε²)(m/4)(g·e)² exactly. Only the normal part g_n = (g·e) e of g enters, so the engines
//! work with g_n directly.
//!
//! [`Restitution`] is the engines' evaluator of ε: a [`Model`] with the velocity unit of the
//! engine's stored velocities folded into δ, and the exact ε read from the shared
//! [`Table`] in its own variable √β; a tabulated law ([`LawTable`]) with the unit's square as
//! one factor of w.

use crate::error::{Error, Result};
use crate::restitution::{self, End, LawTable, Method, Model, Table, WTable};
use std::sync::{Arc, OnceLock};

/// Tables of x^{1/20} = 2^{E/20} m^{1/20}, for [`Root20::eval`].
#[derive(Debug)]
pub struct Root20 {
    /// 2^{r/20}, r = 0 … 19.
    pow2: [f64; 20],
    /// m_k^{1/20} with m_k = 1 + k/64, k = 0 … 63.
    root: [f64; 64],
    /// 1/m_k.
    inv: [f64; 64],
}

impl Root20 {
    /// The shared tables (built once, with `powf`).
    pub fn shared() -> &'static Root20 {
        static R: OnceLock<Root20> = OnceLock::new();
        R.get_or_init(|| {
            let mut r = Root20 {
                pow2: [0.0; 20],
                root: [0.0; 64],
                inv: [0.0; 64],
            };
            for (i, p) in r.pow2.iter_mut().enumerate() {
                *p = 2f64.powf(i as f64 / 20.0);
            }
            for k in 0..64 {
                let mk = 1.0 + k as f64 / 64.0;
                r.root[k] = mk.powf(0.05);
                r.inv[k] = 1.0 / mk;
            }
            r
        })
    }

    /// x^{1/20} for x >= 0, to a relative 1e-15 (`powf` costs 3× more and dominated the
    /// DSMC collision; hand-written for that reason). x = 2^E m, m in [1, 2), E = 20q + r:
    /// x^{1/20} = 2^q 2^{r/20} m_k^{1/20} (1 + y)^{1/20} with m_k the 64th below m and
    /// y = m/m_k − 1 in [0, 1/64); the binomial series to y^7 leaves < 1e-17.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let bits = x.to_bits();
        let biased = (bits >> 52) as i64;
        if biased == 0 || biased >= 0x7ff {
            // zero, subnormal, inf, NaN, negative: the library function
            return x.powf(0.05);
        }
        let e = biased - 1023;
        let (q, r) = (e.div_euclid(20), e.rem_euclid(20) as usize);
        let k = ((bits >> 46) & 63) as usize;
        let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | 0x3ff0_0000_0000_0000);
        let y = m * self.inv[k] - 1.0;
        // binomial coefficients of (1 + y)^{1/20}
        const B: [f64; 8] = [
            1.0,
            0.05,
            0.05 * (0.05 - 1.0) / 2.0,
            0.05 * (0.05 - 1.0) * (0.05 - 2.0) / 6.0,
            0.05 * (0.05 - 1.0) * (0.05 - 2.0) * (0.05 - 3.0) / 24.0,
            0.05 * (0.05 - 1.0) * (0.05 - 2.0) * (0.05 - 3.0) * (0.05 - 4.0) / 120.0,
            0.05 * (0.05 - 1.0) * (0.05 - 2.0) * (0.05 - 3.0) * (0.05 - 4.0) * (0.05 - 5.0) / 720.0,
            0.05 * (0.05 - 1.0)
                * (0.05 - 2.0)
                * (0.05 - 3.0)
                * (0.05 - 4.0)
                * (0.05 - 5.0)
                * (0.05 - 6.0)
                / 5040.0,
        ];
        let y2 = y * y;
        let lo = B[0] + y * B[1] + y2 * (B[2] + y * B[3]);
        let hi = B[4] + y * B[5] + y2 * (B[6] + y * B[7]);
        let poly = lo + y2 * y2 * hi;
        let scale = f64::from_bits(((q + 1023) as u64) << 52);
        scale * self.pow2[r] * self.root[k] * poly
    }
}

/// The normal part g_n = (g·e) e of the relative velocity `g` for a direction e drawn with
/// density ∝ |ĝ·e| on the hemisphere around ĝ, from `w` uniform on the unit sphere.
///
/// Derivation: e = (ĝ + w)/|ĝ + w| has exactly that density (the direction from the origin to
/// a uniform point of the unit sphere centred at ĝ, which passes through the origin, has
/// density cos θ/π: Lambert's law). With |ĝ + w|² = 2(1 + ĝ·w) one gets
/// g·e = |g| |ĝ + w|/2, hence g_n = (g·e) e = (g + |g| w)/2, without a normalisation.
#[inline]
pub fn normal_part(g: [f64; 3], g_abs: f64, w: [f64; 3]) -> [f64; 3] {
    [
        0.5 * (g[0] + g_abs * w[0]),
        0.5 * (g[1] + g_abs * w[1]),
        0.5 * (g[2] + g_abs * w[2]),
    ]
}

/// Apply eq. `directcoll` with normal part `gn` = (g·e) e and restitution `epsilon`; returns
/// the change Δ = (1 + ε)/2 g_n (v1 −= Δ, v2 += Δ).
#[inline]
pub fn collide(v1: &mut [f64; 3], v2: &mut [f64; 3], gn: [f64; 3], epsilon: f64) -> [f64; 3] {
    let f = 0.5 * (1.0 + epsilon);
    let d = [f * gn[0], f * gn[1], f * gn[2]];
    for k in 0..3 {
        v1[k] -= d[k];
        v2[k] += d[k];
    }
    d
}

/// Kinetic energy lost in a collision of unit masses: (1 − ε²)(g·e)²/4.
#[inline]
pub fn energy_loss(epsilon: f64, v_imp_sq: f64) -> f64 {
    0.25 * (1.0 - epsilon * epsilon) * v_imp_sq
}

/// The engines' evaluator of ε(v_imp) for velocities stored in a unit `scale` times the
/// reduced unit (T0/m)^{1/2} of [`Model`]: β = δ (scale v)^{1/5} = δ_s v^{1/5}.
#[derive(Debug, Clone)]
pub enum Restitution {
    /// Constant ε.
    Constant(f64),
    /// Viscoelastic, the second-order series.
    Series {
        /// δ_s = δ scale^{1/5}.
        delta: f64,
    },
    /// Viscoelastic, the Padé approximant.
    Pade {
        /// δ_s.
        delta: f64,
    },
    /// Viscoelastic, the exact ε through the shared table (integrator beyond its range).
    Exact {
        /// δ_s.
        delta: f64,
        /// √δ_s: the table's variable is √β = √δ_s v^{1/10}.
        sqrt_delta: f64,
        /// The shared table.
        table: &'static Table,
        /// Its largest √β.
        s_max: f64,
        /// x^{1/20}.
        root: &'static Root20,
        /// ε(v_imp²) directly, the fast path ([`WTable`]).
        wtab: Arc<WTable>,
        /// End condition.
        end: End,
    },
    /// Any law through its table in w = v_imp² (reduced units).
    Table {
        /// The table (shared with the [`Model`]).
        table: Arc<LawTable>,
        /// scale²: w in reduced units = scale² × w in stored units (one multiplication; an
        /// exact one in the engines, whose scales are powers of two).
        scale2: f64,
    },
}

impl Restitution {
    /// The evaluator of `model` for stored velocities in units of `scale` (T0/m)^{1/2}.
    pub fn new(model: &Model, scale: f64) -> Restitution {
        match *model {
            Model::Constant { epsilon } => Restitution::Constant(epsilon),
            Model::Table(ref table) => Restitution::Table {
                table: table.clone(),
                scale2: scale * scale,
            },
            Model::Viscoelastic { delta, method, end } => {
                let d = delta * scale.powf(0.2);
                match method {
                    Method::Series => Restitution::Series { delta: d },
                    Method::Pade => Restitution::Pade { delta: d },
                    Method::Exact => {
                        let table = Table::shared(end);
                        Restitution::Exact {
                            delta: d,
                            sqrt_delta: d.sqrt(),
                            table,
                            s_max: table.beta_max().sqrt(),
                            root: Root20::shared(),
                            wtab: Arc::new(WTable::build(table, d)),
                            end,
                        }
                    }
                }
            }
        }
    }

    /// ε for a squared impact velocity `v_imp_sq` (stored units, >= 0). Errors where the
    /// [`Model`] would: β > [`restitution::BETA_LIMIT`], beyond the series' range, or
    /// outside a refusing table's range (the error names v_imp in reduced units).
    #[inline]
    pub fn epsilon_sq(&self, v_imp_sq: f64) -> Result<f64> {
        match *self {
            Restitution::Constant(e) => Ok(e),
            Restitution::Table { ref table, scale2 } => table.eval(scale2 * v_imp_sq),
            Restitution::Exact {
                delta,
                sqrt_delta,
                table,
                s_max,
                root,
                ref wtab,
                end,
            } => {
                if let Some(e) = wtab.eval(v_imp_sq) {
                    return Ok(e);
                }
                let s = sqrt_delta * root.eval(v_imp_sq);
                if s <= s_max {
                    Ok(table.eval_sqrt(s))
                } else {
                    Ok(restitution::integrate(delta * v_imp_sq.powf(0.1), end)?.epsilon)
                }
            }
            Restitution::Pade { delta } => Ok(restitution::pade(restitution::check_beta(
                delta * v_imp_sq.powf(0.1),
            )?)),
            Restitution::Series { delta } => {
                let beta = delta * v_imp_sq.powf(0.1);
                if beta > restitution::series_beta_max() {
                    return Err(Error::InvalidParameter {
                        name: "beta",
                        value: beta,
                        allowed: "[0, 5/(6 C1) ≈ 0.7226] for the series",
                    });
                }
                Ok(restitution::series(beta))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    #[test]
    fn collision_conserves_momentum_and_loses_the_stated_energy() {
        let mut r = rng::stream(3, 0, 0, 0);
        let model = Model::viscoelastic(0.3, Method::Exact, End::Force).unwrap();
        let ev = Restitution::new(&model, 1.0);
        for _ in 0..1000 {
            let mut v1 = rng::unit_vector(&mut r).map(|x| 3.0 * x * rng::uniform(&mut r));
            let mut v2 = rng::unit_vector(&mut r).map(|x| 2.0 * x);
            let (p0, e0) = (
                [v1[0] + v2[0], v1[1] + v2[1], v1[2] + v2[2]],
                0.5 * (dot(v1, v1) + dot(v2, v2)),
            );
            let g = [v1[0] - v2[0], v1[1] - v2[1], v1[2] - v2[2]];
            let gn = normal_part(g, dot(g, g).sqrt(), rng::unit_vector(&mut r));
            // g_n is the projection of g on its own direction, and g·ĝ_n >= 0 (approaching)
            let vi2 = dot(gn, gn);
            assert!((dot(g, gn) - vi2).abs() <= 1e-12 * (1.0 + dot(g, g)));
            let eps = ev.epsilon_sq(vi2).unwrap();
            let direct = model.epsilon(vi2.sqrt()).unwrap();
            assert!((eps - direct).abs() < 1e-14);
            collide(&mut v1, &mut v2, gn, eps);
            let p1 = [v1[0] + v2[0], v1[1] + v2[1], v1[2] + v2[2]];
            for k in 0..3 {
                assert!((p1[k] - p0[k]).abs() <= 4.0 * f64::EPSILON * 8.0);
            }
            let e1 = 0.5 * (dot(v1, v1) + dot(v2, v2));
            assert!((e0 - e1 - energy_loss(eps, vi2)).abs() < 1e-13 * e0.max(1.0));
        }
    }

    #[test]
    fn normal_part_has_the_collision_kernel_density() {
        // cos θ = ĝ·e has density 2 cos θ on [0, 1]: ⟨cos θ⟩ = 2/3, ⟨cos² θ⟩ = 1/2
        let mut r = rng::stream(4, 0, 0, 0);
        let g = [0.3, -1.2, 0.7];
        let ga = dot(g, g).sqrt();
        let n = 400_000;
        let (mut m1, mut m2) = (0.0, 0.0);
        for _ in 0..n {
            let gn = normal_part(g, ga, rng::unit_vector(&mut r));
            let c = dot(gn, gn).sqrt() / ga; // |g·e| / |g| = cos θ
            assert!(dot(g, gn) >= 0.0);
            m1 += c;
            m2 += c * c;
        }
        let nf = n as f64;
        // sd of the means: √(1/18)/√n ≈ 3.7e-4 and √(1/12)/√n ≈ 4.6e-4
        assert!((m1 / nf - 2.0 / 3.0).abs() < 2.5e-3, "{}", m1 / nf);
        assert!((m2 / nf - 0.5).abs() < 3e-3, "{}", m2 / nf);
    }

    #[test]
    fn evaluator_folds_the_velocity_unit_into_delta() {
        for method in [Method::Series, Method::Pade, Method::Exact] {
            let model = Model::viscoelastic(0.2, method, End::Force).unwrap();
            let scale = 0.125;
            let ev = Restitution::new(&model, scale);
            let v = 1.7;
            let a = ev.epsilon_sq(v * v).unwrap();
            let b = model.epsilon(scale * v).unwrap();
            assert!((a - b).abs() < 1e-13, "{method:?}: {a} {b}");
        }
        let series = Restitution::new(
            &Model::viscoelastic(0.5, Method::Series, End::Force).unwrap(),
            1.0,
        );
        assert!(series.epsilon_sq(100.0).is_err());
    }

    #[test]
    fn table_evaluator_sees_reduced_units() {
        let mut f = |v: &[f64]| Ok(v.iter().map(|&x| (x / 0.1).powf(-0.234).min(1.0)).collect());
        let t = LawTable::build(&mut f, &[0.1], 1e-3, 2.0, restitution::Outside::Refuse);
        let t = Arc::new(t.unwrap());
        let model = Model::Table(t.clone());
        for scale in [1.0, 0.125, 4.0] {
            let ev = Restitution::new(&model, scale);
            for v in [0.01, 0.05, 0.3] {
                // stored speed v is the reduced speed scale·v (scale² w: exact for 2^k)
                let a = ev.epsilon_sq(v * v).unwrap();
                assert_eq!(a, t.eval(scale * scale * v * v).unwrap());
                let b = model.epsilon(scale * v).unwrap();
                assert!((a - b).abs() <= t.max_error(), "{scale} {v}: {a} {b}");
            }
            // the refusal names the reduced impact speed, 3 (T0/m)^{1/2}
            let stored = 3.0 / scale;
            match ev.epsilon_sq(stored * stored) {
                Err(Error::OutOfRange {
                    name: "v_imp",
                    value,
                    ..
                }) => assert_eq!(value, 3.0),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn exact_evaluator_outside_the_v2_table_falls_back_correctly() {
        // Below the ε(v²) table (w < 2^-44), above it (√β beyond the √β table: the
        // integrator), and w = 0: each path against the exact integration of the collision.
        let model = Model::viscoelastic(0.3, Method::Exact, End::Force).unwrap();
        let ev = Restitution::new(&model, 1.0);
        let wtab = match &ev {
            Restitution::Exact { wtab, .. } => wtab.clone(),
            _ => unreachable!("an exact model gives the exact evaluator"),
        };
        let (lo, hi) = wtab.w_range();
        for w in [lo * 1e-6, hi * 4.0, hi * 1e6] {
            assert!(wtab.eval(w).is_none(), "{w} should be outside the table");
            let exact = restitution::integrate(0.3 * w.powf(0.1), End::Force)
                .unwrap()
                .epsilon;
            let a = ev.epsilon_sq(w).unwrap();
            assert!((a - exact).abs() < 2e-13, "w = {w}: {a} vs {exact}");
        }
        assert_eq!(ev.epsilon_sq(0.0).unwrap(), 1.0);
    }

    #[test]
    fn root20_matches_powf() {
        let root = Root20::shared();
        let mut r = rng::stream(5, 0, 0, 0);
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            let x = (60.0 * (rng::uniform(&mut r) - 0.5)).exp2() * (1.0 + rng::uniform(&mut r));
            let rel = (root.eval(x) / x.powf(0.05) - 1.0).abs();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-15, "{worst}");
        // Far from 1, powf(0.05) itself is off by ln(x) × 2.8e-18 (0.05 is not a binary
        // number): check y^20 = x instead (relative error 20 × that of y, plus rounding).
        for x in [
            1.0,
            2.0,
            0.5,
            1e-300,
            1e300,
            3.0 * f64::MIN_POSITIVE,
            7e-200,
        ] {
            let y = root.eval(x);
            assert!((y.powi(20) / x - 1.0).abs() < 3e-14, "{x}: {y}");
        }
        assert_eq!(root.eval(0.0), 0.0);
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
}
