"""Whole forcing periods of a sampled time series, and the statistics of a few per-period blocks
(Student's t quantile, lag-1 autocorrelation, relative trend): shared by the post-processing
(solver.post) and the time loop's early stop of a measuring window (solver.runtime.window_stop).

Pure functions of numpy arrays; nothing here reads or runs a case.
"""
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


def full_periods(t, period, t0=0.0):
    """(k, mask of the samples in [t0 + k T, t0 + (k+1) T)) for every full forcing period with at
    least two samples."""
    t = np.asarray(t, dtype=float)
    n = int(math.floor((t[-1] - t0) / period + 1e-9))
    for k in range(n):
        m = (t >= t0 + k * period - 1e-12) & (t < t0 + (k + 1) * period - 1e-12)
        if m.sum() >= 2:
            yield k, m


def per_period_amplitude(t, x, period, t0=0.0):
    """(period index k, half peak-to-peak of x over [t0 + k T, t0 + (k+1) T)) for full periods."""
    x = np.asarray(x, dtype=float)
    ks, amps = [], []
    for k, m in full_periods(t, period, t0):
        ks.append(k)
        amps.append(0.5 * (x[m].max() - x[m].min()))
    return np.asarray(ks), np.asarray(amps)


def amplitude_ratios(ax, ay):
    """ay/ax per period (over the periods both have)."""
    n = min(len(ax), len(ay))
    return np.asarray(ay[:n], dtype=float) / np.maximum(np.asarray(ax[:n], dtype=float), 1e-300)


def ratio_growth(k, r):
    """(mean of the ratios ``r`` (amplitude_ratios), least-squares growth of ln r per period
    index k): how a transverse amplitude develops against the forced one; the growth is nan where
    a ratio is not positive."""
    r = np.asarray(r, dtype=float)
    if np.any(r <= 0):
        return float(np.mean(r)), math.nan
    return float(np.mean(r)), float(np.polyfit(np.asarray(k[:r.size], dtype=float), np.log(r), 1)[0])


def period_blocks(t, x, period, t_from, n):
    """The mean rate of change of a cumulative x(t) (e.g. the dissipated energy) over each of the
    ``n`` whole periods from ``t_from`` on: [x(t_from + (i+1) T) - x(t_from + i T)] / T, x
    interpolated linearly at the period edges."""
    edges = t_from + period * np.arange(n + 1)
    return np.diff(np.interp(edges, np.asarray(t, dtype=float), np.asarray(x, dtype=float))) / period


def block_statistics(blocks):
    """Mean, 95 % half-width of the mean (independent blocks assumed: Student's t), lag-1
    autocorrelation (the usual estimator, sum (b_i - m)(b_i+1 - m) / sum (b_i - m)^2; about -1/n
    for independent blocks) and the least-squares trend across the blocks as a share of the mean
    (slope per block x number of blocks / mean): the change over the blocks the trend makes."""
    b = np.asarray(blocks, dtype=float)
    n = b.size
    mean = float(b.mean()) if n else math.nan
    out = {"n": n, "mean": mean, "ci95": math.nan, "lag1": math.nan, "drift": math.nan}
    if n < 2:
        return out
    out["ci95"] = t975(n - 1) * float(b.std(ddof=1)) / math.sqrt(n)
    d = b - mean
    ss = float(np.dot(d, d))
    if n >= 3:
        # (blocks equal to round-off have no correlation to speak of)
        flat = ss <= n * (1e-9 * mean) ** 2
        out["lag1"] = 0.0 if flat else float(np.dot(d[:-1], d[1:]) / ss)
        if mean != 0:
            out["drift"] = float(np.polyfit(np.arange(n, dtype=float), b, 1)[0]) * n / mean
    return out
