"""Validation tier: the exact ε against an independent 25-digit mpmath integration.

Small in CI; ``GG_FULL=1`` adds the slow small-β cases of the τ route and more points."""

import mpmath_reference as ref
import pytest
from tests_support import FULL

from granulargas import restitution as R

pytestmark = pytest.mark.validation

LAMBDA_BETAS = [1e-5, 0.02, 0.3, 1.0, 3.0] + ([1e-3, 0.1, 2.0, 6.0] if FULL else [])
TAU_BETAS = [0.3, 2.0] + ([1e-5, 0.01, 0.1, 1.0, 10.0] if FULL else [])


@pytest.mark.parametrize("beta", LAMBDA_BETAS)
@pytest.mark.parametrize("end", ["force", "overlap"])
def test_exact_against_mpmath_lambda_route(beta, end):
    # relative accuracy 1e-10 is required; the integrator reaches rounding level
    lam_max = 48.0 if beta <= 3.0 else 1200.0
    assert R.epsilon(beta, "exact", end) == pytest.approx(
        float(ref.epsilon_lambda(beta, end, lam_max=lam_max)), rel=1e-13
    )


@pytest.mark.parametrize("beta", TAU_BETAS)
def test_exact_against_mpmath_original_equation(beta):
    assert R.epsilon(beta, "exact", "force") == pytest.approx(
        float(ref.epsilon_force_tau(beta)), rel=1e-13
    )


def test_force_end_at_beta_10_against_mpmath():
    # β = 10, force end: ε ≈ 0.025, still 1e-10 relative
    assert R.epsilon(10.0, "exact", "force") == pytest.approx(
        float(ref.epsilon_lambda(10.0, "force")), rel=1e-12
    )


@pytest.mark.skipif(not FULL, reason="about 20 s of mpmath; GG_FULL=1")
def test_overlap_end_at_beta_10_against_mpmath():
    # ε ≈ 5e-5: the spheres creep apart, λ_end ≈ 700
    assert R.epsilon(10.0, "exact", "overlap") == pytest.approx(
        float(ref.epsilon_lambda(10.0, "overlap", lam_max=1200.0)), rel=1e-10
    )
