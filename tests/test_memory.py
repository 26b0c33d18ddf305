"""The memory effects from the kinetic theory (granulargas.analysis.memory), each against an
independent route: the Mpemba crossing against its first-order estimate from the initial
slopes (closed form for a constant ε, ζ ∝ u^{1/2}(1 + 3a2/16 + 9a2²/1024)) and against the
linearised equations near the steady state; the Kovacs hump against the elastic gas (no hump,
t_w in closed form) and against linear response (height ∝ a2(t_w) − a2_st2); and the numbers
of docs/driven.md, computed here."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import granulargas as gg
from granulargas import forcing
from granulargas.analysis import memory
from granulargas.theory import kinetics

ROOT = Path(__file__).resolve().parents[1]
NOISE = forcing.WhiteNoise(0.1)


def _f(x: float, digits: int) -> str:
    """x as the docs print it: fixed digits, a sign (+ or the typographic minus)."""
    return f"{x:+.{digits}f}".replace("-", "−")


def _g(x: float, digits: int) -> str:
    return "—" if math.isnan(x) else f"{x:.{digits}f}"


# ---------------------------------------------------------------------------------------------
# Mpemba
# ---------------------------------------------------------------------------------------------


def test_the_crossing_time_tends_to_its_first_order_estimate():
    """Free cooling, ε = 0.5, Δa2 = 0.2, Δu → 0: t* = t₁(1 + O(t₁)), t₁ from the initial
    slopes, which for a constant ε are −(1 − ε²)u^{3/2}(1 + 3a2/16 + 9a2²/1024)/3; and t₁ →
    16Δu/((1 − ε²)u^{3/2}Δa2)."""
    eps, da2 = 0.5, 0.2

    def rate(u, a2):
        return -(1.0 - eps**2) / 3.0 * u**1.5 * (1 + 3 * a2 / 16 + 9 * a2**2 / 1024)

    errors = []
    for du in (0.004, 0.002, 0.001):
        r = memory.mpemba(eps, None, (1.0 + du, da2), (1.0, 0.0))
        exact = du / (rate(1.0, 0.0) - rate(1.0 + du, da2))
        assert r.estimate.t_first_order == pytest.approx(exact, rel=1e-8)
        errors.append(r.crossing_time / r.estimate.t_first_order - 1.0)
        assert r.mpemba and r.kind == "normal" and len(r.crossings) == 1
    assert abs(errors[-1]) < 0.07
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.1)
    assert r.crossing_time == pytest.approx(16.0 * du / ((1.0 - eps**2) * da2), rel=0.02)


def test_near_the_steady_state_the_crossing_is_that_of_the_linear_equations():
    """White noise, ε = 0.5: both gases within s of the steady state; the crossing time tends
    to the linear one with an error O(s), and the crossing is a Mpemba one."""
    st = kinetics.steady_state(0.5, NOISE, linear=False)
    errors = []
    for s in (0.02, 0.01, 0.005):
        r = memory.mpemba(0.5, NOISE, (st.u * (1 + 1.5 * s), st.a2 + 12 * s),
                          (st.u * (1 + s), st.a2))  # fmt: skip
        assert r.estimate.reference == "steady state"
        errors.append(r.crossing_time / r.estimate.t_linear - 1.0)
        assert r.mpemba and r.kind == "normal"
    assert abs(errors[-1]) < 0.03
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.1)


def test_a_large_enough_a2_difference_gives_the_crossing_and_a_small_one_none():
    """Near the steady state (Δu = 0.005 u_st): no crossing at 0.6 of the linear threshold,
    one at 1.5 of it (Lasanta et al.: the crossing needs a large enough Δa2)."""
    st = kinetics.steady_state(0.5, NOISE, linear=False)
    cold = (st.u * 1.005, st.a2)
    thr = memory.mpemba_estimate(0.5, NOISE, (cold[0] + 0.0025 * st.u, st.a2), cold)
    assert thr.threshold_side == 1 and thr.delta_a2_threshold > 0
    ds = memory.mpemba_region(0.5, NOISE, cold[0], [0.0025 * st.u],
                              [0.6 * thr.delta_a2_threshold, 1.5 * thr.delta_a2_threshold],
                              a2_cold=st.a2)  # fmt: skip
    assert np.isnan(ds.crossing_time.values[0, 0]) and ds.mpemba.values[0, 0] == 0
    assert np.isfinite(ds.crossing_time.values[0, 1]) and ds.mpemba.values[0, 1] == 1
    assert ds.delta_a2_threshold.values[0] == pytest.approx(thr.delta_a2_threshold, rel=1e-9)


@pytest.mark.parametrize("drive", [None, NOISE], ids=["free", "white-noise"])
def test_the_viscoelastic_gas_does_not_cross_without_an_a2_difference(drive):
    """Although the hotter viscoelastic gas is the more inelastic, equal initial a2 give no
    crossing (up to 1e6 τ_c(0)): u_A − u_B stays positive until it is rounding."""
    t = np.concatenate([[0.0], np.logspace(-3, 6, 181)])
    law = gg.Viscoelastic(0.1)
    for ratio in (1.05, 3.0):
        r = memory.mpemba(law, drive, (2.0 * ratio, 0.0), (2.0, 0.0), t)
        assert r.crossings == () and not r.mpemba
        d = r.u_hot - r.u_cold  # both at T_st to rounding, when driven
        assert np.all(d[np.abs(d) > memory.EQUAL_RTOL * r.u_cold] > 0.0)


def test_an_inverse_crossing_when_heating():
    """Both below T_st: the colder gas, farther from T_st, with the larger a2 (heating faster
    as it cools less) overtakes: an inverse Mpemba crossing."""
    st = kinetics.steady_state(0.5, NOISE, linear=False)
    r = memory.mpemba(0.5, NOISE, (0.81 * st.u, st.a2), (0.8 * st.u, st.a2 - 0.4))
    assert r.crossings and r.kind == "inverse" and r.mpemba


def test_the_mpemba_result_draws_and_serialises(tmp_path):
    r = memory.mpemba(0.5, None, (1.01, 0.2), (1.0, 0.0))
    assert f"{r.crossing_time:.2f}" == "1.41"  # docs/driven.md
    ax = r.plot()
    assert ax.get_xscale() == "log" and len(ax.lines) >= 3
    d = r.to_dict()
    json.dumps(d)
    assert d["crossings"][0][0] == pytest.approx(r.crossing_time)
    assert "t" not in d and len(r.to_dict(curves=True)["u_hot"]) == r.t.size
    with pytest.raises(ValueError, match="hot must be the hotter"):
        memory.mpemba(0.5, None, (1.0, 0.0), (1.0, 0.1))
    with pytest.raises(ValueError, match="a3"):
        memory.mpemba(0.5, None, (1.1, 0.0, 0.1), (1.0, 0.0))
    with pytest.raises(ValueError, match="delta_u"):
        memory.mpemba_region(0.5, None, 1.0, [0.0], [0.1])


# ---------------------------------------------------------------------------------------------
# Kovacs
# ---------------------------------------------------------------------------------------------


def test_an_elastic_gas_in_a_bath_has_no_hump():
    """ε = 1 under Langevin baths: a = 0 stays 0 and u relaxes as T_b + (u0 − T_b)e^{−2γt}, so
    t_w = ln((4 − 0.5)/(2 − 0.5))/2 and the hump is 0 to rounding."""
    k = memory.kovacs(1.0, forcing.Langevin(1.0, 4.0), forcing.Langevin(1.0, 0.5),
                      forcing.Langevin(1.0, 2.0))  # fmt: skip
    assert k.t_wait == pytest.approx(math.log(3.5 / 1.5) / 2.0, rel=1e-9)
    assert abs(k.height) <= 1e-12 and k.kind == "none"
    assert np.max(np.abs(k.a2)) <= 1e-14 and abs(k.linear_height) <= 1e-14
    assert np.all(np.diff(k.u_stage1) < 0)


def test_the_hump_is_linear_in_the_a2_mismatch():
    """ε = 0.5 quenched freely from the steady state of ξ0² = 0.1(1 + s) to that of 0.1: the
    hump against linear response, with a relative difference proportional to the mismatch
    a2(t_w) − a2_st2, and of the sign of −(a2(t_w) − a2_st2)."""
    out = []
    for s in (0.4, 0.1):
        k = memory.kovacs(0.5, forcing.WhiteNoise(0.1 * (1 + s)), None, NOISE)
        assert math.copysign(1, k.height) == -math.copysign(1, k.a2_mismatch)
        assert k.time == pytest.approx(k.linear_time, rel=1e-4)
        out.append((k.a2_mismatch, k.height / k.linear_height - 1.0))
    (m1, e1), (m2, e2) = out
    assert abs(e1) < 1e-3
    assert (e1 / e2) / (m1 / m2) == pytest.approx(1.0, rel=0.15)


def test_the_kovacs_result_draws_serialises_and_refuses():
    k = memory.kovacs(0.9, forcing.WhiteNoise(1.0), None, NOISE)
    ax = k.plot()
    assert ax.get_xscale() == "log"
    json.dumps(k.to_dict())
    with pytest.raises(ValueError, match="drive_2"):
        memory.kovacs(0.9, NOISE, None, forcing.WhiteNoise(1.0))
    with pytest.raises(ValueError, match="drive_0"):
        memory.kovacs(0.9, None, None, NOISE)


# ---------------------------------------------------------------------------------------------
# the numbers of docs/driven.md
# ---------------------------------------------------------------------------------------------


def _table(title: str) -> list[list[str]]:
    """The body rows of the first table after the line ``title`` in docs/driven.md."""
    text = (ROOT / "docs" / "driven.md").read_text()
    lines = text[text.index(title) :].splitlines()[1:]
    rows, started = [], False
    for line in lines:
        if line.startswith("|"):
            started = True
            if not line.startswith("|---"):
                rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif started:
            break
    return rows[1:]


def mpemba_rows():
    """Constant ε, ξ0² = 0.1: B at 1.2 T_st with a2_st, A hotter by 0.01 T_st with a2 + 0.5."""
    for eps in (0.3, 0.5, 0.7, 0.9):
        st = kinetics.steady_state(eps, NOISE, linear=False)
        r = memory.mpemba(eps, NOISE, (1.21 * st.u, st.a2 + 0.5), (1.2 * st.u, st.a2))
        e = r.estimate
        yield [f"{eps}", f"{st.u:.5f}", _f(st.a2, 5), f"{e.delta_a2_threshold:.4f}",
               f"{e.t_first_order:.3f}", f"{e.t_linear:.3f}", f"{r.crossing_time:.3f}",
               f"{r.crossing_u / st.u:.4f}", "yes" if r.mpemba else "no"]  # fmt: skip


REGION_DU = (0.005, 0.01, 0.02)
REGION_DA2 = (0.05, 0.1, 0.2, 0.4)


def region_rows():
    """ε = 0.5, ξ0² = 0.1, B at 1.2 T_st with a2_st: the first crossing time over (Δu, Δa2)."""
    st = kinetics.steady_state(0.5, NOISE, linear=False)
    ds = memory.mpemba_region(0.5, NOISE, 1.2 * st.u, st.u * np.array(REGION_DU),
                              np.array(REGION_DA2), a2_cold=st.a2)  # fmt: skip
    for i, du in enumerate(REGION_DU):
        yield [f"{du}", *(_g(v, 2) for v in ds.crossing_time.values[i]),
               f"{ds.delta_a2_threshold.values[i]:.4f}"]  # fmt: skip


def viscoelastic_mpemba_rows():
    """δ = 0.1 at three strengths, and the constant ε_eff of the same Maxwellian cooling."""
    law = gg.Viscoelastic(0.1)
    for xi in (0.01, 0.1, 1.0):
        d = forcing.WhiteNoise(xi)
        row = [f"{xi:g}"]
        st = kinetics.steady_state(law, d, linear=False)
        row += [f"{st.u:.4f}", _f(st.a2, 5), f"{st.epsilon_effective:.4f}"]
        for lw in (law, st.epsilon_effective):
            s = kinetics.steady_state(lw, d, linear=False)
            r = memory.mpemba(lw, d, (1.21 * s.u, s.a2 + 0.5), (1.2 * s.u, s.a2))
            row += [f"{r.estimate.delta_a2_threshold:.4f}", f"{r.crossing_time:.3f}"]
        yield row


def kovacs_constant_rows():
    """Constant ε: steady at ξ0² = 1, free quench, switched to ξ0² = 0.1."""
    for eps in (0.3, 0.5, 0.7, 0.9):
        k = memory.kovacs(eps, forcing.WhiteNoise(1.0), None, NOISE)
        yield [f"{eps}", _f(k.steady_2.a2, 5), _f(k.a_wait[0], 5), f"{k.t_wait:.3f}",
               _f(1e6 * k.relative_height, 2), f"{k.time:.3f}",
               _f(1e6 * k.linear_height / k.steady_2.u, 2), k.kind]  # fmt: skip


def kovacs_viscoelastic_rows():
    """Viscoelastic: steady at 10 ξ0², free quench, switched to ξ0²."""
    for delta in (0.1, 0.3):
        for xi in (0.01, 0.1, 1.0):
            k = memory.kovacs(gg.Viscoelastic(delta), forcing.WhiteNoise(10 * xi), None,
                              forcing.WhiteNoise(xi))  # fmt: skip
            yield [f"{delta}", f"{xi:g}", _f(k.steady_0.a2, 5), _f(k.steady_2.a2, 5),
                   _f(k.a_wait[0], 5), f"{k.t_wait:.3f}", _f(1e6 * k.relative_height, 2),
                   f"{k.time:.3f}", _f(1e6 * k.linear_height / k.steady_2.u, 2),
                   k.kind]  # fmt: skip


TABLES = {
    "Mpemba, constant ε:": mpemba_rows,
    "Mpemba region, ε = 0.5:": region_rows,
    "Mpemba, viscoelastic:": viscoelastic_mpemba_rows,
    "Kovacs, constant ε:": kovacs_constant_rows,
    "Kovacs, viscoelastic:": kovacs_viscoelastic_rows,
}


@pytest.mark.parametrize("title", list(TABLES), ids=lambda s: re.sub(r"\W+", "-", s))
def test_the_tables_of_the_page_are_computed(title):
    assert _table(title) == list(TABLES[title]())


if __name__ == "__main__":  # print the tables for the page
    for title, rows in TABLES.items():
        print(title)
        for row in rows():
            print("| " + " | ".join(row) + " |")
