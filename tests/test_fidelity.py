"""The free-decay fit, the viscous linear theory, the period-error law and the auto
kernel-support rule, the numerical sigma1 a case reports, and the campaign dimensions and reports
of the settings comparison and the convergence campaign."""
import math
import os

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER_TANK

from solver.case import CaseError, resolve
from solver.case import support_law as sl
from solver.runtime.info import info_text
from solver.physics import linear
from solver.physics.linear import stokes_damping, viscous_linear
from solver.post.decay import fit_damped, fit_error_law, law_table
from solver.post.fidelity import (convergence_markdown, convergence_table, recommendations,
                                  paper_trend, settings_table, table_ii_rows, trend_n_within,
                                  trend_value)
from solver.post.matrix import (apply_variant, case_raw_spec, check_config, expand_matrix,
                                realizations_of, resolutions_of)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DECAY_CSV = os.path.join(ROOT, "reference_results", "decay", "decay.csv")


# ---------------------------------------------------------------------------------------------
def test_damped_fit_recovers_frequency_and_decay_with_noise_and_a_harmonic():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 4, 801)
    x = (0.3 + 2e-3 * np.exp(-0.07 * t) * np.cos(6.9 * t + 0.4)
         + 2e-4 * np.cos(3 * 6.9 * t) + 2e-5 * rng.standard_normal(t.size))
    f = fit_damped(t, x)
    assert f["omega"] == pytest.approx(6.9, rel=2e-3)
    assert f["gamma"] == pytest.approx(0.07, abs=0.01)
    assert f["offset"] == pytest.approx(0.3, abs=1e-5)
    with pytest.raises(ValueError):
        fit_damped(t[:20], x[:20])  # less than two periods' crossings


def test_viscous_theory_shifts_the_frequency_by_the_stokes_damping():
    L, W, H, nu = 0.4, 0.2, 0.15, 1.04e-4
    sigma0 = linear.natural_frequency(L, W, H, 1, 0)
    sig, gam = viscous_linear(L, W, H, nu, no_slip=True)
    gs = stokes_damping(L, W, H, nu, sigma0)
    assert sigma0 - sig == pytest.approx(gs, rel=1e-12)
    # the damping is the one of the solver's linear theory (docs/model.md §10.3)
    assert gam == pytest.approx(linear.linear_damping_rate(L, W, H, nu, True), rel=1e-12)
    sig_fs, gam_fs = viscous_linear(L, W, H, nu, no_slip=False)
    assert sig_fs == pytest.approx(sigma0) and gam_fs == pytest.approx(2 * nu * (math.pi / L) ** 2)
    # Stokes layers scale as sqrt(nu)
    assert stokes_damping(L, W, H, 4 * nu, sigma0) == pytest.approx(2 * gs, rel=1e-12)


def test_error_law_fit_recovers_a_known_law():
    N = np.array([6, 7, 8, 10, 12, 14], dtype=float)
    err = -0.02 + 0.9 * N ** -1.5
    law = fit_error_law(N, err)
    assert law["e_inf"] == pytest.approx(-0.02, abs=2e-4)
    assert law["p"] == pytest.approx(1.5, abs=0.02)
    assert law["rms"] < 1e-5


# ---------------------------------------------------------------------------------------------
def _measured():
    return pd.read_csv(DECAY_CSV)


def test_support_law_is_the_fit_of_the_committed_table():
    df = _measured()
    laws = law_table(df)
    assert set(laws) == set(sl.SUPPORT_LAW)
    for tank, per in sl.SUPPORT_LAW.items():
        assert set(per) == set(sl.AUTO_SUPPORTS)
        for s, coef in per.items():
            for k in ("e_inf", "b", "p"):
                assert coef[k] == pytest.approx(laws[tank][s][k], rel=2e-3, abs=2e-5), (tank, s, k)
            # the law reproduces every measured point of its range to 1 % of the period (the
            # non-square tank's 2.7 dx series scatters by +-1 %: its rms is 0.6 %, the others 0.03-0.3 %)
            lo, hi = sl.FIT_RANGE
            g = df[(df.tank == tank) & (df.scene == "water") & (df.support.round(3) == s)
                   & (df.N >= lo) & (df.N <= hi)]
            pred = np.array([sl.expected_period_error(n, s, tank) for n in g["N"]])
            assert np.max(np.abs(pred - g["period_error"].values)) < 0.01, (tank, s)


def test_auto_support_meets_the_target_where_it_was_measured():
    df = _measured()
    w = df[df.scene == "water"]
    lo, hi = sl.FIT_RANGE
    for N in sorted(set(w["N"])):
        if not lo <= N <= hi:
            continue
        s, why = sl.auto_kernel_support(N)
        assert "2h = " in why
        rows = w[(w.N == N) & (w.support.round(3) == s)]
        assert len(rows) == len(sl.SUPPORT_LAW), (N, s)  # measured in every tank
        # the chosen support meets the target in both tanks (measured, not only the law) ...
        assert (rows["period_error"].abs() <= sl.target(N)).all(), (N, s, rows["period_error"].values)
        # ... and every cheaper support misses it in at least one tank
        for cheaper in [x for x in sl.AUTO_SUPPORTS if x < s]:
            c = w[(w.N == N) & (w.support.round(3) == cheaper)]
            assert (c["period_error"].abs() > sl.target(N)).any(), (N, cheaper)


def test_auto_support_scenes_that_do_and_do_not_trigger_it():
    # a coarse run (N = 6): the paper's 2.7 dx is 3 % short in period -> a larger support
    s6, why6 = sl.auto_kernel_support(6)
    assert s6 > sl.PAPER_SUPPORT and "cheapest" in why6
    # beyond the measured range the rule works on the extrapolated laws, and says so
    s40, why40 = sl.auto_kernel_support(40)
    assert "extrapolated" in why40 and "extrapolated" not in sl.auto_kernel_support(10)[1]
    assert abs(sl.worst_period_error(40, s40)) <= sl.target(40)
    # no support meets the target at N = 4 (measured): the one with the smallest error, said so
    s4, why4 = sl.auto_kernel_support(4)
    assert "no support meets" in why4


def _raw(N=6, **model):
    return {"tank": dict(PAPER_TANK), "fill_height": 0.2998, "liquid": "water", "resolution": N,
            "duration_periods": 2, "forcing": {"amplitude": 0.0092, "period": 0.9059},
            "model": model}


def test_case_reports_the_numerical_sigma1_and_the_effective_detuning():
    c = resolve(_raw(6))
    assert c.model["kernel_support"] == sl.auto_kernel_support(6)[0]
    assert c.h == pytest.approx(0.5 * c.model["kernel_support"] * c.dx)
    e = sl.expected_period_error(6, c.model["kernel_support"])
    assert c.period_error_expected == pytest.approx(e)
    assert c.sigma1_numerical == pytest.approx(c.sigma1 / (1 + e))
    assert c.sigma_ratio_numerical == pytest.approx(2 * math.pi / 0.9059 / c.sigma1_numerical)
    # the user's 2.7 at N = 6: the discretised tank's sigma1 is higher, the forcing sits below it
    u = resolve(_raw(6, kernel_support=2.7))
    assert u.period_error_expected < -0.02
    assert u.sigma_ratio_numerical < u.sigma_ratio
    assert "set by the user" in u.decisions["kernel_support"]
    text = info_text(u, 1, 1)
    assert "numerical mode" in text and f"{u.sigma1_numerical:.5g}" in text
    # a support without a law: nan, said in words
    v = resolve(_raw(6, kernel_support=2.4))
    assert math.isnan(v.sigma1_numerical) and "no measured" in v.decisions["kernel_support"]
    with pytest.raises(CaseError, match="model.kernel_support"):
        resolve(_raw(6, kernel_support=-1))


# ---------------------------------------------------------------------------------------------
def _config(**over):
    cfg = {"liquids": ["water", "glycerin"], "resolutions": [5, 7], "tank": dict(PAPER_TANK),
           "fill_height": 0.2998, "forcing": {"amplitude": 0.0092, "period": 0.9059,
                                              "ramp_periods": 1},
           "duration_periods": 3, "model": {}, "model_per_liquid": {}, "output": {}}
    cfg.update(over)
    return cfg


def test_campaign_dimensions_variants_and_per_resolution_realizations():
    cfg = _config(realizations=3, realizations_per_resolution={7: 2},
                  resolutions_per_liquid={"glycerin": [5, 7, 10]},
                  variants={"default": {}, "c0_x0.7": {"sound_speed_factor": 0.7}})
    runs = expand_matrix(cfg)
    assert realizations_of(cfg, "water", 5) == 3 and realizations_of(cfg, "water", 7) == 2
    assert resolutions_of(cfg, "glycerin") == [5, 7, 10] and resolutions_of(cfg, "water") == [5, 7]
    # water: 2 N x 2 variants x (3 + 2); glycerin: (5: 3, 7: 2, 10: 3) x 2 variants
    assert len(runs) == 2 * 5 + 2 * 8
    assert "water_N7_v-c0_x0.7_r1" in runs and "water_N7_v-c0_x0.7_r2" not in runs
    base = resolve(case_raw_spec(cfg, runs["water_N5_v-default_r0"]))
    slow = resolve(case_raw_spec(cfg, runs["water_N5_v-c0_x0.7_r0"]))
    assert slow.c0 == pytest.approx(0.7 * base.c0)
    check_config(cfg)
    with pytest.raises(ValueError, match="resolutions_per_liquid.castor_oil"):
        check_config(_config(resolutions_per_liquid={"castor_oil": [5]}))
    with pytest.raises(ValueError, match="variants.bad"):
        check_config(_config(variants={"bad": 3}))
    raw = apply_variant({"model": {}, **_raw(6)}, {"shifting": False})
    assert raw["model"] == {"shifting": False}


def _dissipation(rows):
    cols = dict(P_diss_ci95_W=0.1, P_diss_min_W=np.nan, P_diss_max_W=np.nan, P_input_W=np.nan,
                quasi_periodic=True, regime="planar", status="complete", wall_seconds=10.0)
    return pd.DataFrame([{**cols, **r} for r in rows])


def test_settings_report_names_the_variant_closest_to_the_paper():
    d = _dissipation([
        {"liquid": "water", "N": 6, "variant": "default", "n_realizations": 2, "P_diss_W": 4.0,
         "P_numerical_W": 0.4},
        {"liquid": "water", "N": 6, "variant": "x", "n_realizations": 2, "P_diss_W": 7.0,
         "wall_seconds": 30.0, "P_numerical_W": 3.5},
        {"liquid": "water", "N": 6, "variant": "y", "n_realizations": 2, "P_diss_W": 4.1,
         "P_numerical_W": 0.4}])
    t = settings_table(d)
    recs = recommendations(t)
    assert recs["water"]["variant"] == "x"  # paper N = 80: 7.62 W
    assert recs["water"]["beyond_spread"] and recs["water"]["cost_vs_default"] == pytest.approx(3.0)
    # x gets there by dissipating numerically (50 % of its P_diss against 10 %): the closest
    # variant without a larger numerical share is y
    assert recs["water"]["variant_not_numerical"] == "y"
    assert t.set_index("variant").loc["x", "numerical_fraction"] == pytest.approx(0.5)
    y = t[t.variant == "y"].iloc[0]
    assert not y["beyond_spread"]  # 0.1 W apart, intervals 0.1 + 0.1


def test_convergence_table_order_richardson_and_paper_distance():
    # P(N) = 8 - 40 / N^2: order 2, extrapolated 8
    rows = [{"liquid": "water", "N": n, "variant": np.nan, "n_realizations": 3,
             "P_diss_W": 8 - 40 / n ** 2} for n in (5, 7, 10)]
    t = convergence_table(_dissipation(rows))
    assert t["observed_order"].iloc[0] == pytest.approx(2.0, rel=1e-6)
    assert t["P_diss_richardson_W"].iloc[0] == pytest.approx(8.0, rel=1e-6)
    n10 = t[t.N == 10].iloc[0]
    assert n10["rel_diff_paper_N80"] == pytest.approx((7.6 - 7.62) / 7.62)
    md = convergence_markdown(t)
    assert "finest complete N = 10" in md and "observed order 2" in md
    assert "not in the asymptotic range" not in md
    # three N converging faster than any order the scheme has (a difference that collapses):
    # the order is given with the warning that it is no error law
    fast = [{"liquid": "water", "N": n, "variant": np.nan, "n_realizations": 1,
             "P_diss_W": 5 - 1e4 / n ** 6} for n in (10, 12, 20)]
    md_fast = convergence_markdown(convergence_table(_dissipation(fast)))
    assert "observed order 6" in md_fast and "not in the asymptotic range" in md_fast
    # a finer N than 10: the N = 10 distance is given too; the regime against the paper's
    rows.append({"liquid": "water", "N": 12, "variant": np.nan, "n_realizations": 1,
                 "P_diss_W": 8 - 40 / 144})
    d = _dissipation(rows)
    d["regime"] = "planar"
    md = convergence_markdown(convergence_table(d))
    assert "finest complete N = 12" in md and "N = 10: 7.6 W (-0 %)" in md
    assert "planar at N = 12 where the paper's runs are swirling" in md


def test_convergence_table_gives_no_order_across_a_change_of_regime():
    """Planar at N = 7 and 10, swirling at N = 14 (the coarse oils): three different flows, not
    one converging solution; the same numbers in one regime do give an order."""
    rows = [{"liquid": "castor_oil", "N": n, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": p} for n, p in ((7, 3.15), (10, 3.45), (14, 4.85))]
    d = _dissipation(rows)
    d["regime"] = ["planar", "planar", "swirling"]
    t = convergence_table(d)
    assert t["regime_change"].all() and np.isnan(t["observed_order"]).all()
    assert np.isnan(t["P_diss_richardson_W"]).all()
    md = convergence_markdown(t)
    assert "the flow changes regime between the three finest N" in md
    assert "N = 10 planar, N = 14 swirling" in md and "Richardson" not in md.split("## Per liquid")[1]
    d["regime"] = "swirling"
    t = convergence_table(d)
    assert not t["regime_change"].any() and np.isfinite(t["observed_order"]).all()


def test_convergence_report_marks_refined_rows_and_keeps_full_runs_for_the_order():
    """A row refined from a coarser run (sph-slosh refine) is marked in the report with the wall
    time of its path; where a refined and a full run share an N, the order comes from the full
    one (so the refined row cannot change it)."""
    rows = [{"liquid": "water", "N": n, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": 8 - 40 / n ** 2, "refined_from_N": np.nan} for n in (5, 7, 10)]
    rows.append({"liquid": "water", "N": 10, "variant": np.nan, "n_realizations": 2,
                 "P_diss_W": 5.0, "refined_from_N": 7.0, "wall_seconds": 4.0,
                 "wall_path_seconds": 9.0})
    t = convergence_table(_dissipation(rows))
    assert t["observed_order"].iloc[0] == pytest.approx(2.0, rel=1e-6)  # not from the 5.0 W row
    ref = t[t["refined_from_N"] == 7.0]
    assert len(ref) == 1 and ref["wall_path_seconds"].iloc[0] == 9.0
    assert np.isnan(t[t.N == 5]["refined_from_N"].iloc[0])
    md = convergence_markdown(t)
    assert "refined_from_N" in md and "wall_path_seconds" in md
    rows = [r for r in rows[:3]] + [{"liquid": "water", "N": 14, "variant": np.nan,
                                     "n_realizations": 2, "P_diss_W": 7.8, "refined_from_N": 10.0}]
    md = convergence_markdown(convergence_table(_dissipation(rows)))
    assert "finest complete N = 14 (refined from N = 10)" in md
    # a report of runs from rest only has no refinement columns
    md = convergence_markdown(convergence_table(_dissipation(rows[:3])))
    assert "refined_from_N" not in md


def test_table_ii_takes_each_liquids_finest_n_with_two_realizations():
    """The Table II summary of the convergence report: per liquid the finest complete N with
    K >= 2 (a finer N with one realization does not count yet), within 15 % of the paper's N = 80
    and in its regime, or not."""
    rows = [{"liquid": "castor_oil", "N": 10, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": 3.45, "regime": "planar"},
            {"liquid": "castor_oil", "N": 14, "variant": np.nan, "n_realizations": 1,
             "P_diss_W": 4.85, "regime": "swirling"},
            {"liquid": "glycerin", "N": 10, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": 4.59, "regime": "planar"},
            {"liquid": "water", "N": 10, "variant": np.nan, "n_realizations": 3,
             "P_diss_W": 6.0, "regime": "swirling"}]
    t = convergence_table(_dissipation(rows))
    r = table_ii_rows(t).set_index("liquid")
    assert r.loc["castor_oil", "N"] == 10 and not r.loc["castor_oil", "regime_as_paper"]
    assert not r.loc["castor_oil", "within_15pct"]  # -37 %
    assert r.loc["glycerin", "within_15pct"] and r.loc["glycerin", "regime_as_paper"]
    assert r.loc["water", "regime_as_paper"] and not r.loc["water", "within_15pct"]  # -21 %
    assert "in the paper's regime: 1 of 3 liquids" in convergence_markdown(t)
    rows[1]["n_realizations"] = 2  # the second N = 14 realization lands
    r = table_ii_rows(convergence_table(_dissipation(rows))).set_index("liquid")
    assert r.loc["castor_oil", "N"] == 14 and r.loc["castor_oil", "within_15pct"]
    assert r.loc["castor_oil", "regime_as_paper"]


def test_paper_trend_is_the_law_through_its_three_n_and_says_where_it_reaches_the_tolerance():
    """P = P_inf - C N^-p through three values that follow it exactly gives back p, P_inf and C;
    the N at which it is within 15 % of the N = 80 value solves the law; a set of values that
    converges from above is handled on its side; values that do not move (no order) or move as a
    high order (the noise of the printed last digit) give no trend."""
    law = {n: 6.0 - 30.0 / n ** 1.5 for n in (40, 60, 80)}
    t = paper_trend("x", {"x": law})
    assert t["usable"] and t["p"] == pytest.approx(1.5, rel=1e-6)
    assert t["P_inf"] == pytest.approx(6.0, rel=1e-9) and t["C"] == pytest.approx(30.0, rel=1e-6)
    n = trend_n_within(t, law[80])
    assert 6.0 - 30.0 / n ** 1.5 == pytest.approx(0.85 * law[80], rel=1e-9)
    assert trend_value(t, 14) == pytest.approx(6.0 - 30.0 / 14 ** 1.5, rel=1e-9)
    above = paper_trend("x", {"x": {n: 4.0 + 9.0 / n for n in (40, 60, 80)}})
    n = trend_n_within(above, 4.0 + 9.0 / 80)
    assert above["C"] < 0 and 4.0 + 9.0 / n == pytest.approx(1.15 * (4.0 + 9.0 / 80), rel=1e-9)
    assert not paper_trend("castor_oil")["usable"]  # 5.45, 5.44, 5.44
    assert not paper_trend("water")["usable"]  # 7.98, 7.66, 7.62: order ~4.8
    assert paper_trend("sunflower_oil")["p"] == pytest.approx(1.0, abs=1e-6)
    assert math.isnan(trend_n_within(paper_trend("water"), 7.62))


def test_table_ii_names_the_papers_trend_where_a_liquid_is_outside_the_tolerance():
    rows = [{"liquid": "sunflower_oil", "N": 14, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": 4.77, "regime": "swirling"},
            {"liquid": "glycerin", "N": 10, "variant": np.nan, "n_realizations": 2,
             "P_diss_W": 4.59, "regime": "planar"}]
    t = convergence_table(_dissipation(rows))
    r = table_ii_rows(t).set_index("liquid")
    # the paper's 5.61 / 5.79 / 5.88 W follow P = 6.15 - 21.6 / N: 4.61 W at N = 14, within 15 %
    # of 5.88 W from N = 18.75
    assert r.loc["sunflower_oil", "paper_trend_W"] == pytest.approx(6.15 - 21.6 / 14, rel=1e-6)
    assert r.loc["sunflower_oil", "N_within_by_trend"] == pytest.approx(18.75, rel=1e-6)
    md = convergence_markdown(t)
    assert "- **sunflower_oil** (-19 %): the paper's own values" in md and "from N = 19 " in md
    assert "(N = 15-22 within the rounding" in md  # 5.61, 5.79, 5.88 each +- 0.005 W
    trend_part = md.split("Where a liquid is outside the tolerance")[1]
    assert "**sunflower_oil**" in trend_part and "**glycerin**" not in trend_part  # within 15 %
