"""Wendland C2 kernel in 3-D with support radius 2h (docs/model.md §1).

W(r, h) = alpha (1 - q/2)^4 (2q + 1), q = r/h, alpha = 21 / (16 pi h^3), W = 0 for q >= 2.
grad_i W_ij = F(r) (r_i - r_j) with F(r) = -5 alpha / h^2 (1 - q/2)^3 (no 1/r singularity).
"""
import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def wendland_alpha(h):
    return 21.0 / (16.0 * math.pi * h * h * h)


@nb.njit(cache=True, inline="always")
def wendland_pair(r, inv_h, aw, af, zero, half, one, two):
    """(W, F) for one pair with precomputed constants: aw = alpha, af = -5 alpha / h^2.

    zero, half, one, two: the literals in the working precision of the caller (a float64 literal
    would promote a float32 pair loop to float64, see records.loop_constants).

    Used in the pair loops, where the divisions of ``wendland_w`` per pair would cost more than the
    rest of the kernel evaluation.  Both are exactly 0 for r >= 2h (t is clamped at 0), so a pair
    loop over a Verlet list (which holds pairs up to 2h + skin) needs no "r < 2h" branch: every
    contribution carries a factor W or F.  Dropping that unpredictable branch made loop B 1.8x
    faster at N = 10.
    """
    q = r * inv_h
    t = max(one - half * q, zero)
    t3 = t * t * t
    return aw * t3 * t * (two * q + one), af * t3


@nb.njit(cache=True, inline="always")
def _wendland(r, h):
    """(W, F) at distance r, (0, 0) outside the support."""
    if r >= 2.0 * h:
        return 0.0, 0.0
    alpha = wendland_alpha(h)
    return wendland_pair(r, 1.0 / h, alpha, -5.0 * alpha / (h * h), 0.0, 0.5, 1.0, 2.0)


@nb.njit(cache=True, inline="always")
def wendland_w(r, h):
    """Kernel value W(r, h) [1/m^3]."""
    return _wendland(r, h)[0]


@nb.njit(cache=True, inline="always")
def wendland_gradient_factor(r, h):
    """F(r) with grad_i W_ij = F(r) * (r_i - r_j) [1/m^5]; F <= 0."""
    return _wendland(r, h)[1]


@nb.njit(cache=True)
def _wendland_array(r, h, which):
    """W (which = 0) or F (which = 1) of every distance in r."""
    out = np.empty_like(r)
    for k in range(r.size):
        out[k] = _wendland(r[k], h)[which]
    return out


@nb.njit(cache=True)
def wendland_w_array(r, h):
    return _wendland_array(r, h, 0)


@nb.njit(cache=True)
def wendland_gradient_factor_array(r, h):
    return _wendland_array(r, h, 1)


def wendland_constants(h):
    """(inv_h, aw, af) for ``wendland_pair``."""
    alpha = 21.0 / (16.0 * math.pi * h ** 3)
    return 1.0 / h, alpha, -5.0 * alpha / h ** 2
