"""The measured period error of sloshing mode (1,0) and the `auto` kernel-support rule (issue 14).

The error law e(N, s) = T_SPH / T_theory - 1 = e_inf(s) + b(s) N^-p(s) per kernel support
s = 2h/dx is fitted on the free-decay table reference_results/decay/decay.csv (command:
``python -m solver.decay sweep`` then ``report``; docs/validation.md "Numerical natural frequency
and damping").  e_inf is the quadrature error of the particle sums at a fixed ratio h/dx: it does
not vanish when N grows at fixed s (Quinlan, Basa & Lastiwka 2006, Int. J. Numer. Meth. Eng. 66,
2064: the discretisation part of the SPH truncation error depends on dx/h, not on h); b N^-p
collects the smoothing and the truncated-kernel layers at the walls and the free surface.

No numbers are computed here from a run: this module holds the fitted coefficients and the rule,
and tests/test_fidelity.py refits the committed table and checks that they agree.
"""
from __future__ import annotations

import math

# Fitted on the paper's tank (L = W = 0.5901 m, H = 0.2998 m), water, free-slip walls, mode (1,0)
# of 6 mm, 4 s of free decay, N = 5-12 (the fit range; N = 4 is in the table, not in the fit:
# the 2.7 dx series turns there).  rms of the fit: 0.19 / 0.06 / 0.03 % of the period.
SUPPORT_LAW = {
    2.7: {"e_inf": -0.03159, "b": 4.96156, "p": 4.0},
    3.0: {"e_inf": -0.03097, "b": 0.35153, "p": 1.4},
    3.3: {"e_inf": -0.0101, "b": 0.62856, "p": 1.75},
}
FIT_RANGE = (5, 12)
AUTO_SUPPORTS = tuple(sorted(SUPPORT_LAW))
PAPER_SUPPORT = 2.7
# Targets of the auto rule: the largest period error it accepts, by resolution.
TARGET_FINE = 0.01     # N >= 10
TARGET_COARSE = 0.015  # N < 10


def expected_period_error(N, support):
    """e(N, s) from the fitted law; nan for a support the table does not have."""
    law = SUPPORT_LAW.get(round(float(support), 3))
    if law is None:
        return math.nan
    return law["e_inf"] + law["b"] * float(N) ** (-law["p"])


def target(N):
    return TARGET_FINE if N >= 10 else TARGET_COARSE


def auto_kernel_support(N):
    """(support, reason).  Inside the measured range: the cheapest support whose expected
    |period error| at N meets the target (1 % from N = 10 on, 1.5 % below); if none does, the one
    with the smallest error.  Finer than the measured range: the paper's 2h = 2.7 dx (the law is
    not measured there; its extrapolation is quoted)."""
    errs = {s: expected_period_error(N, s) for s in AUTO_SUPPORTS}
    listing = ", ".join(f"{s:g} dx: {100 * e:+.2f} %" for s, e in errs.items())
    if N > FIT_RANGE[1]:
        return PAPER_SUPPORT, (
            f"2h = {PAPER_SUPPORT:g} dx (the seed paper's): N = {N} is finer than the measured range "
            f"of the period-error law (N = {FIT_RANGE[0]}-{FIT_RANGE[1]}); its extrapolation "
            f"(unmeasured) gives {listing}")
    ok = [s for s in AUTO_SUPPORTS if abs(errs[s]) <= target(N)]
    where = ("" if N >= FIT_RANGE[0] else
             f" (N = {N} is below the fitted range N = {FIT_RANGE[0]}-{FIT_RANGE[1]}: the law is "
             "extrapolated)")
    if ok:
        s = min(ok)
        why = (f"2h = {s:g} dx: the cheapest support whose expected period error of mode (1,0) "
               f"meets the {100 * target(N):g} % target at N = {N} ({listing}){where}")
    else:
        s = min(AUTO_SUPPORTS, key=lambda x: abs(errs[x]))
        why = (f"2h = {s:g} dx: no support meets the {100 * target(N):g} % target at N = {N}; the "
               f"one with the smallest expected period error ({listing}){where}")
    return s, why
