"""Ensembles of realizations: the statistics of a small sample (mean, spread, Student-t 95 %
confidence interval)."""
from __future__ import annotations

import math

import numpy as np

from solver.util.blocks import t975  # noqa: F401  (re-exported: t975 lived here)


def ensemble_stats(values):
    """Mean, sample standard deviation, 95 % confidence half-width of the mean, min, max and the
    count of the finite values.

    The confidence interval is Student's t interval, mean +- t_{0.975, K-1} s / sqrt(K): exact for
    normally distributed realizations and the usual choice for K = 3-10, where a bootstrap
    resamples too few values to estimate its own quantiles.  K = 1 has no spread: std and ci95 are
    nan and ``note`` says so.
    """
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    k = int(v.size)
    out = {"n": k, "mean": math.nan, "std": math.nan, "ci95": math.nan, "min": math.nan,
           "max": math.nan, "note": ""}
    if k == 0:
        out["note"] = "no value"
        return out
    out.update(mean=float(v.mean()), min=float(v.min()), max=float(v.max()))
    if k == 1:
        out["note"] = "one realization: no spread, no confidence interval"
        return out
    s = float(v.std(ddof=1))
    out.update(std=s, ci95=t975(k - 1) * s / math.sqrt(k))
    return out
