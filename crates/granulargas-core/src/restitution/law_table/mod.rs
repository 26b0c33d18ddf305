//! Any restitution law ε(v_imp) as a direct function of w = v_imp², built once from the law's
//! values: the engines' per-collision path for a law given as values (a measured table, a
//! power law, a user's function) rather than in closed form. Reduced units throughout:
//! velocities in (T0/m)^{1/2}, as in [`super::Model`].
//!
//! # Layout
//! As in [`super::WTable`]: 8 panels per binary octave of w, found from the bits of w (its
//! biased exponent and the top three mantissa bits), and on each piece a polynomial of degree 8
//! through the values at its Chebyshev nodes, evaluated by Estrin's scheme. Unlike it, a panel
//! is split at every breakpoint w_k = v_k² inside it (the speeds where the law is not smooth:
//! the knots of a measured table, a yield velocity, the v_c of min(1, (v/v_c)^−p)) into
//! pieces, each with its own affine local variable t = (w − mid)·inv_half in [−1, 1], so that
//! no polynomial straddles a kink. Where the breakpoints are dense (a tabulated law's points),
//! the panels are finer: 2^b per octave, b from 3 to 7 the smallest that leaves at most one
//! breakpoint in every panel (b = 7 at most; a denser law has panels of several breakpoints).
//! The first piece of panel p is stored at index p, the further pieces of split panels after
//! all panels, each piece naming the next one of its panel (the last names itself, with upper
//! end +inf). An evaluation checks the range (two comparisons), takes the panel from the bits,
//! steps to the next piece while w >= the current piece's upper end (a branch that is always
//! predicted in a panel without a breakpoint; a selection instead of it measured slower, its
//! wait for the upper end costing more than the branch's mispredictions in split panels), and
//! evaluates the polynomial, clamped to [floor, 1] with floor the smallest value the law gave.
//! Measured against the built-in viscoelastic path (its ε(v²) table) on the DSMC harness, one
//! core: 0.99 of its rate for a law without breakpoints, 0.92 with 32 breakpoints per octave of
//! v (32 panels per octave of w); 8 panels per octave with two or three pieces each gave 0.88,
//! 128 panels 0.91 (docs/benchmarks-log.md).
//!
//! # Range
//! Covered: w in [v_min², v_max²] (default v in [2^−30, 2^10]). Below v_min every table holds
//! ε(v_min): a gas always has impacts slower than any v_min > 0, and a run needs a value for
//! them. Above v_max, as [`Outside`] says: [`Outside::Hold`] returns ε(v_max),
//! [`Outside::Refuse`] an error naming v_imp, its value and the range (a law known only up to
//! its fastest measured impact is not extrapolated to faster ones).
//!
//! # Error
//! [`LawTable::max_error`] is measured, not proven: twice the largest |table − law| at 16
//! check points per piece between the nodes (the 10 extrema of T_9, where the error of the
//! degree-8 interpolant is largest while its leading term dominates, the two at the ends moved
//! 10⁻⁶ inside the piece, and 6 more), evaluated through the table as an engine evaluates it,
//! plus a bound of the rounding of that evaluation at any other point. The factor 2 is a margin
//! for the maxima between the check points: in the tests the largest error at 2·10⁵ random
//! points was up to 1.3 times the largest at the check points (a kink not declared as a
//! breakpoint; the exact viscoelastic ε, itself a piecewise interpolant in √β). For a law that
//! is smooth between its breakpoints the bound is about 10⁻¹⁵; a kink that was not declared
//! shows as a large bound; a feature of the law narrower than the spacing of the check points
//! can escape it.

use super::wtable::{estrin, fit, nodes, DEGREE};
use crate::checkpoint::{Reader, Writer};
use crate::error::{number, Error, Result};

/// Panels per binary octave of w without dense breakpoints (the top three mantissa bits).
pub const PANELS_PER_OCTAVE: usize = 8;
/// The most panels per octave of w (the top seven mantissa bits), for dense breakpoints.
pub const MAX_PANELS_PER_OCTAVE: usize = 128;
/// The most pieces a table may have (the breakpoints of a law add one each).
pub const MAX_PIECES: usize = 1 << 21;
/// The largest Σ|c_k| a piece read from a file may have (a table's pieces have about 1): with
/// |t| <= 1 no evaluation overflows.
const COEF_SUM_LIMIT: f64 = 1048576.0;
const MIN_PANEL_BITS: u32 = 3;
const MAX_PANEL_BITS: u32 = 7;
/// Check points per piece of the a-posteriori error.
pub const CHECKS_PER_PIECE: usize = 16;
/// Default lowest covered impact speed, 2^−30 (T0/m)^{1/2}.
pub const DEFAULT_V_MIN: f64 = 9.313_225_746_154_785e-10;
/// Default highest covered impact speed, 2^10 (T0/m)^{1/2}.
pub const DEFAULT_V_MAX: f64 = 1024.0;
/// Smallest v_min allowed, 2^−480: every piece's width in w stays a normal number.
pub const V_MIN_LIMIT: f64 = 3.203_332_952_292_961_5e-145;
/// Largest v_max allowed, 2^480.
pub const V_MAX_LIMIT: f64 = 3.121_748_550_315_992_2e144;

/// What a [`LawTable`] does with an impact speed above its range [v_min, v_max] (below it,
/// every table holds ε(v_min)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outside {
    /// The law's value at the top end, ε(v_max).
    Hold,
    /// An error naming v_imp, its value and the range (a law known only up to its fastest
    /// measured impact).
    Refuse,
}

impl Outside {
    /// The name of the behaviour: "hold" or "refuse".
    pub fn name(self) -> &'static str {
        match self {
            Outside::Hold => "hold",
            Outside::Refuse => "refuse",
        }
    }
}

/// One piece: the polynomial Σ coef_k t^k in t = (w − mid)·inv_half, and where the panel
/// goes on (the fields an evaluation reads first, first). Two cache lines exactly (its index
/// a shift; measured faster than the 104 bytes it needs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct Piece {
    /// w at which the next piece of the panel begins; +inf: the panel's last piece.
    hi: f64,
    /// Index of the next piece of the panel; the panel's last piece names itself.
    next: u32,
    mid: f64,
    inv_half: f64,
    coef: [f64; DEGREE + 1],
}

/// ε(w), w = v_imp² in reduced units, of any law with 0 < ε <= 1, on [v_min², v_max²]
/// (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct LawTable {
    /// The first piece of panel p at index p, then the further pieces of split panels.
    pieces: Vec<Piece>,
    /// Bits of w below the panel index: 52 less the panel bits b (2^b panels per octave).
    shift: u32,
    /// Panel index (bits of w >> shift) of w_lo.
    base: u64,
    w_lo: f64,
    w_hi: f64,
    v_min: f64,
    v_max: f64,
    /// The law at v_min and at v_max (the values [`Outside::Hold`] holds).
    eps_lo: f64,
    eps_hi: f64,
    /// The smallest value the law gave: the interpolant is clamped to [floor, 1].
    floor: f64,
    outside: Outside,
    /// The breakpoints inside (v_min, v_max), speeds.
    breakpoints: Vec<f64>,
    max_error: f64,
}

/// Panel bits b (2^b panels per octave of w): the fewest, from 3 to 7, that leave at most one
/// of the breakpoints `cuts` (squared speeds, increasing) inside any panel (one on a panel's
/// first point does not split it); 7 if none does. Returns the shift 52 − b.
fn panel_shift(cuts: &[f64]) -> u32 {
    for bits in MIN_PANEL_BITS..MAX_PANEL_BITS {
        let shift = 52 - bits;
        let inside = |w: &f64| {
            let b = w.to_bits();
            (b >> shift, b & ((1u64 << shift) - 1) != 0)
        };
        // two in one panel split it twice unless the first is the panel's first point
        let crowded = cuts.windows(2).any(|c| {
            let ((p0, in0), (p1, _)) = (inside(&c[0]), inside(&c[1]));
            p0 == p1 && in0
        });
        if !crowded {
            return shift;
        }
    }
    52 - MAX_PANEL_BITS
}

/// Check points on [−1, 1]: the extrema cos(kπ/9) of T_9 (the ends at ±(1 − 10⁻⁶), inside
/// the piece, which does not evaluate at its upper end), and cos((q + 0.37)π/6), q = 0 … 5.
fn check_points() -> [f64; CHECKS_PER_PIECE] {
    let mut t = [0.0; CHECKS_PER_PIECE];
    let pi = std::f64::consts::PI;
    for (k, tk) in t.iter_mut().take(DEGREE + 2).enumerate() {
        *tk = (pi * k as f64 / (DEGREE + 1) as f64).cos();
    }
    t[0] = 1.0 - 1e-6;
    t[DEGREE + 1] = -1.0 + 1e-6;
    for q in 0..CHECKS_PER_PIECE - (DEGREE + 2) {
        t[DEGREE + 2 + q] = (pi * (q as f64 + 0.37) / 6.0).cos();
    }
    t
}

/// A bound of the rounding of [`estrin`] and of t for |t| <= 1: u (5 Σ|c_k| + 2 Σ k|c_k|)
/// with u = 2^−53 (each term passes through at most five roundings; t carries a relative
/// error of at most 2u, which moves the polynomial by at most 2u |t p'(t)|).
fn rounding_bound(c: &[f64; DEGREE + 1]) -> f64 {
    let u = 0.5 * f64::EPSILON;
    let (mut s, mut sk) = (0.0, 0.0);
    for (k, ck) in c.iter().enumerate() {
        s += ck.abs();
        sk += k as f64 * ck.abs();
    }
    u * (5.0 * s + 2.0 * sk)
}

/// v_min and v_max finite, 2^−480 <= v_min < v_max <= 2^480.
fn check_range(v_min: f64, v_max: f64) -> Result<()> {
    if !(v_min.is_finite() && (V_MIN_LIMIT..V_MAX_LIMIT).contains(&v_min)) {
        return Err(Error::InvalidParameter {
            name: "v_min",
            value: v_min,
            allowed: "[2^-480, 2^480) (reduced units, (T0/m)^{1/2})",
        });
    }
    if !(v_max.is_finite() && v_max > v_min && v_max <= V_MAX_LIMIT) {
        return Err(Error::OutOfRange {
            name: "v_max",
            value: v_max,
            allowed: format!("(v_min = {}, 2^480]", number(v_min)),
        });
    }
    Ok(())
}

/// Breakpoints finite, > 0 and strictly increasing.
fn check_breakpoints(b: &[f64]) -> Result<()> {
    for (k, &v) in b.iter().enumerate() {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::InvalidParameter {
                name: "breakpoints",
                value: v,
                allowed: "finite speeds > 0, strictly increasing",
            });
        }
        if k > 0 && v <= b[k - 1] {
            return Err(Error::InvalidParameter {
                name: "breakpoints",
                value: v,
                allowed: "strictly increasing (each > the one before)",
            });
        }
    }
    Ok(())
}

/// A value of the law: finite and in (0, 1], else the error naming the speed and the value.
fn check_value(v: f64, e: f64) -> Result<()> {
    if e.is_finite() && e > 0.0 && e <= 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidLaw(format!(
            "epsilon(v = {}) = {}: a restitution coefficient must lie in (0, 1]",
            number(v),
            number(e)
        )))
    }
}

impl LawTable {
    /// The table of the law `source` on impact speeds [`v_min`, `v_max`] (reduced units),
    /// split at `breakpoints` (speeds, finite, > 0, strictly increasing; those outside
    /// (v_min, v_max) are ignored), with `outside` beyond the range.
    ///
    /// `source` is called once, with every speed the table needs (v_min, v_max, the nodes and
    /// the check points: 2 + 25 per piece, about 16 000 for the default range), and must
    /// return as many values of ε, each finite and in (0, 1]; its speeds all lie in
    /// [v_min, v_max]. An error of the source is returned as it is.
    pub fn build(
        source: &mut dyn FnMut(&[f64]) -> Result<Vec<f64>>,
        breakpoints: &[f64],
        v_min: f64,
        v_max: f64,
        outside: Outside,
    ) -> Result<LawTable> {
        check_range(v_min, v_max)?;
        check_breakpoints(breakpoints)?;
        let (w_lo, w_hi) = (v_min * v_min, v_max * v_max);
        let inside: Vec<f64> = breakpoints
            .iter()
            .copied()
            .filter(|&v| v > v_min && v < v_max)
            .collect();
        let mut cuts: Vec<f64> = inside
            .iter()
            .map(|v| v * v)
            .filter(|&w| w > w_lo && w < w_hi)
            .collect();
        cuts.dedup();
        let shift = panel_shift(&cuts);
        let base = w_lo.to_bits() >> shift;
        let n_panels = ((w_hi.to_bits() >> shift) - base + 1) as usize;
        if n_panels + cuts.len() > MAX_PIECES {
            return Err(Error::InvalidParameter {
                name: "breakpoints",
                value: cuts.len() as f64,
                allowed: "at most 2^21 pieces in all (fewer breakpoints, or a narrower range)",
            });
        }
        // the pieces (panel, a, b) in order of w; a == b only for a last panel that starts
        // at w_hi itself
        let mut spans: Vec<(usize, f64, f64)> = Vec::with_capacity(n_panels + cuts.len());
        let mut ci = 0;
        for p in 0..n_panels {
            let start = f64::from_bits((base + p as u64) << shift).max(w_lo);
            let end = f64::from_bits((base + p as u64 + 1) << shift).min(w_hi);
            let mut a = start;
            while ci < cuts.len() && cuts[ci] < end {
                if cuts[ci] > a {
                    spans.push((p, a, cuts[ci]));
                    a = cuts[ci];
                }
                ci += 1;
            }
            spans.push((p, a, end));
        }
        let x = nodes();
        let tq = check_points();
        let geom = |a: f64, b: f64| (a + 0.5 * (b - a), 0.5 * (b - a));
        let w_at = |a: f64, b: f64, t: f64| {
            let (mid, half) = geom(a, b);
            (mid + half * t).clamp(a, b)
        };
        let per = DEGREE + 1 + CHECKS_PER_PIECE;
        let mut speeds = Vec::with_capacity(2 + spans.len() * per);
        speeds.push(v_min);
        speeds.push(v_max);
        for &(_, a, b) in &spans {
            if b > a {
                for &t in x.iter().chain(tq.iter()) {
                    speeds.push(w_at(a, b, t).sqrt().clamp(v_min, v_max));
                }
            }
        }
        let values = source(&speeds)?;
        if values.len() != speeds.len() {
            return Err(Error::InvalidLaw(format!(
                "the restitution law gave {} values for {} speeds",
                values.len(),
                speeds.len()
            )));
        }
        for (&v, &e) in speeds.iter().zip(&values) {
            check_value(v, e)?;
        }
        let (eps_lo, eps_hi) = (values[0], values[1]);
        let floor = values.iter().copied().fold(1.0, f64::min);
        // storage index of each span: a panel's first at the panel's index, the rest after
        // all panels, in order
        let mut index = Vec::with_capacity(spans.len());
        let mut extra = n_panels;
        for (k, &(p, _, _)) in spans.iter().enumerate() {
            if k == 0 || spans[k - 1].0 != p {
                index.push(p);
            } else {
                index.push(extra);
                extra += 1;
            }
        }
        let blank = Piece {
            hi: f64::INFINITY,
            next: 0,
            mid: 0.0,
            inv_half: 0.0,
            coef: [0.0; DEGREE + 1],
        };
        let mut pieces = vec![blank; spans.len()];
        let mut checks = Vec::with_capacity(spans.len());
        let mut offset = 2;
        let mut rounding: f64 = 0.0;
        for (k, &(p, a, b)) in spans.iter().enumerate() {
            let last = k + 1 == spans.len() || spans[k + 1].0 != p;
            let piece = &mut pieces[index[k]];
            piece.next = index[k] as u32;
            if !last {
                piece.hi = b;
                piece.next = index[k + 1] as u32;
            }
            if b > a {
                let (mid, half) = geom(a, b);
                let mut y = [0.0; DEGREE + 1];
                y.copy_from_slice(&values[offset..offset + DEGREE + 1]);
                piece.coef = fit(&y);
                piece.mid = mid;
                piece.inv_half = 1.0 / half;
                rounding = rounding.max(rounding_bound(&piece.coef));
                checks.push((a, b, offset + DEGREE + 1));
                offset += per;
            } else {
                // the single point w_hi
                piece.coef[0] = eps_hi;
                piece.mid = w_hi;
            }
        }
        let mut table = LawTable {
            pieces,
            shift,
            base,
            w_lo,
            w_hi,
            v_min,
            v_max,
            eps_lo,
            eps_hi,
            floor,
            outside,
            breakpoints: inside,
            max_error: 0.0,
        };
        let mut measured: f64 = 0.0;
        for (a, b, off) in checks {
            for (q, &t) in tq.iter().enumerate() {
                let e = table.eval(w_at(a, b, t))?;
                measured = measured.max((e - values[off + q]).abs());
            }
        }
        table.max_error = 2.0 * measured + rounding;
        Ok(table)
    }

    /// ε at w = v_imp² (reduced units; see the module documentation for the range).
    /// Always inlined: an engine's collision is its caller, and a call returns the result
    /// through memory.
    #[inline(always)]
    pub fn eval(&self, w: f64) -> Result<f64> {
        if w >= self.w_lo && w <= self.w_hi {
            let p = ((w.to_bits() >> self.shift) - self.base) as usize;
            let mut c = &self.pieces[p];
            while w >= c.hi {
                c = &self.pieces[c.next as usize];
            }
            let t = (w - c.mid) * c.inv_half;
            let e = estrin(&c.coef, t);
            // finite coefficients and t: no NaN to handle, a plain clamp
            let e = if e < self.floor { self.floor } else { e };
            Ok(if e > 1.0 { 1.0 } else { e })
        } else {
            self.beyond(w)
        }
    }

    /// ε at a w outside [w_lo, w_hi] (or NaN).
    #[cold]
    #[inline(never)]
    fn beyond(&self, w: f64) -> Result<f64> {
        if w >= 0.0 && (self.outside == Outside::Hold || w < self.w_lo) {
            return Ok(if w < self.w_lo {
                self.eps_lo
            } else {
                self.eps_hi
            });
        }
        Err(Error::OutOfRange {
            name: "v_imp",
            value: w.sqrt(),
            allowed: match self.outside {
                Outside::Hold => ">= 0".to_string(),
                Outside::Refuse => format!(
                    "[0, {}] (T0/m)^(1/2): this restitution law's table ends at {} and \
                     refuses faster impacts",
                    number(self.v_max),
                    number(self.v_max)
                ),
            },
        })
    }

    /// The error bound: twice the largest |table − law| measured at build time at the check
    /// points, plus a bound of the rounding of an evaluation (see the module documentation:
    /// measured, not proven).
    pub fn max_error(&self) -> f64 {
        self.max_error
    }

    /// The covered impact speeds [v_min, v_max], reduced units.
    pub fn v_range(&self) -> (f64, f64) {
        (self.v_min, self.v_max)
    }

    /// What happens outside the range.
    pub fn outside(&self) -> Outside {
        self.outside
    }

    /// The law's values at v_min and v_max (what [`Outside::Hold`] holds).
    pub fn end_values(&self) -> (f64, f64) {
        (self.eps_lo, self.eps_hi)
    }

    /// The breakpoints inside (v_min, v_max), speeds.
    pub fn breakpoints(&self) -> &[f64] {
        &self.breakpoints
    }

    /// Number of pieces (polynomials).
    pub fn pieces(&self) -> usize {
        self.pieces.len()
    }

    /// Number of bit panels (from v_min² to v_max², [`LawTable::panels_per_octave`] per
    /// octave of w).
    pub fn panels(&self) -> usize {
        ((self.w_hi.to_bits() >> self.shift) - self.base + 1) as usize
    }

    /// Panels per binary octave of w: 8, or up to 128 where the breakpoints are dense.
    pub fn panels_per_octave(&self) -> usize {
        1 << (52 - self.shift)
    }

    /// Append the table to a checkpoint payload: v_min, v_max (f64), the panels per octave
    /// of w as log2 (u8), outside (u8: 0 hold, 1 refuse), ε(v_min), ε(v_max), floor,
    /// max_error (f64), the breakpoints (count u64, speeds f64), the pieces (count u64; each
    /// coef_0 … coef_8, mid, inv_half, hi: 12 f64) and each piece's next piece (u32; the last
    /// piece of a panel its own index). Everything that fixes an evaluation, bit for bit.
    pub fn write(&self, w: &mut Writer) {
        w.f64(self.v_min);
        w.f64(self.v_max);
        w.u8((52 - self.shift) as u8);
        w.u8(match self.outside {
            Outside::Hold => 0,
            Outside::Refuse => 1,
        });
        for x in [self.eps_lo, self.eps_hi, self.floor, self.max_error] {
            w.f64(x);
        }
        w.u64(self.breakpoints.len() as u64);
        w.f64s(&self.breakpoints);
        w.u64(self.pieces.len() as u64);
        for p in &self.pieces {
            w.f64s(&p.coef);
            w.f64s(&[p.mid, p.inv_half, p.hi]);
        }
        let next: Vec<u32> = self.pieces.iter().map(|p| p.next).collect();
        w.u32s(&next);
    }

    /// Read a table written by [`LawTable::write`], checked: a file can hold only a table
    /// that evaluates without fault (every step of an evaluation stays inside the arrays and
    /// ends; the values are clamped to (0, 1]).
    pub fn read(r: &mut Reader) -> Result<LawTable> {
        let bad = |m: &str| Error::Checkpoint(format!("restitution table: {m}"));
        let v_min = r.f64()?;
        let v_max = r.f64()?;
        check_range(v_min, v_max).map_err(|e| bad(&e.to_string()))?;
        let bits = r.u8()? as u32;
        if !(MIN_PANEL_BITS..=MAX_PANEL_BITS).contains(&bits) {
            return Err(bad("panels per octave out of range"));
        }
        let shift = 52 - bits;
        let outside = match r.u8()? {
            0 => Outside::Hold,
            1 => Outside::Refuse,
            _ => return Err(bad("unknown outside code")),
        };
        let (eps_lo, eps_hi, floor, max_error) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
        for e in [eps_lo, eps_hi, floor] {
            check_value(v_min, e).map_err(|_| bad("an end value or the floor outside (0, 1]"))?;
        }
        if !(max_error.is_finite() && max_error >= 0.0) {
            return Err(bad("invalid error bound"));
        }
        let nb = usize::try_from(r.u64()?).map_err(|_| bad("breakpoint count"))?;
        let breakpoints = r.f64s(nb)?;
        check_breakpoints(&breakpoints).map_err(|e| bad(&e.to_string()))?;
        let np = usize::try_from(r.u64()?).map_err(|_| bad("piece count"))?;
        if np > MAX_PIECES {
            return Err(bad("too many pieces"));
        }
        let raw = r.f64s(np * 12)?;
        let next = r.u32s(np)?;
        let (w_lo, w_hi) = (v_min * v_min, v_max * v_max);
        let base = w_lo.to_bits() >> shift;
        let n_panels = ((w_hi.to_bits() >> shift) - base + 1) as usize;
        if np < n_panels {
            return Err(bad("fewer pieces than panels"));
        }
        let mut pieces = Vec::with_capacity(np);
        for (k, c) in raw.chunks_exact(12).enumerate() {
            let mut coef = [0.0; DEGREE + 1];
            coef.copy_from_slice(&c[..DEGREE + 1]);
            let (mid, inv_half, hi) = (c[9], c[10], c[11]);
            if !(coef.iter().all(|x| x.is_finite())
                && mid.is_finite()
                && inv_half.is_finite()
                && inv_half >= 0.0
                && !hi.is_nan())
            {
                return Err(bad("a non-finite coefficient"));
            }
            // a chain of pieces moves to higher indices among the further pieces and ends
            // at a piece with hi = +inf, which names itself
            let nk = next[k] as usize;
            let ends = hi == f64::INFINITY;
            let onward = nk > k.max(n_panels - 1) && nk < np;
            if (ends && nk != k) || (!ends && !onward) {
                return Err(bad("a broken chain of pieces"));
            }
            if coef.iter().map(|c| c.abs()).sum::<f64>() > COEF_SUM_LIMIT {
                return Err(bad("a polynomial too large for ε"));
            }
            pieces.push(Piece {
                hi,
                next: nk as u32,
                mid,
                inv_half,
                coef,
            });
        }
        // every piece an evaluation reaches covers its part of the panel with |t| <= 1 (to
        // rounding; <= 2 for a piece a few units of the last place wide, whose midpoint rounds
        // to an end): with finite coefficients of bounded sum no evaluation overflows
        for p in 0..n_panels {
            let start = f64::from_bits((base + p as u64) << shift).max(w_lo);
            let end = f64::from_bits((base + p as u64 + 1) << shift).min(w_hi);
            let (mut k, mut a, mut steps) = (p, start, 0);
            loop {
                let c = &pieces[k];
                let b = if c.hi.is_finite() { c.hi } else { end };
                let t = |w: f64| ((w - c.mid) * c.inv_half).abs();
                if !(a <= b && b <= end && t(a) <= 2.0 && t(b) <= 2.0) {
                    return Err(bad("a piece that does not cover its part of the panel"));
                }
                if c.hi.is_infinite() {
                    break;
                }
                steps += 1;
                if steps > np {
                    return Err(bad("a broken chain of pieces"));
                }
                (k, a) = (c.next as usize, b);
            }
        }
        Ok(LawTable {
            pieces,
            shift,
            base,
            w_lo,
            w_hi,
            v_min,
            v_max,
            eps_lo,
            eps_hi,
            floor,
            outside,
            breakpoints,
            max_error,
        })
    }
}

/// `model` as a table law on the default range (for A/B comparisons of the two paths on one
/// law: the examples `dsmc_quick` and `edmd_quick`): sampled from `model` itself, split at
/// `per_octave` log-spaced breakpoints per octave of v on [10⁻⁴, 100] (0: none), as the
/// points of a tabulated law split its table.
pub fn table_of(model: &super::Model, per_octave: usize) -> super::Model {
    let n = (per_octave as f64 * (1e6f64).log2()).ceil() as usize;
    let breakpoints: Vec<f64> = (0..=n)
        .filter(|_| per_octave > 0)
        .map(|k| 1e-4 * 1e6f64.powf(k as f64 / n.max(1) as f64))
        .collect();
    let mut source = |v: &[f64]| v.iter().map(|&x| model.epsilon(x)).collect();
    let t = LawTable::build(
        &mut source,
        &breakpoints,
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    )
    .expect("a viscoelastic law is a restitution coefficient on the default range");
    super::Model::Table(std::sync::Arc::new(t))
}

#[cfg(test)]
mod tests;
