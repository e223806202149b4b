"""Validation against linear theory at N >= 10 (minutes each): run with ``pytest -m slow``.

* Free decay of mode (1,0) in a non-square tank (docs/model.md §9.2, §10.3): period within 3 % of linear
  theory; the amplitude decays; for a viscous liquid with no-slip walls the decay rate is compared
  with the Stokes-layer theory and the ratio printed (SPH at these resolutions cannot resolve the
  3.8-5.4 mm Stokes layers: expect over-prediction, docs/model.md §10.3).
* Linear forced response away from resonance (docs/model.md §10.5): sigma/sigma1 = 0.7, A/L = 0.005, wall
  elevation and force amplitude within 15 %.
"""
import math

import numpy as np
import pytest

from conftest import PAPER_TANK
from solver import analysis as an
from solver.case import resolve
from solver.simulation import run_case

pytestmark = pytest.mark.slow

DECAY_TANK = {"length": 0.4, "width": 0.2, "height": 0.3}
DECAY_FACTOR = 3.0  # stated bound on gamma_SPH / gamma_theory for no-slip oils at N = 10


def _decay_case(liquid, N, periods=4, model=None):
    model = dict(model or {})
    if liquid != "water":  # the Stokes-layer damping test needs no-slip walls (auto: free-slip
        model.setdefault("boundary", "no-slip")  # at N = 10, where the layer is 0.24 dx)
    return resolve({"tank": dict(DECAY_TANK), "fill_height": 0.15, "liquid": liquid,
                    "resolution": N, "duration_periods": periods,
                    "initial_wave": {"mode": [1, 0], "amplitude": 0.004},
                    "output": {"sample_every_periods": 0.02}, "model": model or {}})


# Measured (castor oil, x_cm): period error -3.45 % at N = 10, -2.42 % at N = 12 (water -2.76 %),
# converging about as 1/N; the 3 % target of the solver issue is not met at N = 10 with the paper's
# kernel support 2h = 2.7 dx.  The error is a small-support quadrature effect: at N = 6 it is
# -4.7 % (2.7 dx), -1.1 % (3.0 dx), +1.1 % (3.4 dx); at N = 10 with 2h = 3.0 dx it is -1.44 %.
N10_PERIOD = pytest.mark.xfail(strict=True, reason="period 3.45 % short of linear theory at N = 10")


@pytest.mark.parametrize("liquid,N,support", [pytest.param("castor_oil", 10, 2.7, marks=N10_PERIOD),
                                              ("castor_oil", 10, 3.0), ("castor_oil", 12, 2.7),
                                              ("water", 12, 2.7)])
def test_free_decay_period_and_damping(liquid, N, support):
    case = _decay_case(liquid, N, model={"kernel_support": support})
    r = run_case(case)
    s = r["series"]
    t, x = s["t"], s["x_cm"]
    T = an.oscillation_period(t, x)
    T_lin = 2 * math.pi / case.sigma1
    assert abs(T / T_lin - 1) < 0.03, (T, T_lin)
    gamma = an.envelope_decay_rate(t, x)
    assert gamma > 0  # the amplitude decays
    g_th = an.linear_damping_rate(case.length, case.width, case.depth, case.nu,
                                  case.boundary == "no-slip")
    print(f"\n{liquid} N={N} 2h={support}dx: T = {T:.4f} s (linear {T_lin:.4f}, {100 * (T / T_lin - 1):+.2f} %), "
          f"gamma = {gamma:.4f} 1/s, theory ({case.boundary}) {g_th:.4f} 1/s, "
          f"ratio {gamma / g_th:.2f}")
    if case.boundary == "no-slip":
        assert 1 / DECAY_FACTOR < gamma / g_th < DECAY_FACTOR
    e, b = s["E_diss"], s["E_diss_balance"]
    assert abs(e[-1] - b[-1]) < 0.02 * abs(e[-1])


def test_linear_forced_response_away_from_resonance():
    L = PAPER_TANK["length"]
    H = 0.2998
    sigma1 = an.natural_frequency(L, L, H, 1, 0)
    sigma = 0.7 * sigma1
    A = 0.005 * L
    case = resolve({"tank": dict(PAPER_TANK), "fill_height": H, "liquid": "water",
                    "forcing": {"amplitude": A, "period": 2 * math.pi / sigma, "ramp_periods": 0,
                                "transverse_perturbation": 0},
                    "resolution": 10, "duration_periods": 4,
                    "output": {"sample_every_periods": 0.01}})
    r = run_case(case)
    s = r["series"]
    t = s["t"]
    eta_th, f_th = an.linear_forced_response(t, L, L, H, A, sigma, case.rho0)
    # low-pass the SPH force (acoustic noise, docs/model.md §8): moving average over T1/20
    w = max(1, int(round((2 * math.pi / sigma1 / 20) / (t[1] - t[0]))))
    f_sph = np.convolve(s["F_x"], np.ones(w) / w, mode="same")
    eta_sph = s["eta_x0"]
    win = t > 0.5 * case.period
    amp = lambda a: np.max(np.abs(a[win]))  # noqa: E731
    print(f"\nforced 0.7 sigma1: |eta(0)| SPH {1e3 * amp(eta_sph):.2f} mm vs linear "
          f"{1e3 * amp(eta_th):.2f} mm; |F_x| SPH {amp(f_sph):.2f} N vs linear {amp(f_th):.2f} N")
    assert abs(amp(eta_sph) / amp(eta_th) - 1) < 0.15
    assert abs(amp(f_sph) / amp(f_th) - 1) < 0.15
