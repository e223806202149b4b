"""Campaign analysis functions on synthetic signals with known answers."""
import math

import numpy as np
import pytest

from solver.physics import linear
from solver.post import energy, swirl
from solver.post.matrix import case_raw, check_config
from solver.post.paper import PAPER_P_DISS
from solver.post.tables import dissipation_table, markdown_table

T = 0.9


def _t(periods, per=40):
    return np.linspace(0.0, periods * T, int(periods * per) + 1)


def test_dissipation_rate_recovers_slope_of_the_window_only():
    t = _t(40)
    # slope 3 W before 20 T, 7.5 W after, plus a periodic part that a window of whole periods averages out
    e = np.where(t < 20 * T, 3.0 * t, 3.0 * 20 * T + 7.5 * (t - 20 * T)) + 0.4 * np.sin(2 * math.pi * t / T)
    assert energy.dissipation_rate(t, e, 20 * T) == pytest.approx(7.5, rel=2e-3)
    assert energy.dissipation_rate(t, e, 10 * T) == pytest.approx(7.5, rel=5e-3)
    # a window reaching into the first regime gives a smaller slope: the function sees it
    assert energy.dissipation_rate(t, e, 40 * T) < 6.5
    assert math.isnan(energy.dissipation_rate(t[:2], e[:2], 20 * T))


def test_dissipation_trend_sees_a_window_that_still_carries_the_transient():
    T = 0.9
    t = np.arange(0.0, 40 * T + 1e-9, T / 40)
    wiggle = 0.05 * np.sin(2 * np.pi * t / T)  # (E_diss grows unevenly within a period)
    rates, trend = energy.dissipation_trend(t, 4.0 * t + wiggle, 20 * T, T)
    assert len(rates) == 20 and np.allclose(rates, 4.0) and abs(trend) < 1e-9
    b = 0.02  # P(t) = 4 + b t: E = 4 t + b t^2 / 2
    rates, trend = energy.dissipation_trend(t, 4.0 * t + 0.5 * b * t ** 2 + wiggle, 20 * T, T)
    assert np.allclose(np.diff(rates), b * T)
    assert trend == pytest.approx(b * T / np.mean(rates), rel=1e-9)
    assert math.isnan(energy.dissipation_trend(t, 4.0 * t, 2 * T, T)[1])  # under 3 periods
    assert math.isnan(energy.dissipation_trend(t, 4.0 * t, 50 * T, T)[1])  # longer than the run


def test_mean_input_power_and_closure_error():
    t = _t(30)
    w = 5.0 * t + 0.2 * np.sin(2 * math.pi * t / T)
    assert energy.mean_input_power(t, w, 20 * T) == pytest.approx(5.0, rel=1e-9)
    assert energy.closure_error(np.array([0, 10.0]), np.array([0, 10.1])) == pytest.approx(0.01)


def _swirl_signal(onset_T, direction=+1, periods=40, growth=0.5):
    t = _t(periods, per=80)
    w = 2 * math.pi / T
    fx = 100.0 * np.cos(w * t)
    # F_y grows exponentially from 1e-4 of F_x and saturates at the F_x amplitude after the onset
    amp = 100.0 * np.minimum(1.0, 1e-4 * np.exp(growth * w * np.maximum(t - (onset_T - 18.3) * T, 0) / (2 * math.pi)))
    amp = np.where(t < (onset_T - 18.3) * T, 1e-2, amp)
    fy = direction * amp * np.sin(w * t)
    return t, fx, fy


def test_swirl_onset_and_direction_from_synthetic_orbits():
    t, fx, fy = _swirl_signal(25.0)
    onset = swirl.swirl_onset(t, fx, fy, T, ratio=0.3, persist=3)
    # amp ratio crosses 0.3 when 1e-4 exp(0.5 * 2 pi k / (2 pi)) = 0.3 -> k = 16.0 periods after start
    expected = (25.0 - 18.3) + 2 * math.log(0.3 / 1e-4)
    assert onset == pytest.approx(math.floor(expected) + 1, abs=1.0)
    # x = cos, y = +sin: anticlockwise seen from above; y = -sin: clockwise
    assert swirl.rotation_direction(fx, fy, t, onset * T) == "anticlockwise"
    t, fx, fy = _swirl_signal(25.0, direction=-1)
    assert swirl.rotation_direction(fx, fy, t, swirl.swirl_onset(t, fx, fy, T) * T) == "clockwise"


def test_planar_flow_has_no_swirl():
    t = _t(40)
    fx = 100.0 * np.sin(2 * math.pi * t / T)
    fy = 0.5 * np.sin(2 * math.pi * t / T + 0.3)  # tiny, nearly in-phase transverse force
    assert swirl.swirl_onset(t, fx, fy, T) is None
    assert swirl.rotation_direction(fx, fy) == "none"
    # a transient burst of F_y shorter than `persist` periods is not an onset
    fy2 = np.where((t > 10 * T) & (t < 12 * T), 60.0 * np.sin(2 * math.pi * t / T), fy)
    assert swirl.swirl_onset(t, fx, fy2, T, persist=3) is None


def test_transverse_growth_tells_a_developing_swirl_from_an_established_one():
    T = 0.9
    t = np.arange(0.0, 30 * T, T / 40)
    fx = np.cos(2 * np.pi * t / T)
    growing = 0.1 * np.exp(0.08 * t / T) * np.sin(2 * np.pi * t / T)  # +8 %/T
    steady = 0.8 * np.sin(2 * np.pi * t / T)
    r, g = swirl.transverse_growth(t, fx, growing, T, 20 * T, 25 * T)
    assert abs(g - 0.08) < 0.005 and abs(r - 0.1 * np.exp(0.08 * 22.5)) < 0.05 * r
    assert "still developing at the switch" in swirl.developing_note(r, g, "at the switch")
    r, g = swirl.transverse_growth(t, fx, steady, T, 20 * T, 25 * T)
    assert abs(g) < 1e-3 and abs(r - 0.8) < 0.01
    assert swirl.developing_note(r, g, "at the switch") is None
    decaying = 0.5 * np.exp(-0.05 * t / T) * np.sin(2 * np.pi * t / T)  # a swirl dying out
    assert swirl.developing_note(*swirl.transverse_growth(t, fx, decaying, T, 0, 5 * T), "x")
    # a planar wave's transverse residue (1 %) dying out is settled; the same residue growing is not
    residue = 0.01 * np.exp(-0.06 * t / T) * np.sin(2 * np.pi * t / T)
    assert swirl.developing_note(*swirl.transverse_growth(t, fx, residue, T, 0, 5 * T), "x") is None
    assert swirl.developing_note(*swirl.transverse_growth(t, fx, residue[::-1], T, 0, 5 * T), "x")
    assert all(math.isnan(v) for v in swirl.transverse_growth(t, fx, steady, T, 0, 2 * T))


def test_reynolds_number_definition():
    # docs/model.md §9.4: sqrt(gH) H / nu = 5.04e5 for water, twice the paper's printed 253,100
    assert linear.reynolds(0.2998, 1.02e-6) == pytest.approx(5.04e5, rel=2e-3)
    assert linear.reynolds(0.2998, 1.2e-3) == pytest.approx(428, rel=3e-3)


CONFIG = {"liquids": ["water", "glycerin"], "resolutions": [4], "tank": {"length": 0.4, "width": 0.3, "height": 0.3},
          "fill_height": 0.15, "forcing": {"amplitude": 0.004, "period": "auto", "ramp_periods": 0},
          "duration_periods": 1, "model": {}, "model_per_liquid": {"water": {"boundary": "free-slip"}},
          "output": {}}


def test_case_raw_applies_per_liquid_model_overrides():
    assert case_raw(CONFIG, "water", 4)["model"] == {"boundary": "free-slip"}
    assert case_raw(CONFIG, "glycerin", 4)["model"] == {}
    check_config(CONFIG)


@pytest.mark.parametrize("change, key", [
    ({"liquids": ["water", "honey"]}, "liquids"),
    ({"liquids": []}, "liquids"),
    ({"resolutions": []}, "resolutions"),
    ({"resolutions": [1]}, "resolution"),
    ({"fill_height": 0.5}, "fill_height"),
])
def test_invalid_campaign_config_names_the_key(change, key):
    cfg = dict(CONFIG, **change)
    with pytest.raises(ValueError, match=key):
        check_config(cfg)


def test_table_has_the_design_columns_and_marks_failures():
    rows = [{"liquid": "water", "N": 4, "status": "complete", "P_diss_W": 1.0, "Re": 5e5},
            {"liquid": "glycerin", "N": 4, "status": "failed", "note": "NaN at t = 1 s"}]
    df = dissipation_table(rows)
    for c in ("liquid", "N", "Re", "P_diss_W", "P_input_W", "closure_error", "swirl_onset_T",
              "swirl_direction", "wall_seconds"):
        assert c in df.columns
    md = markdown_table(df)
    assert "failed" in md and md.count("\n") == 4
    assert PAPER_P_DISS["water"][80] == 7.62
