//! ε as a direct function of the squared impact velocity w = v_imp², for one δ: what an
//! engine evaluates once per collision.
//!
//! Why a second table: through [`super::Table`] a collision pays w^{1/20} (to get √β) and a
//! Clenshaw recurrence, a chain of some 25 dependent floating-point operations that sits on
//! the critical path of every collision (the DSMC loop measured 40 % slower with it). Here the
//! panel is found from the bits of w (8 panels per binary octave: exponent and the top three
//! mantissa bits), the local variable is t = 16 (m − m_j) − 1 in [−1, 1) with m the mantissa
//! (exact), and a degree-8 polynomial is evaluated by Estrin's scheme (depth 4).
//!
//! Accuracy: ε(w) = ε(√δ w^{1/20}) is analytic away from w = 0; a panel of half-width h
//! around w_c has w_c/h >= 17, so the Chebyshev interpolant of degree 8 converges like
//! (17 + √288)^{-9} ≈ 6·10⁻¹⁴ relative to the variation of ε. Values come from the
//! shared [`super::Table`] (bound ≈ 1.5·10⁻¹³); [`WTable::max_error`] is measured against it
//! at build time, on points between the nodes, and checked in the tests.

use super::table::Table;

/// Polynomial degree per panel.
pub const DEGREE: usize = 8;
const PANELS_PER_OCTAVE: usize = 8;
/// Lowest covered octave: w >= 2^LOW_OCTAVE (below, the caller falls back).
const LOW_OCTAVE: i64 = -44;

/// ε(w) for a fixed δ on w in [2^LOW_OCTAVE, 2^high), in monomial coefficients of t.
#[derive(Debug, Clone)]
pub struct WTable {
    delta: f64,
    coef: Vec<[f64; DEGREE + 1]>,
    /// First panel index (biased-exponent and mantissa bits) covered.
    base: u64,
    max_error: f64,
}

/// Chebyshev nodes on [−1, 1] (of the first kind, x_k = cos(π (k + 1/2)/(DEGREE + 1))).
pub(crate) fn nodes() -> [f64; DEGREE + 1] {
    let mut x = [0.0; DEGREE + 1];
    for (k, xk) in x.iter_mut().enumerate() {
        *xk = (std::f64::consts::PI * (k as f64 + 0.5) / (DEGREE + 1) as f64).cos();
    }
    x
}

/// Monomial coefficients of the interpolating polynomial through (x_k, y_k) at the Chebyshev
/// nodes: Chebyshev coefficients by the discrete cosine sum, then T_n → t^n.
pub(crate) fn fit(y: &[f64; DEGREE + 1]) -> [f64; DEGREE + 1] {
    let n = DEGREE + 1;
    let mut c = [0.0; DEGREE + 1];
    for (j, cj) in c.iter_mut().enumerate() {
        let mut s = 0.0;
        for (k, yk) in y.iter().enumerate() {
            s += yk * (std::f64::consts::PI * j as f64 * (k as f64 + 0.5) / n as f64).cos();
        }
        *cj = 2.0 * s / n as f64;
    }
    c[0] *= 0.5;
    // T_0 = 1, T_1 = t, T_{n+1} = 2 t T_n − T_{n−1}, as monomial coefficient vectors
    let mut t_prev = [0.0; DEGREE + 1];
    let mut t_cur = [0.0; DEGREE + 1];
    t_prev[0] = 1.0;
    t_cur[1] = 1.0;
    let mut out = [0.0; DEGREE + 1];
    out[0] += c[0];
    for k in 0..=DEGREE {
        out[k] += c[1] * t_cur[k];
    }
    for cj in c.iter().skip(2) {
        let mut t_next = [0.0; DEGREE + 1];
        for k in 0..=DEGREE {
            t_next[k] = if k > 0 { 2.0 * t_cur[k - 1] } else { 0.0 } - t_prev[k];
        }
        for k in 0..=DEGREE {
            out[k] += cj * t_next[k];
        }
        t_prev = t_cur;
        t_cur = t_next;
    }
    out
}

/// The polynomial Σ c_k t^k by Estrin's scheme (depth 4).
#[inline]
pub(crate) fn estrin(c: &[f64; DEGREE + 1], t: f64) -> f64 {
    let t2 = t * t;
    let t4 = t2 * t2;
    let p01 = c[0] + c[1] * t;
    let p23 = c[2] + c[3] * t;
    let p45 = c[4] + c[5] * t;
    let p67 = c[6] + c[7] * t;
    let p03 = p01 + p23 * t2;
    let p47 = p45 + p67 * t2;
    p03 + (p47 + c[8] * t4) * t4
}

impl WTable {
    /// The table of ε(√δ w^{1/20}) from `table` (its end condition), for w up to where
    /// √β leaves the table's range (and at most 2^24).
    pub fn build(table: &Table, delta: f64) -> WTable {
        let s_max = table.beta_max().sqrt();
        let sd = delta.sqrt();
        // highest octave e with sd · (2^{e+1})^{1/20} <= s_max
        let high = if sd > 0.0 {
            ((20.0 * (s_max / sd).log2()).floor() as i64 - 1).min(24)
        } else {
            24
        };
        let high = high.max(LOW_OCTAVE);
        let x = nodes();
        let f = |w: f64| table.eval_sqrt(sd * w.powf(0.05));
        let mut coef = Vec::new();
        let mut max_error: f64 = 0.0;
        for e in LOW_OCTAVE..high {
            for j in 0..PANELS_PER_OCTAVE {
                let mc = 1.0 + (j as f64 + 0.5) / PANELS_PER_OCTAVE as f64;
                let w_of = |t: f64| 2f64.powi(e as i32) * (mc + t / (2 * PANELS_PER_OCTAVE) as f64);
                let mut y = [0.0; DEGREE + 1];
                for k in 0..=DEGREE {
                    y[k] = f(w_of(x[k]));
                }
                let c = fit(&y);
                for q in 0..16 {
                    let t = -1.0 + (q as f64 + 0.37) / 8.0;
                    max_error = max_error.max((estrin(&c, t) - f(w_of(t))).abs());
                }
                coef.push(c);
            }
        }
        WTable {
            delta,
            coef,
            base: (((LOW_OCTAVE + 1023) as u64) << 3),
            max_error,
        }
    }

    /// δ of the table.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Largest |table − source| seen at build time, on points between the nodes.
    pub fn max_error(&self) -> f64 {
        self.max_error
    }

    /// Range of w covered: [2^LOW_OCTAVE, w_max).
    pub fn w_range(&self) -> (f64, f64) {
        let octaves = (self.coef.len() / PANELS_PER_OCTAVE) as i32;
        (
            2f64.powi(LOW_OCTAVE as i32),
            2f64.powi(LOW_OCTAVE as i32 + octaves),
        )
    }

    /// ε(w), or None outside the covered range (the caller falls back to the slow path).
    #[inline]
    pub fn eval(&self, w: f64) -> Option<f64> {
        let bits = w.to_bits();
        // biased exponent and top three mantissa bits: the panel (negative w wraps far out)
        let p = (bits >> 49).wrapping_sub(self.base) as usize;
        let c = self.coef.get(p)?;
        // mantissa m in [1, 2); t = 16 (m − m_j) − 1 with m_j = 1 + j/8
        let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | 0x3ff0_0000_0000_0000);
        let j = (p & (PANELS_PER_OCTAVE - 1)) as f64;
        let t = 16.0 * (m - 1.0) - (2.0 * j + 1.0);
        Some(estrin(c, t).min(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::restitution::{integrate, End};

    #[test]
    fn wtable_matches_the_exact_epsilon() {
        for (end, delta) in [(End::Force, 0.1), (End::Overlap, 0.3), (End::Force, 1e-4)] {
            let t = Table::shared(end);
            let w = WTable::build(t, delta);
            assert!(w.max_error() < 5e-14, "{}", w.max_error());
            let (lo, hi) = w.w_range();
            assert!(lo < 1e-12 && hi > 100.0, "{lo} {hi}");
            let mut worst: f64 = 0.0;
            for k in 0..3000 {
                let u = 0.001 + 0.998 * ((k as f64) * 0.618_033_988_749_895).fract();
                let ww = lo * (hi / lo).powf(u);
                let exact = integrate(delta * ww.powf(0.1), end).unwrap().epsilon;
                worst = worst.max((w.eval(ww).unwrap() - exact).abs());
            }
            assert!(worst < t.error_bound() + 1e-13, "{end:?} {delta}: {worst}");
            assert!(w.eval(lo * 0.99).is_none());
            assert!(w.eval(hi * 1.01).is_none());
            assert!(w.eval(-1.0).is_none());
            assert!(w.eval(f64::NAN).is_none());
        }
    }
}
