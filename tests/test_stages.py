"""The four stages of the transient from synthetic signals with known boundaries."""
import math

import numpy as np

from solver.post.stages import transient_stages

T = 0.9


def _signals(t1=15.0, t2=24.0, onset=40.0, level=30.0, periods=85, swirl=True, rise=True):
    """E_M with a maximum at t1 T, a minimum at t2 T, then (``rise``) a rise to a plateau; an
    oscillation at 2 sigma on top; W_NF rising in I, falling in II; F_x steady, F_y growing from
    ``onset`` T to a steady amplitude after ``level`` ... periods (``swirl``), else zero."""
    t = np.arange(0, periods * T, T / 40)
    k = t / T
    env = np.where(k < t1, k / t1, np.where(k < t2, 1.0 - 0.9 * (k - t1) / (t2 - t1), 0.1))
    if rise:
        env = np.where(k >= t2, 0.1 + 1.4 * np.clip((k - t2) / 10.0, 0, 1), env)
    e_m = 10.0 * env * (1.0 + 0.3 * np.sin(4 * math.pi * k))
    w_nf = np.cumsum(np.gradient(10.0 * env, t) * np.gradient(t)) + 0.05 * k
    fx = 20.0 * np.sin(2 * math.pi * k)
    amp = np.where(k < onset, 1e-3, np.clip((k - onset) / 6.0, 0, 1) * 12.0 + 1e-3) if swirl \
        else np.full_like(k, 1e-3)
    fy = amp * np.cos(2 * math.pi * k)
    return t, e_m, w_nf, fx, fy


def test_the_four_boundaries_are_recovered_within_a_period():
    s = transient_stages(*_signals(), T)
    assert abs(s["t_I"] - 15.0) <= 1.0, s
    assert abs(s["t_II"] - 24.0) <= 1.0, s
    # F_y/F_x > 0.3 from onset + 1.5 T (amplitude 6 of 20 at 3 periods after the onset... )
    assert 40.0 <= s["t_III"] <= 44.0, s
    assert s["t_III"] <= s["t_IV"] <= 47.0, s  # the amplitude is steady from 46 T on
    # stage energies: the tank gives energy in I and takes it back in II
    assert s["W_NF_I_J"] > 0 > s["W_NF_II_J"] and s["dE_M_I_J"] > 0 > s["dE_M_II_J"]


def test_a_flow_that_never_swirls_reports_not_reached():
    s = transient_stages(*_signals(swirl=False), T)
    assert abs(s["t_I"] - 15.0) <= 1.0 and abs(s["t_II"] - 24.0) <= 1.0
    assert math.isnan(s["t_III"]) and math.isnan(s["t_IV"])
    assert math.isnan(s["W_NF_IV_J"]) and s["W_NF_III_J"] > 0  # stage III runs to the end


def test_a_level_energy_after_stage_two_still_ends_stage_two_and_no_spurious_stage_one():
    s = transient_stages(*_signals(swirl=False, rise=False), T)  # glycerin-like
    assert abs(s["t_I"] - 15.0) <= 1.0 and abs(s["t_II"] - 24.0) <= 1.5, s
    t, e_m, w_nf, fx, fy = _signals(swirl=False)
    grow = 10.0 * np.clip(t / (30 * T), 0, 1)  # E_M only grows: no maximum, nothing reached
    s = transient_stages(t, grow, w_nf, fx, fy, T)
    assert all(math.isnan(s[k]) for k in ("t_I", "t_II", "t_III", "t_IV")), s
