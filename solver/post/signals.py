"""Periods and windows of a result time series: zero crossings, the oscillation period and its
decay rate, the analysis window, and per-forcing-period amplitudes and means.

Pure functions of numpy arrays (docs/model.md §10); nothing here runs the solver.
"""
from __future__ import annotations

import math

import numpy as np

from solver.util.blocks import full_periods, per_period_amplitude  # noqa: F401 (re-exported)


def zero_crossings(t, x):
    """Times of the upward zero crossings of x(t) (linear interpolation)."""
    x = np.asarray(x) - 0.0
    s = np.signbit(x)
    k = np.nonzero(s[:-1] & ~s[1:])[0]
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


def oscillation_period(t, x):
    """Mean period from upward zero crossings of x - mean(x) (needs >= 2 crossings)."""
    tc = zero_crossings(t, np.asarray(x) - np.mean(x))
    if len(tc) < 2:
        return math.nan
    return float((tc[-1] - tc[0]) / (len(tc) - 1))


def envelope_decay_rate(t, x):
    """Exponential decay rate gamma [1/s] of the oscillation amplitude of x(t).

    Amplitude per half period = max |x - mean| between successive zero crossings; gamma is the
    least-squares slope of -log(amplitude) against the time of each extremum.
    """
    x = np.asarray(x) - np.mean(x)
    s = np.signbit(x)
    cuts = np.nonzero(s[:-1] != s[1:])[0] + 1
    times, amps = [], []
    for a, b in zip(cuts[:-1], cuts[1:]):
        k = a + int(np.argmax(np.abs(x[a:b])))
        times.append(t[k])
        amps.append(abs(x[k]))
    if len(amps) < 3:
        return math.nan
    slope = np.polyfit(np.asarray(times), np.log(np.asarray(amps)), 1)[0]
    return float(-slope)


def window_mask(t, t_end, window):
    """Samples with t_end - window <= t <= t_end."""
    t = np.asarray(t, dtype=float)
    return (t >= t_end - window - 1e-12) & (t <= t_end + 1e-12)


def period_means(t, x, period, t0=0.0):
    """(centre times, mean of x over each full forcing period [t0 + kT, t0 + (k+1)T))."""
    x = np.asarray(x, dtype=float)
    tc, xm = [], []
    for k, m in full_periods(t, period, t0):
        tc.append(t0 + (k + 0.5) * period)
        xm.append(x[m].mean())
    return np.asarray(tc), np.asarray(xm)
