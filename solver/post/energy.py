"""The energy balance over the analysis window: the dissipation rate P_diss, the mean input
power of the non-inertial forces, the closure of the two routes to the dissipated energy, and
whether the window is quasi-periodic (docs/model.md §7.3)."""
from __future__ import annotations

import math

import numpy as np

from solver.post.defaults import QUASI_PERIODIC_TOLERANCE
from solver.post.signals import window_mask
from solver.util.blocks import period_blocks


def dissipation_rate(t, e_diss, window, t_end=None):
    """P_diss [W]: least-squares slope of E_diss(t) over the last ``window`` seconds (docs/model.md §7.3).

    Returns nan when the window holds fewer than 3 samples.
    """
    t = np.asarray(t, dtype=float)
    t_end = t[-1] if t_end is None else t_end
    m = window_mask(t, t_end, window)
    if m.sum() < 3:
        return math.nan
    return float(np.polyfit(t[m], np.asarray(e_diss, dtype=float)[m], 1)[0])


DRIFT_TOLERANCE = 0.1  # the per-period P_diss may change by this share of its mean across the
# window (the fitted trend times the window's periods) before the window is called drifting


def dissipation_trend(t, e_diss, window, period, t_end=None):
    """(per-period dissipation rates [W] over the whole periods of the window, their least-squares
    slope per period relative to their mean [1/period]): whether the window is stationary or still
    carries part of the transient (nan with fewer than 3 periods)."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e_diss, dtype=float)
    t_end = t[-1] if t_end is None else t_end
    n = int(math.floor(window / period + 1e-9))
    if n < 3:
        return np.zeros(0), math.nan
    t_from = t_end - n * period
    if t_from < t[0] - 1e-9 * period:
        return np.zeros(0), math.nan
    rates = period_blocks(t, e, period, t_from, n)
    mean = float(np.mean(rates))
    if mean == 0:
        return rates, math.nan
    return rates, float(np.polyfit(np.arange(n, dtype=float), rates, 1)[0]) / mean


def mean_input_power(t, w_nf, window, t_end=None):
    """Mean power of the non-inertial forces over the window: [W_NF(t_end) - W_NF(t_end - window)] / window.

    In a quasi-periodic regime E_M returns to the same level each period, so this equals P_diss
    up to the mechanical-energy drift over the window (the second route of the energy balance).
    """
    t = np.asarray(t, dtype=float)
    t_end = t[-1] if t_end is None else t_end
    m = window_mask(t, t_end, window)
    if m.sum() < 2:
        return math.nan
    tw, ww = t[m], np.asarray(w_nf, dtype=float)[m]
    return float((ww[-1] - ww[0]) / (tw[-1] - tw[0]))


def closure_error(e_diss, e_diss_balance):
    """Relative gap between the two routes to the dissipated energy at the end of the run:
    E_diss = W_NF - Delta E_M (balance) and the sum of the integrated dissipation powers."""
    e, b = float(np.asarray(e_diss)[-1]), float(np.asarray(e_diss_balance)[-1])
    if e == 0.0:
        return math.nan
    return abs(e - b) / abs(e)


def quasi_periodic(p_diss, p_input, tolerance=QUASI_PERIODIC_TOLERANCE):
    """Whether the window is quasi-periodic: the mean input power and P_diss agree within
    ``tolerance`` of P_diss (in a quasi-periodic regime E_M returns to its level each period, so
    the two routes of the energy balance give the same power)."""
    if not (np.isfinite(p_diss) and np.isfinite(p_input)) or p_diss == 0:
        return False
    return abs(p_input - p_diss) <= tolerance * abs(p_diss)
