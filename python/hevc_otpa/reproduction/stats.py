"""95 % confidence intervals used by the report (closed forms, no resampling).

* :func:`wilson` — a proportion (success rates).
* :func:`paired_diff` — the mean of paired differences (success of two
  methods on the same episodes), normal approximation.
* :func:`ratio_change` — the relative change ȳ / x̄ − 1 of paired means
  (e.g. HEVC's path length against A*'s on the same queries), delta method:
  Var(ȳ/x̄) ≈ (s_y² − 2R s_xy + R² s_x²) / (n x̄²), R = ȳ/x̄.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Z95", "paired_diff", "ratio_change", "wilson"]

#: the standard normal's 97.5 % quantile
Z95 = 1.959963984540054


def wilson(successes: int, n: int) -> tuple[float, float, float]:
    """Proportion and its 95 % Wilson interval → (p, lo, hi)."""
    if n <= 0:
        return math.nan, math.nan, math.nan
    p = successes / n
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return p, max(0.0, centre - half), min(1.0, centre + half)


def paired_diff(a, b) -> tuple[float, float, float]:
    """Mean of a − b over pairs and its 95 % interval → (d, lo, hi)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    n = len(d)
    if n == 0:
        return math.nan, math.nan, math.nan
    m = float(d.mean())
    se = float(d.std(ddof=1)) / math.sqrt(n) if n > 1 else math.inf
    return m, m - Z95 * se, m + Z95 * se


def ratio_change(y, x) -> tuple[float, float, float]:
    """Relative change ȳ / x̄ − 1 of paired samples and its 95 % interval."""
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    if n == 0 or x.mean() == 0:
        return math.nan, math.nan, math.nan
    r = float(y.mean() / x.mean())
    if n < 2:
        return r - 1, -math.inf, math.inf
    c = np.cov(y, x, ddof=1)
    var = (c[0, 0] - 2 * r * c[0, 1] + r * r * c[1, 1]) / (n * x.mean() ** 2)
    se = math.sqrt(max(var, 0.0))
    return r - 1, r - 1 - Z95 * se, r - 1 + Z95 * se
