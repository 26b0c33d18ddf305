//! The unit tests of the law table ([`super::LawTable`]): its error against the law within the
//! measured bound, breakpoints and the panels they refine, the range and what lies outside it,
//! the errors that name a bad law, and the checkpoint form.

use super::*;
use crate::restitution::{End, Method, Model};
use crate::rng;

/// A source from a scalar law.
fn source(f: impl Fn(f64) -> f64) -> impl FnMut(&[f64]) -> Result<Vec<f64>> {
    move |v: &[f64]| Ok(v.iter().map(|&x| f(x)).collect())
}

fn smooth(v: f64) -> f64 {
    1.0 - 0.1 * v.sqrt() / (1.0 + v)
}

fn power(v: f64) -> f64 {
    (v / 0.1).powf(-0.234).min(1.0)
}

/// The largest |table − law| at `n` speeds log-uniform on [v_min, v_max], drawn at random.
fn worst(t: &LawTable, f: impl Fn(f64) -> f64, n: usize, seed: u64) -> f64 {
    let (lo, hi) = t.v_range();
    let mut r = rng::stream(seed, 0, 0, 0);
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        let v = lo * (hi / lo).powf(rng::uniform(&mut r));
        let w = v * v;
        // the law at the speed whose square the table sees
        worst = worst.max((t.eval(w).unwrap() - f(w.sqrt())).abs());
    }
    worst
}

#[test]
fn smooth_and_kinked_laws_within_their_measured_bound() {
    let smooth_t = LawTable::build(
        &mut source(smooth),
        &[],
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    )
    .unwrap();
    let kinked_t = LawTable::build(
        &mut source(power),
        &[0.1],
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    )
    .unwrap();
    // 80 octaves of w, 8 panels each; the breakpoint w = 0.01 splits one panel
    // and w_hi = 2^20, the first point of a panel, that panel's single point
    assert_eq!(smooth_t.panels(), 641);
    assert_eq!(smooth_t.pieces(), 641);
    assert_eq!(kinked_t.pieces(), 642);
    for (t, f, name) in [
        (&smooth_t, smooth as fn(f64) -> f64, "smooth"),
        (&kinked_t, power as fn(f64) -> f64, "power"),
    ] {
        assert!(t.max_error() < 1e-12, "{name}: bound {}", t.max_error());
        let seen = worst(t, f, 200_000, 1);
        assert!(seen <= t.max_error(), "{name}: {seen} > {}", t.max_error());
        assert!(seen < 1e-12, "{name}: {seen}");
    }
    // near the kink, on both sides, and at it (the right piece's value there)
    for v in [0.1 * (1.0 - 1e-9), 0.1, 0.1 * (1.0 + 1e-9), 0.099, 0.101] {
        let e = kinked_t.eval(v * v).unwrap();
        assert!((e - power(v)).abs() <= kinked_t.max_error(), "v = {v}");
    }
}

#[test]
fn an_undeclared_kink_shows_in_the_bound() {
    // the power law without its breakpoint: the piece across v_c cannot follow the kink
    let t = LawTable::build(
        &mut source(power),
        &[],
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    )
    .unwrap();
    let seen = worst(&t, power, 200_000, 2);
    assert!(t.max_error() > 1e-6, "{}", t.max_error());
    assert!(seen <= t.max_error());
}

#[test]
fn a_table_of_the_exact_viscoelastic_law_reproduces_it() {
    let model = Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
    let f = |v: f64| model.epsilon(v).unwrap();
    let t = LawTable::build(
        &mut source(f),
        &[],
        DEFAULT_V_MIN,
        DEFAULT_V_MAX,
        Outside::Hold,
    )
    .unwrap();
    assert!(t.max_error() < 1e-13, "{}", t.max_error());
    let seen = worst(&t, f, 100_000, 3);
    assert!(seen <= t.max_error(), "{seen} > {}", t.max_error());
    let table = Model::Table(std::sync::Arc::new(t.clone()));
    for v in [1e-6, 0.3, 1.0, 2.5, 40.0] {
        let a = table.epsilon(v).unwrap();
        assert!(
            (a - model.epsilon(v).unwrap()).abs() <= t.max_error(),
            "v = {v}"
        );
    }
}

#[test]
fn below_the_range_held_above_it_held_or_refused() {
    let (lo, hi) = (0.05, 3.0);
    let hold = LawTable::build(&mut source(smooth), &[], lo, hi, Outside::Hold).unwrap();
    let refuse = LawTable::build(&mut source(smooth), &[], lo, hi, Outside::Refuse).unwrap();
    assert_eq!(hold.eval(0.0).unwrap(), smooth(lo));
    assert_eq!(hold.eval(1e-3).unwrap(), smooth(lo));
    assert_eq!(hold.eval(100.0).unwrap(), smooth(hi));
    assert_eq!(hold.eval(f64::INFINITY).unwrap(), smooth(hi));
    // the ends themselves are inside
    for w in [lo * lo, hi * hi] {
        let (a, b) = (hold.eval(w).unwrap(), refuse.eval(w).unwrap());
        assert_eq!(a, b);
        assert!((a - smooth(w.sqrt())).abs() <= hold.max_error());
    }
    // slower impacts than v_min are held by both (a gas always has them)
    assert_eq!(refuse.eval(0.0).unwrap(), smooth(lo));
    assert_eq!(refuse.eval(1e-3).unwrap(), smooth(lo));
    for w in [9.5, 1e300] {
        match refuse.eval(w) {
            Err(e @ Error::OutOfRange { name: "v_imp", .. }) => {
                let m = e.to_string();
                assert!(m.contains("[0, 3]") && m.contains("ends at 3"), "{m}");
                assert!(
                    m.starts_with(&format!("v_imp = {}", number(w.sqrt()))),
                    "{m}"
                );
            }
            other => panic!("w = {w}: {other:?}"),
        }
    }
    for t in [&hold, &refuse] {
        assert!(t.eval(-1.0).is_err() && t.eval(f64::NAN).is_err());
    }
    // the source is asked only inside [v_min, v_max]
    let mut asked = (f64::INFINITY, 0.0f64);
    let mut spy = |v: &[f64]| {
        for &x in v {
            asked = (asked.0.min(x), asked.1.max(x));
        }
        Ok(v.iter().map(|&x| smooth(x)).collect())
    };
    LawTable::build(&mut spy, &[0.07, 1.0], lo, hi, Outside::Refuse).unwrap();
    assert_eq!(asked, (lo, hi));
}

#[test]
fn a_range_starting_or_ending_on_a_panel_boundary() {
    // w_hi = 4 is the first point of a panel: that panel holds the single point w_hi
    let t = LawTable::build(&mut source(smooth), &[1.0], 0.5, 2.0, Outside::Refuse).unwrap();
    assert_eq!(t.panels(), 4 * 8 + 1);
    assert_eq!(t.eval(4.0).unwrap(), smooth(2.0));
    assert!((t.eval(4.0 * (1.0 - 1e-16)).unwrap() - smooth(2.0)).abs() <= t.max_error());
    assert!((t.eval(0.25).unwrap() - smooth(0.5)).abs() <= t.max_error());
    assert!(t.eval(4.0 * (1.0 + 1e-15)).is_err());
    // a breakpoint on a panel boundary (v = 1, w = 1) splits nothing
    assert_eq!(t.pieces(), t.panels());
    // one a few units of the last place above a boundary leaves a piece that narrow,
    // which evaluates and survives the checkpoint form
    let v = f64::from_bits(1.0f64.to_bits() + 1);
    assert!(v * v > 1.0 && v * v < 1.0 + 1e-15);
    let t = LawTable::build(&mut source(smooth), &[v], 0.5, 2.0, Outside::Refuse).unwrap();
    assert_eq!(t.pieces(), t.panels() + 1);
    for w in [1.0, v * v, 1.0 + 1e-14] {
        assert!(
            (t.eval(w).unwrap() - smooth(w.sqrt())).abs() <= t.max_error(),
            "{w}"
        );
    }
    let mut wr = Writer::new();
    t.write(&mut wr);
    let back = LawTable::read(&mut Reader::from_payload(wr.into_payload())).unwrap();
    assert_eq!(back, t);
}

#[test]
fn dense_breakpoints_get_finer_panels_of_one_breakpoint_each() {
    // 32 breakpoints per octave of v: 16 per octave of w, up to 2 in an eighth of it
    let model = Model::viscoelastic(0.1, Method::Exact, End::Force).unwrap();
    let Model::Table(t) = table_of(&model, 32) else {
        unreachable!("table_of gives a table")
    };
    assert_eq!(t.panels_per_octave(), 32);
    let n_bp = t.breakpoints().len();
    assert!(n_bp > 600, "{n_bp}");
    assert_eq!(t.pieces(), t.panels() + n_bp);
    // no panel has more than one breakpoint: no chain longer than two pieces
    for p in &t.pieces {
        if p.hi.is_finite() {
            assert!(t.pieces[p.next as usize].hi.is_infinite());
        }
    }
    let f = |v: f64| model.epsilon(v).unwrap();
    assert!(t.max_error() < 1e-13, "{}", t.max_error());
    assert!(worst(&t, f, 100_000, 4) <= t.max_error());
    // a few breakpoints keep 8 panels per octave
    let few = LawTable::build(&mut source(power), &[0.1, 0.2], 0.01, 10.0, Outside::Hold);
    assert_eq!(few.unwrap().panels_per_octave(), 8);
    // breakpoints denser than 128 panels per octave can separate: panels of several
    let dense: Vec<f64> = (0..2000).map(|k| 1.0 + k as f64 * 1e-4).collect();
    let t = LawTable::build(&mut source(smooth), &dense, 0.5, 2.0, Outside::Hold).unwrap();
    assert_eq!(t.panels_per_octave(), 128);
    // each breakpoint not on a panel's first point (shift 52 − 7) adds a piece
    let splitting = dense
        .iter()
        .filter(|v| (*v * *v).to_bits() & ((1 << 45) - 1) != 0)
        .count();
    assert!(splitting > 1990, "{splitting}");
    assert_eq!(t.pieces(), t.panels() + splitting);
    assert!(worst(&t, smooth, 100_000, 5) <= t.max_error());
    for &v in &dense[1..] {
        let e = t.eval(v * v).unwrap();
        assert!((e - smooth(v)).abs() <= t.max_error(), "v = {v}");
    }
}

#[test]
fn a_discontinuous_law_with_its_breakpoint() {
    // a step at v = 1.6 (as at a yield velocity): each side interpolated on its own
    let step = |v: f64| if v < 1.6 { 0.9 } else { 0.6 };
    let t = LawTable::build(&mut source(step), &[1.6], 0.1, 10.0, Outside::Hold).unwrap();
    assert!(t.max_error() < 1e-14, "{}", t.max_error());
    assert_eq!(t.pieces(), t.panels() + 1);
    let w = 1.6f64 * 1.6;
    assert!((t.eval(w * (1.0 - 1e-15)).unwrap() - 0.9).abs() < 1e-14);
    assert!((t.eval(w).unwrap() - 0.6).abs() < 1e-14);
}

#[test]
fn bad_laws_and_ranges_name_the_problem() {
    let msg = |r: Result<LawTable>| r.expect_err("must be refused").to_string();
    let mut above = source(|v| if v > 3.0 { 1.3 } else { 0.9 });
    let m = msg(LawTable::build(&mut above, &[], 0.1, 10.0, Outside::Hold));
    assert!(
        m.starts_with("epsilon(v = ")
            && m.ends_with(") = 1.3: a restitution coefficient must lie in (0, 1]"),
        "{m}"
    );
    for bad in [0.0, -0.2, f64::NAN, f64::INFINITY] {
        let m = msg(LawTable::build(
            &mut source(|_| bad),
            &[],
            0.1,
            10.0,
            Outside::Hold,
        ));
        assert!(m.contains(&format!(") = {bad}: a restitution")), "{m}");
    }
    let mut short = |v: &[f64]| Ok(vec![0.5; v.len() - 1]);
    let m = msg(LawTable::build(&mut short, &[], 0.1, 10.0, Outside::Hold));
    assert!(m.contains("values for"), "{m}");
    let mut failing = |_: &[f64]| Err(Error::InvalidLaw("the source failed".into()));
    assert_eq!(
        msg(LawTable::build(&mut failing, &[], 0.1, 10.0, Outside::Hold)),
        "the source failed"
    );
    let name = |r: Result<LawTable>| match r {
        Err(Error::InvalidParameter { name, .. } | Error::OutOfRange { name, .. }) => name,
        other => panic!("{other:?}"),
    };
    let mut ok = source(smooth);
    for (b, v_min, v_max, what) in [
        (&[0.5, 0.4][..], 0.1, 10.0, "breakpoints"),
        (&[0.5, 0.5][..], 0.1, 10.0, "breakpoints"),
        (&[f64::NAN][..], 0.1, 10.0, "breakpoints"),
        (&[-1.0][..], 0.1, 10.0, "breakpoints"),
        (&[][..], 0.0, 10.0, "v_min"),
        (&[][..], f64::NAN, 10.0, "v_min"),
        (&[][..], 1e-200, 10.0, "v_min"),
        (&[][..], 0.1, 0.1, "v_max"),
        (&[][..], 0.1, f64::INFINITY, "v_max"),
        (&[][..], 0.1, 1e200, "v_max"),
    ] {
        assert_eq!(
            name(LawTable::build(&mut ok, b, v_min, v_max, Outside::Hold)),
            what
        );
    }
}

#[test]
fn a_table_survives_its_checkpoint_form_bit_for_bit() {
    let t = LawTable::build(&mut source(power), &[0.1, 2.0], 1e-3, 50.0, Outside::Refuse).unwrap();
    let mut w = Writer::new();
    t.write(&mut w);
    let bytes = w.into_payload();
    let mut r = Reader::from_payload(bytes.clone());
    let back = LawTable::read(&mut r).unwrap();
    r.finish().unwrap();
    assert_eq!(back, t);
    // a crafted chain that would loop, go back or leave the arrays is refused
    let split = t.pieces.iter().position(|p| p.hi.is_finite()).unwrap();
    let last = t.pieces.iter().position(|p| p.hi.is_infinite()).unwrap();
    for (k, next) in [
        (split, split),
        (split, 0),
        (split, t.pieces()),
        (last, last + 1),
    ] {
        let mut bad = t.clone();
        bad.pieces[k].next = next as u32;
        let mut w = Writer::new();
        bad.write(&mut w);
        let e = LawTable::read(&mut Reader::from_payload(w.into_payload())).unwrap_err();
        assert!(e.to_string().contains("chain"), "{k} → {next}: {e}");
    }
    // a piece moved off its part of the panel, or a polynomial that could overflow
    let mut bad = t.clone();
    bad.pieces[3].mid += 1.0;
    let mut w = Writer::new();
    bad.write(&mut w);
    let e = LawTable::read(&mut Reader::from_payload(w.into_payload())).unwrap_err();
    assert!(e.to_string().contains("does not cover"), "{e}");
    let mut bad = t.clone();
    bad.pieces[3].coef[8] = 1e300;
    let mut w = Writer::new();
    bad.write(&mut w);
    let e = LawTable::read(&mut Reader::from_payload(w.into_payload())).unwrap_err();
    assert!(e.to_string().contains("too large"), "{e}");
    // and a table of dense breakpoints (finer panels) comes back as well
    let knots = table_of(&Model::constant(0.5).unwrap(), 32);
    let Model::Table(ref kt) = knots else {
        unreachable!("table_of gives a table")
    };
    let mut w = Writer::new();
    kt.write(&mut w);
    assert_eq!(
        &LawTable::read(&mut Reader::from_payload(w.into_payload())).unwrap(),
        &**kt
    );
}
