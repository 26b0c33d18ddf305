"""Helpers shared by the tests."""

import os

#: The validation tier runs at full size when GG_FULL=1.
FULL = os.environ.get("GG_FULL") == "1"


def z_limit(ensemble, points=1, p=1e-3):
    """Tolerance in standard errors of the mean over ``ensemble`` members for ``points``
    comparisons at a total false-alarm probability ``p``: the Student-t quantile (the
    standard error is itself estimated from the members) with a Bonferroni correction."""
    from scipy.stats import t

    return float(t.ppf(1.0 - p / (2.0 * points), ensemble - 1))
