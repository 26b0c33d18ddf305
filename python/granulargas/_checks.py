"""Validation at the API boundary: every public function checks its input here and raises a
``ValueError`` that names the parameter and its allowed range."""

from __future__ import annotations

import math

import numpy as np

ALLOWED_ENDS = ("force", "overlap")


def array(name: str, value, *, min_value: float | None = 0.0, ndim: int | None = None):
    """``value`` as a float64 array; NaN, inf and values below ``min_value`` are refused."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number or an array of them") from exc
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (got NaN or inf)")
    if min_value is not None and arr.size and float(arr.min()) < min_value:
        raise ValueError(f"{name} must be >= {min_value} (got {float(arr.min())})")
    return arr


def scalar(
    name: str,
    value,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float in the interval given; else ``ValueError`` naming it."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    lo_ok = x > low if low_open else x >= low
    hi_ok = x < high if high_open else x <= high
    if not (math.isfinite(x) and lo_ok and hi_ok):
        lb = "(" if low_open else "["
        rb = ")" if high_open else "]"
        raise ValueError(f"{name} = {x!r} is out of range; allowed: {lb}{low}, {high}{rb}")
    return x


def choice(name: str, value, allowed: tuple[str, ...]) -> str:
    """``value`` if it is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} = {value!r} is not allowed; allowed: {', '.join(allowed)}")
    return value


def shaped_like(result: np.ndarray, original):
    """A float for scalar input, the array otherwise."""
    return float(result) if np.ndim(original) == 0 else result
