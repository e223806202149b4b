"""Grid convergence: the observed order, Richardson extrapolation and the grid-convergence index
(Roache; the three-grid procedure of Celik et al. 2008, J. Fluids Eng. 130, 078001), and the
Pareto front of a cost/error trade-off."""
from __future__ import annotations

import math

import numpy as np


def observed_order(h, f, max_iter=200, tol=1e-12):
    """Observed order of convergence p from three solutions f on grids of spacing h (any order of
    the inputs; the three finest are used if more are given).  Non-constant refinement ratios are
    handled by Celik's fixed-point iteration.  Returns (p, oscillatory) where oscillatory is True
    when the differences change sign (p is then from |ratios| and less meaningful)."""
    h, f = _three_finest(h, f)
    h1, h2, h3 = h
    f1, f2, f3 = f
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = f2 - f1, f3 - f2
    if e21 == 0.0 or e32 == 0.0:
        return math.nan, False
    s = 1.0 if e32 / e21 > 0 else -1.0
    p = abs(math.log(abs(e32 / e21))) / math.log(r21)
    for _ in range(max_iter):
        try:
            q = math.log((r21 ** p - s) / (r32 ** p - s))
        except (ValueError, ZeroDivisionError):
            return math.nan, s < 0
        p_new = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
        if abs(p_new - p) < tol:
            p = p_new
            break
        p = p_new
    return p, s < 0


def richardson(h, f, p=None):
    """Richardson-extrapolated value and the fine-grid GCI (safety factor 1.25) from the three
    finest solutions: returns dict(p, f_extrapolated, gci_fine, e_approx, oscillatory)."""
    hh, ff = _three_finest(h, f)
    osc = False
    if p is None:
        p, osc = observed_order(hh, ff)
    f1, f2 = ff[0], ff[1]
    r21 = hh[1] / hh[0]
    if not (p > 0) or math.isnan(p):
        return {"p": p, "f_extrapolated": math.nan, "gci_fine": math.nan,
                "e_approx": abs((f1 - f2) / f1) if f1 else math.nan, "oscillatory": osc}
    rp = r21 ** p
    f_ext = (rp * f1 - f2) / (rp - 1.0)
    e_a = abs((f1 - f2) / f1) if f1 else math.nan
    return {"p": p, "f_extrapolated": f_ext, "gci_fine": 1.25 * e_a / (rp - 1.0),
            "e_approx": e_a, "oscillatory": osc}


def _three_finest(h, f):
    h = np.asarray(h, dtype=float)
    f = np.asarray(f, dtype=float)
    if h.size < 3 or h.size != f.size:
        raise ValueError("need three (or more) grid spacings and as many solutions")
    o = np.argsort(h)[:3]
    return h[o], f[o]


def pareto_front(cost, error):
    """Indices of the non-dominated points (lower cost and lower error are better), by cost."""
    cost = np.asarray(cost, dtype=float)
    error = np.asarray(error, dtype=float)
    idx = [i for i in np.argsort(cost, kind="stable") if np.isfinite(cost[i]) and np.isfinite(error[i])]
    front, best = [], math.inf
    for i in idx:
        if error[i] < best:
            front.append(int(i))
            best = error[i]
    return front
