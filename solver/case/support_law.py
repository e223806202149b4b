"""The measured period error of sloshing mode (1,0) and the `auto` kernel-support rule.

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

# Fitted per tank on water with free-slip walls, mode (1,0) of a/H = 0.02-0.027, 4 s of free
# decay, N = 5-12 (the fit range; N = 4 is in the table, not in the fit: the 2.7 dx series turns
# there): the seed paper's tank (L = W = 0.5901 m, H = 0.2998 m) and a non-square one
# (0.4 x 0.2 m, H = 0.15 m).  The rule asks the target of both; a case's expected sigma1 uses the
# paper tank's law (the other tank's errors are 0-1.5 % more negative, docs/validation.md).
# rms of the fits: paper 0.19 / 0.06 / 0.03 %, non-square 0.62 / 0.28 / 0.08 % of the period
# (2.7 / 3.0 / 3.3 dx; the non-square tank's 2.7 and 3.0 dx series scatter by +-1 %).
SUPPORT_LAW = {
    "paper": {
        2.7: {"e_inf": -0.03159, "b": 4.96156, "p": 4.0},
        3.0: {"e_inf": -0.03097, "b": 0.35153, "p": 1.4},
        3.3: {"e_inf": -0.0101, "b": 0.62856, "p": 1.75},
    },
    "rect": {
        2.7: {"e_inf": -0.01866, "b": -0.04826, "p": 0.5},
        3.0: {"e_inf": -0.03244, "b": 0.04645, "p": 0.5},
        3.3: {"e_inf": -0.0067, "b": 0.78484, "p": 2.45},
    },
}
FIT_RANGE = (5, 12)
AUTO_SUPPORTS = tuple(sorted(SUPPORT_LAW["paper"]))
PAPER_SUPPORT = 2.7
# Targets of the auto rule: the largest period error it accepts, by resolution.
TARGET_FINE = 0.01     # N >= 10
TARGET_COARSE = 0.015  # N < 10


def expected_period_error(N, support, tank="paper"):
    """e(N, s) from the law fitted in one tank; nan for a support the table does not have."""
    law = SUPPORT_LAW[tank].get(round(float(support), 3))
    if law is None:
        return math.nan
    return law["e_inf"] + law["b"] * float(N) ** (-law["p"])


def worst_period_error(N, support):
    """The expected error of larger magnitude over the tanks of the table."""
    errs = [expected_period_error(N, support, t) for t in SUPPORT_LAW]
    return max(errs, key=lambda e: abs(e) if e == e else -1.0)


def target(N):
    return TARGET_FINE if N >= 10 else TARGET_COARSE


def auto_kernel_support(N):
    """(support, reason): the cheapest support whose expected |period error| at N meets the target
    (1 % from N = 10 on, 1.5 % below) in both tanks of the table; if none does, the one with the
    smallest error.  Outside the measured range N = 5-12 the laws are extrapolated, and the reason
    says so."""
    errs = {s: worst_period_error(N, s) for s in AUTO_SUPPORTS}
    listing = ", ".join(f"{s:g} dx: {100 * e:+.2f} %" for s, e in errs.items())
    ok = [s for s in AUTO_SUPPORTS if abs(errs[s]) <= target(N)]
    where = ("" if FIT_RANGE[0] <= N <= FIT_RANGE[1] else
             f" (N = {N} is outside the measured range N = {FIT_RANGE[0]}-{FIT_RANGE[1]}: the "
             "laws are extrapolated)")
    if ok:
        s = min(ok)
        why = (f"2h = {s:g} dx: the cheapest support whose expected period error of mode (1,0) "
               f"meets the {100 * target(N):g} % target at N = {N} in both measured tanks (worst "
               f"of the two: {listing}){where}")
    else:
        s = min(AUTO_SUPPORTS, key=lambda x: abs(errs[x]))
        why = (f"2h = {s:g} dx: no support meets the {100 * target(N):g} % target at N = {N} in "
               f"both measured tanks; the one with the smallest expected period error (worst of "
               f"the two: {listing}){where}")
    return s, why
