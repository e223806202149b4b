"""Validation against linear theory at N >= 10 (minutes each): run with ``pytest -m slow``.

* Free decay of mode (1,0) with the default (auto) kernel support, the paper's tank and a non-square
  one (docs/model.md §9.2, §10.3): period within 1.5 % of linear theory at N = 6 and 1 % at N = 10;
  for castor oil with no-slip walls the period is compared with the viscous theory and
  the decay rate with the Stokes-layer theory (SPH at these resolutions cannot resolve the
  3.8-5.4 mm Stokes layers: expect over-prediction, docs/model.md §10.3).
* Linear forced response away from resonance (docs/model.md §10.5): sigma/sigma1 = 0.7, A/L = 0.005, wall
  elevation and force amplitude within 15 %.
"""
import math

import numpy as np
import pytest
from conftest import PAPER_TANK

from solver.case import resolve
from solver.physics import linear
from solver.physics.linear import viscous_linear
from solver.post.decay import decay_raw, fit_damped
from solver.runtime.simulation import run_case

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


# Targets with the default (auto) kernel support: the period of mode (1,0) within
# 1.5 % of linear theory at N >= 6 and within 1 % at N >= 10, in the paper's tank and in the
# non-square one (water, free-slip: the inviscid period).  The table behind the auto rule is
# reference_results/decay/decay.csv (docs/validation.md).
@pytest.mark.parametrize("tank,N", [("paper", 6), ("paper", 10), ("rect", 6), ("rect", 10)])
def test_free_decay_period_meets_the_target_with_the_auto_support(tank, N):
    raw = decay_raw(tank, "water", N, None)
    case = resolve(raw)
    r = run_case(case)
    s = r["series"]
    fit = fit_damped(s["t"], s["x_cm"], t_from=0.25 * case.T1)
    err = case.sigma1 / fit["omega"] - 1
    target = 0.01 if N >= 10 else 0.015
    print(f"\n{tank} N={N} 2h={case.model['kernel_support']:g}dx (auto): period error "
          f"{100 * err:+.2f} % (law {100 * case.period_error_expected:+.2f} %), damping ratio "
          f"{100 * fit['gamma'] / fit['omega']:.2f} %")
    assert abs(err) <= target, (err, target)
    assert fit["gamma"] > 0
    e, b = s["E_diss"], s["E_diss_balance"]
    assert abs(e[-1] - b[-1]) < 0.02 * abs(e[-1])


@pytest.mark.parametrize("N", [10, 12])
def test_free_decay_no_slip_castor_oil_against_the_viscous_theory(N):
    """No-slip castor oil: damping within DECAY_FACTOR of the Stokes-layer theory, period against
    the viscous theory (the Stokes layers lengthen it by 2.1 % in this tank)."""
    case = _decay_case("castor_oil", N)
    r = run_case(case)
    s = r["series"]
    fit = fit_damped(s["t"], s["x_cm"], t_from=0.25 * case.T1)
    sig_v, g_th = viscous_linear(case.length, case.width, case.depth, case.nu, True)
    err = sig_v / fit["omega"] - 1
    print(f"\ncastor_oil N={N} 2h={case.model['kernel_support']:g}dx: period error {100 * err:+.2f} % "
          f"vs the viscous theory ({100 * (case.sigma1 / fit['omega'] - 1):+.2f} % vs the inviscid), "
          f"damping {fit['gamma']:.4f} 1/s, theory {g_th:.4f} 1/s, ratio {fit['gamma'] / g_th:.2f}")
    assert abs(err) < 0.03
    assert 1 / DECAY_FACTOR < fit["gamma"] / g_th < DECAY_FACTOR


def test_linear_forced_response_away_from_resonance():
    L = PAPER_TANK["length"]
    H = 0.2998
    sigma1 = linear.natural_frequency(L, L, H, 1, 0)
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
    eta_th, f_th = linear.linear_forced_response(t, L, L, H, A, sigma, case.rho0)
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
