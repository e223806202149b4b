"""The orbit of the horizontal force (the seed paper's Fig. 5 discussion; docs/campaign.md,
"Orbit geometry"): the parallelogram that holds it, its lean and sense of rotation, and the
growth rate of the swirl."""
from __future__ import annotations

import math

import numpy as np

from solver.post.defaults import SWIRL_RATIO, WINDOW_PERIODS
from solver.post.signals import full_periods, per_period_amplitude
from solver.post.swirl import rotation_direction

ORBIT_QUANTILE = 0.02  # the parallelogram's sides at the 2 % and 98 % quantiles (robust to impacts)
ORBIT_MIN_HEIGHT = 0.3  # height / width below which the orbit is planar (no lean, no sense): the
# swirl criterion's amp(F_y)/amp(F_x) (the coarse planar runs reach 0.02-0.1 from F_y noise)
LEAN_CLOCKWISE = -1  # the sign of the lean read as clockwise (measured: docs/campaign.md)
LEAN_SIGNIFICANCE = 2.0  # a lean within this many standard errors of zero gives no sense


def orbit_geometry(t, fx, fy, period, window_periods=WINDOW_PERIODS, quantile=ORBIT_QUANTILE,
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
    for _, mk in full_periods(tw, period, tw[0]):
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


def swirl_growth_rate(t, fx, fy, period, low=0.05, high=0.7, ratio=SWIRL_RATIO):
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
