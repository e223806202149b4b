"""The early stop of the measuring window (case key early_stop, solver/runtime/window_stop.py):
the rule on synthetic series (it stops a stationary window with independent blocks and keeps going
where the blocks drift, are correlated, or the transverse response develops), and a run that
stops: the stop changes nothing before it, is recorded, and the summary measures the window run."""
import math

import h5py
import numpy as np
import pytest
from conftest import run_tiny

from solver.case import resolve
from solver.runtime.output import read_timeseries
from solver.runtime.window_stop import DEFAULTS, WindowStop, assess
from solver.util.blocks import block_statistics, period_blocks

T = 1.0
SAMPLES = 40  # per period


def series(blocks, ratio=None, t0=5.0):
    """(t, E_diss, F_x, F_y) whose per-period P_diss from ``t0`` on are ``blocks`` (constant
    before), F_x of amplitude 1, F_y of amplitude ``ratio`` per period (default 0.01)."""
    n = len(blocks)
    t = np.arange(0, (t0 + n) * SAMPLES + 1) / SAMPLES * T
    mid = 0.5 * (t[:-1] + t[1:])  # the rate over each sample interval
    p = np.where(mid < t0, blocks[0],
                 np.asarray(blocks)[np.clip(((mid - t0) // T).astype(int), 0, n - 1)])
    e = np.concatenate([[0.0], np.cumsum(p * np.diff(t))])
    r = np.full(n, 0.01) if ratio is None else np.asarray(ratio, dtype=float)
    ry = np.where(t < t0, r[0], r[np.clip(((t - t0) // T).astype(int), 0, n - 1)])
    w = 2 * math.pi / T
    return t, e, np.sin(w * t), ry * np.cos(w * t)


def verdict(blocks, ratio=None, **rule):
    t, e, fx, fy = series(blocks, ratio)
    return assess(t, e, fx, fy, T, 5.0, dict(DEFAULTS, **rule))


def test_the_blocks_are_the_energy_increments_over_whole_periods():
    b = [4.0, 4.1, 3.9, 4.05, 3.95]
    t, e, _, _ = series(b)
    assert np.allclose(period_blocks(t, e, T, 5.0, 5), b, rtol=1e-9)
    st = block_statistics(b)
    assert st["mean"] == pytest.approx(4.0)
    assert st["ci95"] == pytest.approx(2.776 * np.std(b, ddof=1) / math.sqrt(5))
    assert st["drift"] == pytest.approx(np.polyfit(np.arange(5), b, 1)[0] * 5 / 4.0)


def test_a_stationary_window_with_independent_blocks_stops_at_the_minimum():
    rng = np.random.default_rng(3)
    b = 5.0 * (1 + 0.002 * rng.standard_normal(5))
    v = verdict(b)
    assert v["stop"] and v["n"] == DEFAULTS["min_periods"], v["reason"]
    assert v["reason"].startswith("P_diss converged over the window's first 5 periods")
    assert v["mean_W"] == pytest.approx(np.mean(b))


def test_fewer_periods_than_the_minimum_never_stop():
    v = verdict([5.0] * 4)
    assert not v["stop"] and "4 whole periods" in v["reason"]


LOOSE = {"ci_share": 1.0, "max_drift": 1.0, "max_lag1": 1.0}  # every check but the one tested


@pytest.mark.parametrize("what,blocks,ratio,words,rule", [
    ("noisy", 5.0 * (1 + 0.05 * np.array([1, -1, 1, -1, 1.0])), None, "95 % interval",
     dict(LOOSE, ci_share=0.01)),
    # a swirl still building: P_diss rising steadily (the committed N = 20 windows: +0.1-1.6 %/T)
    ("drifting", 5.0 * (1 + 0.008 * np.arange(5)), None, "drifts", dict(LOOSE, max_drift=0.02)),
    # slow wandering: a few high then a few low (lag-1 well above 0.5, no net trend)
    ("correlated", 5.0 * (1 + 0.002 * np.array([1, 1, 1, 0, -1, -1, -1, -1, 0, 1])), None,
     "correlated", dict(LOOSE, max_lag1=0.5)),
    ("transverse growing", [5.0] * 5, 0.05 * np.exp(0.1 * np.arange(5)), "developing", LOOSE),
    ("crossing the swirl ratio", [5.0] * 5, [0.27, 0.28, 0.29, 0.31, 0.32], "crosses", LOOSE),
], ids=lambda x: x if isinstance(x, str) else "")
def test_the_rule_keeps_going_where_the_window_is_not_settled(what, blocks, ratio, words, rule):
    v = verdict(list(blocks), ratio, **rule)
    assert not v["stop"] and words in v["reason"], v["reason"]
    if what in ("noisy", "drifting", "correlated"):  # and the same blocks, quiet, would stop
        assert verdict([5.0] * len(blocks), ratio, **rule)["stop"]


def test_a_decaying_planar_residue_and_an_established_swirl_may_stop():
    assert verdict([5.0] * 5, 0.02 * np.exp(-0.3 * np.arange(5)))["stop"]
    v = verdict([5.0] * 5, [0.80, 0.81, 0.80, 0.81, 0.80])
    assert v["stop"] and "swirling" in v["reason"]


def test_the_check_comes_at_whole_periods_of_the_window_only():
    from conftest import make_raw
    case = resolve(make_raw(forcing={"amplitude": 0.004}, duration_periods=10,
                            early_stop={"window_periods": 4, "min_periods": 3}))
    ws = WindowStop(case)
    assert ws.t_start == pytest.approx(6 * case.period)
    assert not ws.due(5 * case.period) and not ws.due(6 * case.period)
    assert ws.due(7 * case.period) and not ws.due(7.5 * case.period)  # once per period
    assert ws.due(8 * case.period) and not ws.due(8 * case.period)
    # edges between samples: the first sample after each edge
    ws = WindowStop(case)
    assert not ws.due(6.99 * case.period) and ws.due(7.01 * case.period)
    assert not ws.due(7.99 * case.period) and ws.due(8.02 * case.period)
    assert WindowStop(resolve(make_raw(forcing={"amplitude": 0.004}))).rule is None


RULE = {"window_periods": 8, "min_periods": 3, "ci_share": 0.15, "max_drift": 0.5,
        "max_lag1": 1.0}


@pytest.fixture(scope="module")
def viscous(tmp_path_factory):
    """A viscous, planar, forced N = 4 run that stops after 3 of its window's 8 periods, and the
    same case without the early stop run to the same instant."""
    from conftest import make_raw
    d = tmp_path_factory.mktemp("early_stop")
    base = make_raw(liquid={"name": "thick", "density": 1260, "kinematic_viscosity": 5.0e-4},
                    resolution=4, forcing={"amplitude": 0.004})
    stopped = run_tiny(dict(base, duration_periods=14, early_stop=RULE), d, "stopped")
    plain = run_tiny(dict(base, duration_periods=9), d, "plain")
    return stopped, plain


def test_a_run_stops_once_its_window_converged_and_says_why(viscous):
    stopped, plain = viscous
    with h5py.File(stopped, "r") as f:
        a = dict(f.attrs)
        snaps = f["snapshots"]
        last = snaps[sorted(snaps)[-1]].attrs["t"]
        t = f["timeseries"]["t"][()]
    period = float(make_case(stopped)["period"])
    assert a["status"] == "complete" and bool(a["stopped_early"])
    assert str(a["early_stop_reason"]).startswith("P_diss converged over the window's first 3")
    assert a["early_stop_window_start"] == pytest.approx(6 * period)
    assert t[-1] == pytest.approx(9 * period) and last == pytest.approx(t[-1])
    # the rule, replayed on the recorded series, says stop there and not one period earlier
    s = read_timeseries(stopped)
    rule = dict(DEFAULTS, **RULE)
    assert assess(s["t"], s["E_diss"], s["F_x"], s["F_y"], period, 6 * period, rule)["stop"]
    m = s["t"] <= 8 * period + 1e-9
    assert not assess(s["t"][m], s["E_diss"][m], s["F_x"][m], s["F_y"][m], period, 6 * period,
                      rule)["stop"]
    # the stop changes nothing before it: the same series as the run that ends there
    p = read_timeseries(plain)
    assert set(p) == set(s)
    for k in s:
        assert np.array_equal(s[k], p[k]), k


def test_the_summary_measures_the_window_the_run_had(viscous):
    from solver.post.summary import summarise_run
    stopped, plain = viscous
    r = summarise_run(str(stopped), "thick", 4)
    assert r["stopped_early"] and r["window_T"] == 3 and r["status"] == "complete"
    q = summarise_run(str(plain), "thick", 4, window_periods=3)
    assert not q["stopped_early"]
    assert r["P_diss_W"] == pytest.approx(q["P_diss_W"], rel=1e-12)


def make_case(path):
    import yaml
    with h5py.File(path, "r") as f:
        raw = yaml.safe_load(f.attrs["case_yaml"])
    return raw


def test_a_campaign_gives_every_case_the_early_stop_with_its_analysis_window():
    from solver.post.matrix import case_raw
    cfg = {"tank": {"length": 0.4, "width": 0.3, "height": 0.3}, "fill_height": 0.15,
           "forcing": {"amplitude": 0.004}, "duration_periods": 30,
           "analysis": {"window_periods": 12}}
    assert "early_stop" not in case_raw(cfg, "glycerin", 5)
    for es, want in ((True, {"window_periods": 12}),
                     ({"ci_share": 0.005}, {"ci_share": 0.005, "window_periods": 12})):
        raw = case_raw(dict(cfg, early_stop=es), "glycerin", 5)
        assert raw["early_stop"] == want
        assert resolve(raw).early_stop["window_periods"] == want["window_periods"]
    # another window than the analysis' is refused before any job, naming the key
    from solver.post.matrix import check_config
    with pytest.raises(ValueError, match="'early_stop.window_periods'"):
        check_config(dict(cfg, liquids=["glycerin"], resolutions=[5],
                          early_stop={"window_periods": 8}), resolve_cases=False)
    # a cascade's coarse run goes to its switch whatever its window does
    from solver.post.matrix import case_raw_spec, expand_matrix
    casc = dict(cfg, liquids=["glycerin"], resolutions=[5, 7], early_stop=True,
                refine={"glycerin": {"from": 5, "at_periods": 15}})
    raws = {name: case_raw_spec(casc, spec) for name, spec in expand_matrix(casc).items()}
    assert {("early_stop" in r, r["resolution"]) for r in raws.values()} == {(False, 5), (True, 7)}


def test_a_refined_case_keeps_its_parents_early_stop():
    from conftest import make_raw

    from solver.runtime.refine import raw_of_case
    for es in (None, {"window_periods": 6, "ci_share": 0.02}):
        case = resolve(make_raw(forcing={"amplitude": 0.004}, duration_periods=10, early_stop=es))
        again = resolve(raw_of_case(case.to_dict()))
        assert again.early_stop == case.early_stop


def test_no_transverse_response_at_all_does_not_block_the_stop():
    t, e, fx, _ = series([5.0] * 5)
    for fy in (np.zeros_like(fx), 1e-7 * np.sin(37 * t)):  # none, or round-off with noisy growth
        v = assess(t, e, fx, fy, T, 5.0, DEFAULTS)
        assert v["stop"] and "planar" in v["reason"], v["reason"]


def test_correlated_blocks_widen_the_interval():
    b = 5.0 * (1 + 0.006 * np.array([1.0, 0.5, 0.3, -0.5, -1.0, -0.3]))  # lag-1 +0.485
    v = verdict(b, max_lag1=0.5, max_drift=1.0, ci_share=0.006)
    naive = 2.571 * np.std(b, ddof=1) / math.sqrt(6) / np.mean(b)
    assert 0.4 < v["lag1"] < 0.5 and naive < 0.006 <= v["ci95_share"], (v["lag1"], naive, v)
    assert not v["stop"] and "widened" in v["reason"]
    rho = v["lag1"]
    assert v["ci95_share"] == pytest.approx(naive * math.sqrt((1 + rho) / (1 - rho)))


def test_a_refined_runs_window_starts_after_the_switch_on_the_end_aligned_grid():
    from conftest import make_raw
    raw = make_raw(forcing={"amplitude": 0.004}, duration_periods=20,
                   early_stop={"window_periods": 10, "min_periods": 3})
    case = resolve(dict(raw, start_from={"run": "parent.h5", "time": 0.0}))
    p = case.period
    assert WindowStop(case).t_start == pytest.approx(10 * p)  # the switch before the window
    # (the parent's instant may be TIME_TOLERANCE = 0.005 T after the time named: 11.997 -> 13)
    for switch, start in ((12.0, 13), (11.997, 13), (11.99, 12), (12.6, 13)):
        case = resolve(dict(raw, start_from={"run": "parent.h5", "time": switch * p}))
        assert WindowStop(case).t_start == pytest.approx(start * p), switch


def test_the_early_stop_is_not_in_the_checkpoints_case_hash():
    from conftest import make_raw

    from solver.runtime.checkpoint import case_hash
    raw = make_raw(forcing={"amplitude": 0.004}, duration_periods=10)
    plain = case_hash(resolve(raw))
    assert case_hash(resolve(dict(raw, early_stop={"window_periods": 6}))) == plain  # (may gain it)
    assert case_hash(resolve(dict(raw, duration_periods=11))) != plain
    # integers and floats of the same rule resolve alike
    a = resolve(dict(raw, early_stop={"window_periods": 8})).early_stop
    assert a == resolve(dict(raw, early_stop={"window_periods": 8.0})).early_stop


def test_info_says_from_when_the_window_may_end():
    from conftest import make_raw

    from solver.runtime.info import info_text
    raw = make_raw(forcing={"amplitude": 0.004}, duration_periods=10)
    assert "early stop" not in info_text(resolve(raw))
    text = info_text(resolve(dict(raw, early_stop={"window_periods": 6, "min_periods": 3})))
    line = next(ln for ln in text.splitlines() if ln.startswith("early stop"))
    assert "(4 T)" in line and "(7 T)" in line and "whole run" in line
