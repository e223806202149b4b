"""The early stop of a measuring window (case key ``early_stop``): a run forced to a quasi-periodic
regime may end before its end time once the dissipation rate over the whole periods of its window
so far is converged and the regime is not changing.

The window is the one the tables measure: the last ``window_periods`` periods before the end time.
From its start on, at the end of every whole period, the rule looks at the per-period blocks of
P_diss (the dissipated energy's increment over each period) and at the per-period amplitudes of the
wall force (F_x, F_y), and stops the run when all of these hold (docs/validation.md, "How long a
window the runs need", gives the measurements the defaults come from):

* at least ``min_periods`` whole periods of the window are done;
* the 95 % half-width of the block mean (Student's t, widened by sqrt((1 + rho)/(1 - rho)) for a
  positive lag-1 autocorrelation rho, as for the mean of an AR(1) series) is below ``ci_share`` of
  the mean;
* the blocks are not correlated: lag-1 autocorrelation at most ``max_lag1`` (a swirl that is
  still building gives +0.9 to +1.0; independent blocks about -1/n);
* no trend: the least-squares trend across the blocks changes P_diss by at most ``max_drift`` of
  its mean;
* the regime is not changing: every period's amp(F_y)/amp(F_x) on the same side of
  ``swirl_ratio`` and its logarithm growing by at most ``max_growth`` per period (a planar
  residue below ``swirl_ratio`` may decay at any rate; one below RATIO_FLOOR has no growth rate
  to speak of).

The rule looks again at every period and its lag-1 estimate rests on few blocks (its standard
deviation is about 1/sqrt(n)): the interval is a nominal 95 %, and the stop's real coverage lower;
the drift and regime checks, not the interval, are what keep a developing window going.

Pure numpy on the recorded series: :func:`assess` decides, :class:`WindowStop` asks it at each
period's end in the loop.
"""
from __future__ import annotations

import math

import numpy as np

from solver.case.schema import EARLY_STOP_SCHEMA
from solver.util.blocks import (amplitude_ratios, block_statistics, per_period_amplitude,
                                 period_blocks, ratio_growth)

# The rule's keys and defaults (the case key early_stop).  The swirl threshold and the growth bound
# are the post-processing's (solver.post.swirl: REGIME_DEFAULTS["transverse_ratio"] and
# ESTABLISHED_GROWTH).
DEFAULTS = {k: default for k, (_, _, default) in EARLY_STOP_SCHEMA.items()}
# amp(F_y)/amp(F_x) below this in every period of the window: no transverse response to speak of
# (the seed perturbation's residue in a viscous planar flow is 0.006-0.01 at N = 20)
RATIO_FLOOR = 1e-3


def window_start(end_time, period, rule):
    """Start time [s] of the measuring window (never before t = 0; a refined run's, never before
    its switch: WindowStop)."""
    return max(0.0, end_time - rule["window_periods"] * period)


def assess(t, e_diss, fx, fy, period, t_start, rule, widen=True):
    """Whether the run may stop now: a dict with ``stop`` (bool), ``reason`` (one line: why it
    stops, or the first condition that does not hold yet), the number of whole periods ``n`` of
    the window so far and the measures (``mean_W``, ``ci95_share``, ``lag1``, ``drift``,
    ``ratio``, ``growth``).  ``widen=False``: the interval of independent blocks, not widened for
    their correlation (for measuring what the widening does; the loop always widens)."""
    t = np.asarray(t, dtype=float)
    n = int(math.floor((t[-1] - t_start) / period + 1e-9)) if t.size and t[-1] >= t_start else 0
    out = {"stop": False, "n": n}
    if n < max(int(rule["min_periods"]), 3):
        out["reason"] = f"{n} whole periods of the window (at least {rule['min_periods']})"
        return out
    st = block_statistics(period_blocks(t, e_diss, period, t_start, n))
    # the interval of independent blocks, widened for a positive lag-1 correlation rho as the
    # variance of an AR(1) mean is: sqrt((1 + rho) / (1 - rho))
    rho = min(max(st["lag1"], 0.0), 0.99) if widen and np.isfinite(st["lag1"]) else 0.0
    share = (st["ci95"] / st["mean"] * math.sqrt((1 + rho) / (1 - rho)) if st["mean"] > 0
             else math.inf)
    m = t >= t_start - 1e-9 * period
    k, ax = per_period_amplitude(t[m], np.asarray(fx, dtype=float)[m], period, t_start)
    _, ay = per_period_amplitude(t[m], np.asarray(fy, dtype=float)[m], period, t_start)
    r = amplitude_ratios(ax[:n], ay[:n])
    ratio, growth = ratio_growth(k, r)
    out.update(mean_W=st["mean"], ci95_share=share, lag1=st["lag1"], drift=st["drift"],
               ratio=ratio, growth=growth)
    side = r > rule["swirl_ratio"]
    # a planar window whose transverse residue decays, or is too small to have a growth rate
    # (F_y zero, or round-off: its sign of growth would be noise)
    planar_decay = (not side.any()) and ((np.isfinite(growth) and growth < 0)
                                         or float(np.max(r)) < RATIO_FLOOR)
    checks = (
        (share < rule["ci_share"],
         f"95 % interval of the mean +-{100 * share:.2f} % (below {100 * rule['ci_share']:g} %)"
         + (f", widened for the lag-1 {st['lag1']:+.2f}" if rho > 0 else "")),
        (st["lag1"] <= rule["max_lag1"],
         f"blocks correlated: lag-1 {st['lag1']:+.2f} (at most {rule['max_lag1']:+g})"),
        (abs(st["drift"]) <= rule["max_drift"],
         f"P_diss drifts {100 * st['drift']:+.2f} % across the blocks "
         f"(at most +-{100 * rule['max_drift']:g} %)"),
        (side.all() or not side.any(),
         f"amp(F_y)/amp(F_x) crosses {rule['swirl_ratio']:g} within the window (regime changing)"),
        (planar_decay or (np.isfinite(growth) and abs(growth) <= rule["max_growth"]),
         f"transverse response developing: amp(F_y)/amp(F_x) {ratio:.2f}, "
         f"{100 * growth:+.1f} %/T (at most +-{100 * rule['max_growth']:g} %/T)"),
    )
    for ok, why in checks:
        if not ok:
            out["reason"] = why
            return out
    out["stop"] = True
    out["reason"] = (f"P_diss converged over the window's first {n} periods: "
                     f"{st['mean']:.4g} W +-{100 * share:.2f} % (95 %"
                     + (", widened for" if rho > 0 else ";") + f" lag-1 {st['lag1']:+.2f}), "
                     f"drift {100 * st['drift']:+.2f} %, amp(F_y)/amp(F_x) {ratio:.2f} "
                     f"({'swirling' if side.all() else 'planar'}, {100 * growth:+.1f} %/T)")
    return out


class WindowStop:
    """The loop's check, once per whole period of the window (``due``), from the recorded series."""

    def __init__(self, case):
        self.rule = case.early_stop
        self.period = case.period
        self.t_start = window_start(case.end_time, case.period, self.rule) if self.rule else None
        sf = getattr(case, "start_from", None)
        if self.rule and sf is not None and sf["time"] > self.t_start:
            # a refined run: the window holds none of the parent's coarse periods; it starts at
            # the first edge of the end-aligned grid after the parent's instant (which may lie
            # TIME_TOLERANCE from the time the case names)
            from solver.runtime.parent import TIME_TOLERANCE
            k = math.ceil((sf["time"] - self.t_start) / self.period + TIME_TOLERANCE - 1e-9)
            self.t_start += k * self.period
        self.checked = 0  # whole periods of the window already assessed
        self.result = None

    def due(self, t):
        """Whether the sample at ``t`` is the first to close a whole period of the window not yet
        assessed (on the sample grid: exactly at the period's end; a window whose edges fall between
        samples is assessed at the first sample after each edge)."""
        if self.rule is None:
            return False
        n = math.floor((t - self.t_start) / self.period + 1e-9)
        if n < 1 or n <= self.checked:
            return False
        self.checked = n
        return True

    def __call__(self, series):
        """Assess the window on the recorded series; True when the run is to stop now."""
        self.result = assess(series["t"], series["E_diss"], series["F_x"], series["F_y"],
                             self.period, self.t_start, self.rule)
        return self.result["stop"]
