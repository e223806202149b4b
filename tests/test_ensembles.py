"""Statistics of realizations and the regime classifier, on synthetic data."""
import math

import numpy as np
import pytest

from solver.post.energy import quasi_periodic
from solver.post.ensembles import ensemble_stats, t975
from solver.post.swirl import classify_regime

T = 0.9


def test_ensemble_stats_of_a_known_sample():
    s = ensemble_stats([4.0, 5.0, 6.0, 7.0])
    assert s["n"] == 4 and s["mean"] == pytest.approx(5.5)
    assert s["std"] == pytest.approx(math.sqrt(5.0 / 3.0))  # sample standard deviation
    assert s["ci95"] == pytest.approx(3.182 * math.sqrt(5.0 / 3.0) / 2.0)
    assert (s["min"], s["max"]) == (4.0, 7.0)


def test_the_t_interval_covers_the_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(4000):
        s = ensemble_stats(rng.normal(10.0, 2.0, size=4))
        hits += abs(s["mean"] - 10.0) <= s["ci95"]
    assert 0.935 < hits / 4000 < 0.965


def test_one_realization_has_no_interval_and_says_so():
    s = ensemble_stats([4.2])
    assert s["n"] == 1 and s["mean"] == 4.2
    assert math.isnan(s["std"]) and math.isnan(s["ci95"]) and "no confidence interval" in s["note"]
    assert ensemble_stats([math.nan, None])["n"] == 0
    assert t975(2) == 4.303 and t975(100) == 1.96


def _signal(fy_of_t, fx_of_t=None, periods=30, n=80):
    t = np.arange(periods * n + 1) * T / n
    s = 2 * np.pi / T
    fx = np.cos(s * t) if fx_of_t is None else fx_of_t(t, s)
    return t, fx, fy_of_t(t, s)


@pytest.mark.parametrize("name, fy, fx, regime, sense", [
    ("planar", lambda t, s: 0.05 * np.sin(s * t + 0.3), None, "planar", "none"),
    ("swirl_anticlockwise", lambda t, s: 0.8 * np.sin(s * t), None, "swirling", "anticlockwise"),
    ("swirl_clockwise", lambda t, s: -0.8 * np.sin(s * t), None, "swirling", "clockwise"),
    ("switching", lambda t, s: 0.8 * np.sin(s * t) * np.sign(np.sin(2 * np.pi * t / (8 * T) + 0.1)),
     None, "irregular", None),
    ("modulated", lambda t, s: 0.8 * (1 + 0.8 * np.sin(2 * np.pi * t / (7 * T))) * np.sin(s * t),
     lambda t, s: (1 + 0.8 * np.sin(2 * np.pi * t / (7 * T))) * np.cos(s * t), "irregular", None),
])
def test_each_regime_is_recognised(name, fy, fx, regime, sense):
    t, fxs, fys = _signal(fy, fx)
    r = classify_regime(t, fxs, fys, T, window_periods=20)
    assert r["regime"] == regime, (name, r)
    if sense:
        assert r["sense"] == sense, (name, r)


def test_a_planar_wave_with_noise_is_not_called_swirling():
    rng = np.random.default_rng(3)
    t, fx, fy = _signal(lambda t, s: 0.1 * np.sin(s * t))
    r = classify_regime(t, fx + 0.02 * rng.standard_normal(t.size),
                        fy + 0.02 * rng.standard_normal(t.size), T)
    assert r["regime"] == "planar"


def test_too_short_a_window_is_undetermined():
    t, fx, fy = _signal(lambda t, s: 0.8 * np.sin(s * t), periods=2)
    assert classify_regime(t, fx, fy, T)["regime"] == "undetermined"


def test_quasi_periodic_flag():
    assert quasi_periodic(2.52, 2.50)
    assert not quasi_periodic(2.52, 0.83)  # the 12-period study's window before the fix
    assert not quasi_periodic(math.nan, 1.0)
