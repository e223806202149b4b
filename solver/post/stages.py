"""The four stages of a resonant sloshing transient (the seed paper's Sec. III-B; docs/campaign.md,
"Transient stages"): where each ends, and the energy exchanged in each."""
from __future__ import annotations

import numpy as np

from solver.post.defaults import SWIRL_PERSIST, SWIRL_RATIO
from solver.post.signals import per_period_amplitude, period_means
from solver.post.swirl import swirl_onset

STAGE_DROP = 0.10  # a maximum of the period-mean E_M ends stage I if E_M then falls by this fraction
STAGE_FLOOR = 0.5  # stage II ends where the mean E_M first comes within floor * drop * max (5 %)
# of its minimum: above the 1-2 % (std) scatter of the period means on the floor of a planar run
STAGE_QUASI_TOL = 0.10  # stage IV is quasi-periodic once amp(F_y) stays within this of its end value


def transient_stages(t, e_m, w_nf, fx, fy, period, drop=STAGE_DROP, swirl_ratio=SWIRL_RATIO,
                     swirl_persist=SWIRL_PERSIST, quasi_tol=STAGE_QUASI_TOL, floor=STAGE_FLOOR):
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
    if len(tc) >= 3:
        i_max, e_max = _stage_i_end(em, drop)
        if i_max is not None:
            out["t_I"] = float(tc[i_max] / period)
            j_end = _stage_ii_end(em, i_max, e_max, drop, floor)
            if j_end is not None:
                out["t_II"] = float(tc[j_end] / period)
    if out["t_II"] == out["t_II"]:
        out["t_III"], out["t_IV"] = _stage_iii_iv_ends(t, fx, fy, period, out["t_II"], swirl_ratio,
                                                       swirl_persist, quasi_tol)
    out.update(stage_energies(t, w_nf, e_m, [out[k] * period for k in ("t_I", "t_II", "t_III")]))
    return out


def _stage_i_end(em, drop):
    """(index of the period-mean maximum that ends stage I, or None where none does; the largest
    mean so far): the first maximum after which the mean falls by ``drop`` of it."""
    e_max, i_max = em[0], 0
    for i in range(1, len(em)):
        if em[i] > e_max:
            e_max, i_max = em[i], i
        elif e_max > 0 and em[i] < (1.0 - drop) * e_max:
            return i_max, e_max
    return None, e_max


def _stage_ii_end(em, i_max, e_max, drop, floor):
    """The index of the period whose mean ends stage II (None: not reached): where the mean first
    comes within ``floor`` x ``drop`` x ``e_max`` of the minimum after ``i_max``."""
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
        return next(j for j in range(i_max, j_min + 1) if em[j] <= level)
    return None


def _stage_iii_iv_ends(t, fx, fy, period, t_ii, swirl_ratio, swirl_persist, quasi_tol):
    """(t_III, t_IV) in periods, nan where not reached: the swirl onset after ``t_ii`` and the
    start of the quasi-periodic stretch of amp(F_y) after it."""
    nan = float("nan")
    t2 = t_ii * period
    m = t >= t2
    onset = swirl_onset(t[m] - t2, np.asarray(fx)[m], np.asarray(fy)[m], period, swirl_ratio,
                        swirl_persist)
    if onset is None:
        return nan, nan
    t_iii = t_ii + onset
    k, ay = per_period_amplitude(t, fy, period)
    ref = ay[-5:].mean() if len(ay) >= 5 else nan
    for i in range(len(k) - 5):  # a quasi-periodic stretch of at least 5 periods
        if k[i] >= t_iii and np.all(np.abs(ay[i:] - ref) <= quasi_tol * ref):
            return t_iii, float(k[i])
    return t_iii, nan


def stage_energies(t, w_nf, e_m, bounds):
    """The work of the tank W_NF_<stage>_J and the change of E_M dE_M_<stage>_J [J] in each stage,
    from the ends ``bounds`` [s] of stages I-III (nan: not reached)."""
    nan = float("nan")
    out = {}
    t = np.asarray(t, dtype=float)
    w = np.asarray(w_nf, dtype=float)
    e = np.asarray(e_m, dtype=float)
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
