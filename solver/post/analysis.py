"""Pure functions on result time series: periods, decay rates, linear theory (docs/model.md §10).

Nothing here runs the solver; everything takes numpy arrays and numbers.
"""
from __future__ import annotations

import math

import numpy as np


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


# ----------------------------------------------------------------------------------------------
# Campaign analysis: dissipation rate, swirl onset and direction, Reynolds number.

def window_mask(t, t_end, window):
    """Samples with t_end - window <= t <= t_end."""
    t = np.asarray(t, dtype=float)
    return (t >= t_end - window - 1e-12) & (t <= t_end + 1e-12)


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


def _full_periods(t, period, t0=0.0):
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
    for k, m in _full_periods(t, period, t0):
        ks.append(k)
        amps.append(0.5 * (x[m].max() - x[m].min()))
    return np.asarray(ks), np.asarray(amps)


def swirl_onset(t, fx, fy, period, ratio=0.3, persist=3):
    """Swirl onset in forcing periods, or None for a flow that stays planar.

    The transverse force F_y grows from round-off (or the symmetry-breaking perturbation) when the
    planar wave turns into a swirling one.  Onset = start of the first forcing period from which
    amp(F_y)/amp(F_x) per period exceeds ``ratio`` for at least ``persist`` consecutive periods.
    """
    k, ax = per_period_amplitude(t, fx, period)
    _, ay = per_period_amplitude(t, fy, period)
    if len(k) == 0:
        return None
    r = ay / np.maximum(ax, 1e-300)
    run = 0
    for i, above in enumerate(r > ratio):
        run = run + 1 if above else 0
        if run >= persist:
            return float(k[i - persist + 1])
    return None


def rotation_direction(fx, fy, t=None, t_from=None, min_fraction=0.05):
    """'anticlockwise' or 'clockwise' (seen from above, +z towards the viewer, x right, y up) for
    the orbit of the horizontal force (F_x, F_y), from its signed swept area
    A = 1/2 sum (F_x dF_y - F_y dF_x) after ``t_from``; 'none' when |A| is below ``min_fraction``
    of the area swept by a circular orbit of the same RMS radius and path length (a planar,
    back-and-forth orbit; 5 % is an ellipse of axis ratio ~ 1:45)."""
    fx = np.asarray(fx, dtype=float)
    fy = np.asarray(fy, dtype=float)
    if t is not None and t_from is not None:
        m = np.asarray(t) >= t_from
        fx, fy = fx[m], fy[m]
    if len(fx) < 3:
        return "none"
    fx = fx - fx.mean()
    fy = fy - fy.mean()
    area = 0.5 * np.sum(fx[:-1] * np.diff(fy) - fy[:-1] * np.diff(fx))
    # reference: the area swept by the same number of turns on a circle of the RMS radius
    r2 = np.mean(fx ** 2 + fy ** 2)
    turns = np.sum(np.hypot(np.diff(fx), np.diff(fy))) / (2 * math.pi * math.sqrt(r2) + 1e-300)
    ref = math.pi * r2 * max(turns, 1e-300)
    if abs(area) < min_fraction * ref:
        return "none"
    return "anticlockwise" if area > 0 else "clockwise"


# ----------------------------------------------------------------------------------------------
# Grid convergence: observed order, Richardson extrapolation, grid-convergence index
# (Roache; the three-grid procedure of Celik et al. 2008, J. Fluids Eng. 130, 078001).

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


# ----------------------------------------------------------------------------------------------
# Ensembles of realizations: statistics of a small sample.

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


# ----------------------------------------------------------------------------------------------
# Regimes of the forced response: planar, swirling, irregular.

REGIME_DEFAULTS = {
    "window_periods": 20.0,   # the late window the regime is judged on (the last periods)
    "transverse_ratio": 0.3,  # planar below this median amp(F_y)/amp(F_x) per period ...
    "steady_fraction": 0.8,   # swirling: this fraction of the periods turn the same way ...
    "modulation": 0.35,       # ... and the per-period horizontal amplitude varies less (std/mean)
    "min_area_fraction": 0.05,  # a period whose orbit area is below this of a circle's is "flat"
}


def per_period_rotation(t, fx, fy, period, t0=0.0, min_fraction=0.05):
    """(period index, sense per period: +1 anticlockwise, -1 clockwise, 0 flat) of the force orbit,
    from its signed swept area in each full period against that of a circle of the same RMS radius."""
    t = np.asarray(t, dtype=float)
    fx = np.asarray(fx, dtype=float)
    fy = np.asarray(fy, dtype=float)
    n = int(math.floor((t[-1] - t0) / period + 1e-9))
    ks, senses = [], []
    for k in range(n):
        m = (t >= t0 + k * period - 1e-12) & (t <= t0 + (k + 1) * period + 1e-12)
        if m.sum() < 4:
            continue
        x = fx[m] - fx[m].mean()
        y = fy[m] - fy[m].mean()
        area = 0.5 * np.sum(x[:-1] * np.diff(y) - y[:-1] * np.diff(x))
        ref = math.pi * np.mean(x ** 2 + y ** 2)
        ks.append(k)
        senses.append(0 if abs(area) < min_fraction * ref else (1 if area > 0 else -1))
    return np.asarray(ks), np.asarray(senses)


def classify_regime(t, fx, fy, period, **thresholds):
    """The regime of the horizontal force (F_x, F_y) over the last ``window_periods`` periods.

    Measures, per full forcing period of the window: r = amp(F_y)/amp(F_x) (half peak-to-peak),
    the sense of rotation of the orbit (signed area, :func:`per_period_rotation`), and the
    horizontal amplitude a = max |F_h - mean| (the orbit's radius; its modulation is
    std(a)/mean(a) over the periods).

    * ``planar``: median r < transverse_ratio (the transverse force stays small);
    * ``swirling``: median r >= transverse_ratio, at least steady_fraction of the periods turn the
      same way, and the modulation of a is below ``modulation``;
    * ``irregular``: a transverse response whose sense switches or whose amplitude modulates
      strongly.

    Returns a dict: regime, the measures, and the sense of the swirl (anticlockwise / clockwise /
    none).  Fewer than 3 full periods in the window: regime 'undetermined'.
    """
    th = dict(REGIME_DEFAULTS, **thresholds)
    t = np.asarray(t, dtype=float)
    t0 = max(0.0, t[-1] - th["window_periods"] * period)
    m = t >= t0 - 1e-12
    tw, fxw, fyw = t[m], np.asarray(fx, dtype=float)[m], np.asarray(fy, dtype=float)[m]
    _, ax = per_period_amplitude(tw, fxw, period, t0)
    _, ay = per_period_amplitude(tw, fyw, period, t0)
    radius = np.hypot(fxw - fxw.mean(), fyw - fyw.mean())
    ah = np.asarray([radius[(tw >= t0 + k * period - 1e-12) & (tw < t0 + (k + 1) * period - 1e-12)].max()
                     for k in range(len(ax))]) if len(ax) else np.zeros(0)
    _, sense = per_period_rotation(tw, fxw, fyw, period, t0, th["min_area_fraction"])
    out = {"regime": "undetermined", "transverse_ratio": math.nan, "steady_fraction": math.nan,
           "modulation": math.nan, "sense": "none", "periods": int(len(ax))}
    if len(ax) < 3 or len(sense) < 3:
        return out
    r = float(np.median(ay / np.maximum(ax, 1e-300)))
    n_pos, n_neg = int(np.sum(sense > 0)), int(np.sum(sense < 0))
    steady = max(n_pos, n_neg) / len(sense)
    mean_h = float(np.mean(ah))
    modulation = float(np.std(ah) / mean_h) if mean_h > 0 else math.nan
    out.update(transverse_ratio=r, steady_fraction=steady, modulation=modulation,
               sense="anticlockwise" if n_pos > n_neg else ("clockwise" if n_neg > n_pos else "none"))
    if r < th["transverse_ratio"]:
        out["regime"] = "planar"
        out["sense"] = "none"
    elif steady >= th["steady_fraction"] and modulation < th["modulation"]:
        out["regime"] = "swirling"
    else:
        out["regime"] = "irregular"
    return out


def quasi_periodic(p_diss, p_input, tolerance=0.1):
    """Whether the window is quasi-periodic: the mean input power and P_diss agree within
    ``tolerance`` of P_diss (in a quasi-periodic regime E_M returns to its level each period, so
    the two routes of the energy balance give the same power)."""
    if not (np.isfinite(p_diss) and np.isfinite(p_input)) or p_diss == 0:
        return False
    return abs(p_input - p_diss) <= tolerance * abs(p_diss)


# -- the four stages of the transient (the seed paper's Sec. III-B) ----------------------
STAGE_DROP = 0.10  # a maximum of the period-mean E_M ends stage I if E_M then falls by this fraction
STAGE_FLOOR = 0.5  # stage II ends where the mean E_M first comes within floor * drop * max (5 %)
# of its minimum: above the 1-2 % (std) scatter of the period means on the floor of a planar run
STAGE_QUASI_TOL = 0.10  # stage IV is quasi-periodic once amp(F_y) stays within this of its end value


def period_means(t, x, period, t0=0.0):
    """(centre times, mean of x over each full forcing period [t0 + kT, t0 + (k+1)T))."""
    x = np.asarray(x, dtype=float)
    tc, xm = [], []
    for k, m in _full_periods(t, period, t0):
        tc.append(t0 + (k + 0.5) * period)
        xm.append(x[m].mean())
    return np.asarray(tc), np.asarray(xm)


def transient_stages(t, e_m, w_nf, fx, fy, period, drop=STAGE_DROP, swirl_ratio=0.3,
                     swirl_persist=3, quasi_tol=STAGE_QUASI_TOL, floor=STAGE_FLOOR):
    """The ends of the four stages of a resonant sloshing transient, in forcing periods (nan:
    not reached), and the energy exchanged in each (docs/campaign.md, "Transient stages").

    On the per-period means of the mechanical energy E_M - E_M(0) (the energy of the motion; the
    oscillation within a period averaged out):
    * t_I: end of stage I (growth while the tank does positive work): the first maximum of the
      mean E_M after which it falls by at least ``drop`` of that maximum;
    * t_II: end of stage II (energy returned to the tank): the minimum of the mean E_M after t_I,
      before it rises again above that minimum by ``drop`` of the stage-I maximum (or, for a flow
      whose E_M then stays level, as glycerin's, the minimum before the end), taken where the mean
      E_M first comes within ``floor`` x ``drop`` of the stage-I maximum above that minimum (the
      start of a level floor); not a minimum in the last two periods (E_M still falling);
    * t_III: end of stage III (transverse waves, breaking) = the swirl onset (``swirl_onset``: the
      transverse force amplitude above ``swirl_ratio`` of the longitudinal one for
      ``swirl_persist`` periods), after t_II;
    * t_IV: start of the quasi-periodic swirl: the first period from which the per-period
      amplitude of F_y stays within ``quasi_tol`` of its mean over the last five periods, for at
      least five periods before the end.
    Each "not reached" is nan, and every later boundary is then nan too.  Energies [J], per stage
    (from the start of the run to t_I, t_I to t_II, t_II to t_III, t_III to the end; a stage whose
    end is not reached runs to the end of the run, a stage whose start is not reached is nan): the
    work of the tank W_NF and the change of E_M.
    """
    t = np.asarray(t, dtype=float)
    nan = float("nan")
    e_m = np.asarray(e_m, dtype=float) - float(np.asarray(e_m)[0])  # the energy of the motion
    tc, em = period_means(t, e_m, period)
    out = {"t_I": nan, "t_II": nan, "t_III": nan, "t_IV": nan}
    e_max = 0.0
    if len(tc) >= 3:
        e_max, i_max = em[0], 0
        for i in range(1, len(em)):
            if em[i] > e_max:
                e_max, i_max = em[i], i
            elif e_max > 0 and em[i] < (1.0 - drop) * e_max:
                out["t_I"] = float(tc[i_max] / period)
                break
        if out["t_I"] == out["t_I"]:
            j_min = i_max
            for j in range(i_max, len(em)):
                if em[j] < em[j_min]:
                    j_min = j
                if em[j] > em[j_min] + drop * e_max:
                    break
            # a minimum at the very end is not the end of stage II (E_M still falling); on a
            # level floor (glycerin) stage II ends where the floor is first reached
            if j_min < len(em) - 2:
                level = em[j_min] + floor * drop * e_max
                j_end = next(j for j in range(i_max, j_min + 1) if em[j] <= level)
                out["t_II"] = float(tc[j_end] / period)
    if out["t_II"] == out["t_II"]:
        t2 = out["t_II"] * period
        m = t >= t2
        onset = swirl_onset(t[m] - t2, np.asarray(fx)[m], np.asarray(fy)[m], period, swirl_ratio,
                            swirl_persist)
        if onset is not None:
            out["t_III"] = out["t_II"] + onset
            k, ay = per_period_amplitude(t, fy, period)
            ref = ay[-5:].mean() if len(ay) >= 5 else nan
            for i in range(len(k) - 5):  # a quasi-periodic stretch of at least 5 periods
                if k[i] >= out["t_III"] and np.all(np.abs(ay[i:] - ref) <= quasi_tol * ref):
                    out["t_IV"] = float(k[i])
                    break
    # energies exchanged per stage
    w = np.asarray(w_nf, dtype=float)
    e = np.asarray(e_m, dtype=float)
    bounds = [out[k] * period for k in ("t_I", "t_II", "t_III")]
    # a stage runs to the next boundary, or to the end of the run if that is not reached
    spans = []
    starts = [0.0] + bounds
    for s_i in range(4):
        a = starts[s_i]
        b = bounds[s_i] if s_i < 3 else t[-1]
        if s_i < 3 and b != b and a == a:
            b = t[-1]
        spans.append((a, b))
    names = ("I", "II", "III", "IV")
    for s, (a, b) in enumerate(spans):
        ok = a == a and b == b and b > a
        ia, ib = (int(np.searchsorted(t, a)), min(int(np.searchsorted(t, b)), len(t) - 1)) if ok \
            else (0, 0)
        out[f"W_NF_{names[s]}_J"] = float(w[ib] - w[ia]) if ok else nan
        out[f"dE_M_{names[s]}_J"] = float(e[ib] - e[ia]) if ok else nan
    return out


# -- orbit geometry (the seed paper's Fig. 5 discussion) --------------------------------
ORBIT_QUANTILE = 0.02  # the parallelogram's sides at the 2 % and 98 % quantiles (robust to impacts)
ORBIT_MIN_HEIGHT = 0.3  # height / width below which the orbit is planar (no lean, no sense): the
# swirl criterion's amp(F_y)/amp(F_x) (the coarse planar runs reach 0.02-0.1 from F_y noise)
LEAN_CLOCKWISE = -1  # the sign of the lean read as clockwise (measured: docs/campaign.md)
LEAN_SIGNIFICANCE = 2.0  # a lean within this many standard errors of zero gives no sense


def orbit_geometry(t, fx, fy, period, window_periods=20.0, quantile=ORBIT_QUANTILE,
                   min_height=ORBIT_MIN_HEIGHT, lean_clockwise=LEAN_CLOCKWISE,
                   significance=LEAN_SIGNIFICANCE):
    """The parallelogram that holds the force orbit (F_x, F_y) over the last ``window_periods``
    forcing periods (docs/campaign.md, "Orbit geometry").

    Two sides are parallel to the F_x axis, at the ``quantile`` and 1 - ``quantile`` quantiles of
    F_y: their distance is the **height** (the intensity of the transverse motion). The other two
    are parallel to the regression line of F_x on F_y (for an elliptic orbit, the diameter
    conjugate to the F_x direction: the line through the points where F_y is extreme), at the
    quantiles of F_x - c F_y: their horizontal distance is the **width**. The **lean** is the angle
    of those sides from the F_y axis, in degrees, positive when the top of the parallelogram is
    shifted towards +F_x (use the same units on both axes, e.g. F / mg).

    The sense of rotation is measured twice: from the signed swept area (``rotation_direction``,
    kinematic) and from the lean, read with the convention ``lean_clockwise`` (-1: a negative
    lean is clockwise). For an orbit F_y = b cos(w t + phi) against F_x = cos(w t) the lean has the
    sign of cos(phi) and the area the sign of -sin(phi), so the lean tells the sense only through
    the physics: the convention -1 holds when the transverse force is ahead of the quadrature
    with the longitudinal one (phi = +90 deg + delta clockwise, -90 deg + delta anticlockwise,
    delta > 0; a mirror image y -> -y maps one onto the other), as in most swirling runs measured
    (docs/campaign.md), and ``senses_agree`` says whether it did. A lean within ``significance`` standard
    errors of zero (from its spread over the periods of the window) gives no sense ('none'), nor
    does a planar orbit (height below ``min_height`` of the width: no lean either).

    Returns height, width, lean_deg, lean_se_deg, phase_deg (of the F_y fundamental relative to F_x at the
    forcing frequency), sense_area, sense_lean, senses_agree (None where either is 'none') and
    periods (the window's length actually used)."""
    t = np.asarray(t, dtype=float)
    fx = np.asarray(fx, dtype=float)
    fy = np.asarray(fy, dtype=float)
    nan = float("nan")
    out = {"height": nan, "width": nan, "lean_deg": nan, "lean_se_deg": nan, "phase_deg": nan,
           "sense_area": "none",
           "sense_lean": "none", "senses_agree": None, "periods": 0.0}
    if len(t) < 8:
        return out
    t0 = max(t[0], t[-1] - window_periods * period)
    m = t >= t0 - 1e-12
    x, y, tw = fx[m], fy[m], t[m]
    out["periods"] = float((tw[-1] - tw[0]) / period)
    if len(x) < 8:
        return out
    qlo, qhi = quantile, 1.0 - quantile
    height = float(np.quantile(y, qhi) - np.quantile(y, qlo))
    yc = y - y.mean()
    var_y = float(np.mean(yc * yc))
    c = float(np.mean((x - x.mean()) * yc) / var_y) if var_y > 0 else 0.0
    u = x - c * y
    width = float(np.quantile(u, qhi) - np.quantile(u, qlo))
    out.update(height=height, width=width)
    w = 2.0 * math.pi / period
    zx = np.sum((x - x.mean()) * np.exp(-1j * w * tw))
    zy = np.sum((y - y.mean()) * np.exp(-1j * w * tw))
    if abs(zx) > 0 and abs(zy) > 0:
        out["phase_deg"] = float(np.degrees(np.angle(zy / zx)))
    if width <= 0 or height < min_height * width:
        out["height"] = height if width > 0 else 0.0
        return out
    lean = float(np.degrees(np.arctan(c)))
    out["lean_deg"] = lean
    out["sense_area"] = rotation_direction(x, y)
    per = []  # the lean of each full period of the window: its standard error
    for _, mk in _full_periods(tw, period, tw[0]):
        yk = y[mk] - y[mk].mean()
        vk = float(np.mean(yk * yk))
        if vk > 0:
            per.append(float(np.mean((x[mk] - x[mk].mean()) * yk) / vk))
    se = float(np.std(per, ddof=1) / math.sqrt(len(per))) if len(per) >= 3 else 0.0
    out["lean_se_deg"] = float(np.degrees(np.arctan(se))) if len(per) >= 3 else nan
    if abs(c) > significance * se and c != 0.0:
        cw = (lean > 0) == (lean_clockwise > 0)
        out["sense_lean"] = "clockwise" if cw else "anticlockwise"
    if out["sense_area"] != "none" and out["sense_lean"] != "none":
        out["senses_agree"] = out["sense_area"] == out["sense_lean"]
    return out


def swirl_growth_rate(t, fx, fy, period, low=0.05, high=0.7, ratio=0.3):
    """The growth rate of the swirl [1/period]: the least-squares slope of ln amp(F_y) per forcing
    period over the first stretch (after ``t_from``) in which it climbs from ``low`` to ``high`` of
    its final level (the mean over the last five periods); nan when the flow does not end swirling
    (that level below ``ratio`` of the F_x amplitude over the same periods) or no such stretch of
    at least three periods exists (a swirl that saturates within two periods). This is
    the paper's "distance between the initial orbits": the larger the rate, the wider apart the
    first loops of the orbit."""
    k, ay = per_period_amplitude(t, fy, period)
    _, ax = per_period_amplitude(t, fx, period)
    if len(ay) < 8:
        return float("nan")
    level = float(ay[-5:].mean())
    if level <= 0 or level < ratio * float(ax[-5:].mean()):
        return float("nan")
    above_high = np.nonzero(ay >= high * level)[0]
    if len(above_high) == 0:
        return float("nan")
    end = int(above_high[0])
    below = np.nonzero(ay[:end] < low * level)[0]
    start = int(below[-1]) + 1 if len(below) else 0
    if end - start + 1 < 3 or np.any(ay[start:end + 1] <= 0):
        return float("nan")
    slope = np.polyfit(k[start:end + 1].astype(float), np.log(ay[start:end + 1]), 1)[0]
    return float(slope)
