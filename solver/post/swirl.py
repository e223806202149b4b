"""Swirl of the horizontal force (F_x, F_y): its onset, its sense of rotation (whole run and per
forcing period) and the regime of the forced response (planar, swirling, irregular)."""
from __future__ import annotations

import math

import numpy as np

from solver.post.defaults import SWIRL_PERSIST, SWIRL_RATIO, WINDOW_PERIODS
from solver.post.signals import per_period_amplitude
from solver.util.blocks import amplitude_ratios, ratio_growth


def swirl_onset(t, fx, fy, period, ratio=SWIRL_RATIO, persist=SWIRL_PERSIST):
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


REGIME_DEFAULTS = {
    "window_periods": WINDOW_PERIODS,  # the late window the regime is judged on (the last periods)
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


ESTABLISHED_GROWTH = 0.03  # [1/period]: |d ln(amp F_y / amp F_x)/dt| below this over five
# periods is a regime that has settled; the committed N = 12 -> 14 runs measure 0.07-0.12 while
# the swirl develops and |0.002-0.008| once it has (docs/validation.md, "Refinement")
GROWTH_PERIODS = 5


def transverse_growth(t, fx, fy, period, t_from, t_to, min_periods=3):
    """(mean amp(F_y)/amp(F_x), growth of its logarithm per period) over the whole forcing
    periods between ``t_from`` and ``t_to``: whether the transverse response (the swirl, or a
    planar wave turning into one) is still developing there; (nan, nan) with fewer than
    ``min_periods`` periods."""
    t = np.asarray(t, dtype=float)
    m = (t >= t_from - 1e-9 * period) & (t <= t_to + 1e-9 * period)
    if m.sum() < 4:
        return math.nan, math.nan
    k, ax = per_period_amplitude(t[m], np.asarray(fx, dtype=float)[m], period, t_from)
    _, ay = per_period_amplitude(t[m], np.asarray(fy, dtype=float)[m], period, t_from)
    if min(len(ax), len(ay)) < min_periods:
        return math.nan, math.nan
    return ratio_growth(k, amplitude_ratios(ax, ay))


def developing_note(ratio, growth, where):
    """A one-line note when the transverse response still grows (or decays) by more than
    ESTABLISHED_GROWTH per period ``where`` (e.g. "at the window's start"), else None.  A
    transverse residue below the planar threshold that decays is a planar flow settled: no note."""
    if not (np.isfinite(growth) and abs(growth) > ESTABLISHED_GROWTH):
        return None
    if growth < 0 and ratio < REGIME_DEFAULTS["transverse_ratio"]:
        return None
    return (f"regime still developing {where}: amp(F_y)/amp(F_x) = {ratio:.2f}, "
            f"{100 * growth:+.1f} %/T over {GROWTH_PERIODS} periods "
            f"(established: within +-{100 * ESTABLISHED_GROWTH:g} %/T)")
