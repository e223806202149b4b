"""Ensembles of realizations: the statistics of a small sample (mean, spread, Student-t 95 %
confidence interval)."""
from __future__ import annotations

import math

import numpy as np

# Two-sided 95 % quantiles of Student's t distribution, t_{0.975, nu}, nu = 1..30 (standard
# tables); beyond 30 degrees of freedom the normal quantile 1.96 is within 2 %.
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(dof):
    """t_{0.975, dof} (two-sided 95 %)."""
    if dof < 1:
        return math.nan
    return _T975[dof - 1] if dof <= len(_T975) else 1.96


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
