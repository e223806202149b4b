"""Physics validation of the solver: hydrostatics, energy budget, force, extremes.

Fast cases run by default; the resolution-demanding ones (free decay and forced response at
N >= 10) are in test_validation_slow.py behind the ``slow`` marker.
"""
import numpy as np
import pytest
from conftest import PAPER_TANK, make_raw

from solver.case import resolve
from solver.physics.constants import G
from solver.runtime.simulation import run_case
from solver.sph.initial import hydrostatic_state
from solver.sph.integrate import Solver, State

PAPER_FORCING = {"amplitude": 0.0156 * 0.5901, "period": 0.9059, "ramp_periods": 15}


def _closure(series):
    e, b = series["E_diss"], series["E_diss_balance"]
    return abs(e[-1] - b[-1]) / abs(e[-1])


def _assert_stable(result, case):
    s, st = result["series"], result["state"]
    for k in ("E_K", "E_P", "F_x", "F_z", "E_diss"):
        assert np.all(np.isfinite(s[k])), k
    assert np.all(np.isfinite(st.pos)) and np.all(np.isfinite(st.vel))
    # no particle leaves the tank (the solver stops with exit code 3 if one gets 2h outside; a
    # splash particle that crosses a wall within a step is reflected back: an elastic wall
    # collision, counted in n_reflections and reported)
    assert np.all(st.pos >= 0) and np.all(st.pos <= np.array([case.length, case.width,
                                                            case.height]))
    assert st.n_reflections <= 1e-4 * result["stats"]["steps"] * st.pos.shape[0]


@pytest.fixture(scope="module")
def rest_run():
    case = resolve(make_raw(duration_periods=20, output={"sample_every_periods": 0.25}))
    return case, run_case(case)


def test_tank_at_rest(rest_run):
    case, r = rest_run
    s, st = r["series"], r["state"]
    e_ref = st.mass.sum() * G * case.depth / 2
    assert s["t"][-1] == pytest.approx(20 * case.T1)
    assert s["E_K"].max() < 1e-4 * e_ref
    z = st.pos[:, 2]
    p = case.c0 ** 2 * (st.rho - case.rho0)
    mid = np.abs(z - case.depth / 2) < 0.5 * case.dz
    assert mid.sum() > 50
    ratio = p[mid].mean() / (case.rho0 * G * (case.depth - z[mid])).mean()
    assert abs(ratio - 1) < 0.02
    _assert_stable(r, case)


def test_mass_is_exact_and_weight_on_tank(rest_run):
    case, r = rest_run
    s, st = r["series"], r["state"]
    m0 = hydrostatic_state(case)[3]
    assert np.array_equal(m0, st.mass)  # particle masses never change
    # the weight of the liquid is carried by the tank: F_z = -M g (time average at rest)
    assert np.mean(s["F_z"][len(s["F_z"]) // 2:]) == pytest.approx(-m0.sum() * G, rel=2e-3)


def test_stage_energy_identity_and_force_equivalence():
    """P_N explicit sum equals the residual form; wall-sum force equals the global balance.

    Identities of the scheme, to float64 round-off: run with float64 pair loops (float32 holds
    them to float32 round-off, tests/test_precision.py)."""
    case = resolve(make_raw(liquid="castor_oil", forcing={"amplitude": 0.01, "period": 0.8},
                            duration_periods=0.5, model={"boundary": "no-slip",
                                                         "precision": "float64"}))
    r = run_case(case)
    s = r["series"]
    scale = np.max(np.abs(s["P_V"])) + np.max(np.abs(s["P_NF"]))
    assert np.max(np.abs(s["P_N_residual_error"])) < 1e-9 * scale
    for a in "xyz":
        f, fg = s[f"F_{a}"], s[f"F_global_{a}"]
        assert np.max(np.abs(f - fg)) < 1e-9 * np.max(np.abs(s["F_z"]))


@pytest.fixture(scope="module")
def forced_viscous_run():
    # no-slip imposed: the wall layer (3.6 mm = 0.12 dx at N = 5) is below the auto threshold;
    # float64 pair loops: the force identity below is checked to float64 round-off
    case = resolve(make_raw(liquid="castor_oil", duration_periods=10,
                            forcing={"amplitude": 0.006, "period": 0.82, "ramp_periods": 2},
                            model={"boundary": "no-slip", "precision": "float64"}))
    return case, run_case(case)


def test_energy_budget_closes_forced_viscous(forced_viscous_run):
    case, r = forced_viscous_run
    s = r["series"]
    assert case.boundary == "no-slip"
    assert s["E_diss"][-1] > 0 and s["W_NF"][-1] > 0
    assert _closure(s) < 0.02
    # the wall-sum force equals the global-balance force to round-off
    for a in "xyz":
        assert np.max(np.abs(s[f"F_{a}"] - s[f"F_global_{a}"])) < 1e-9 * np.max(np.abs(s["F_z"]))
    # physical viscosity (with wall friction) dissipates: P_V <= 0 on average
    assert np.mean(s["P_V"]) < 0
    _assert_stable(r, case)


def _paper(**over):
    raw = {"tank": dict(PAPER_TANK), "fill_height": 0.2998, "liquid": "water",
           "forcing": dict(PAPER_FORCING), "resolution": 5, "duration_periods": 10,
           "output": {"sample_every_periods": 0.05}}
    raw.update(over)
    return resolve(raw)


EXTREMES = {
    "N4": dict(resolution=4, duration_periods=12),
    "water_free_slip_paper_forcing": dict(resolution=5, duration_periods=20,
                                          model={"boundary": "free-slip"}),
    "glycerin": dict(liquid="glycerin", resolution=5, duration_periods=12),
    "roof_impact": dict(resolution=5, duration_periods=6,
                        forcing={"amplitude": 0.05 * 0.5901, "period": 0.9059, "ramp_periods": 0}),
}


@pytest.mark.parametrize("name", list(EXTREMES))
def test_extremes_stay_stable(name):
    case = _paper(**EXTREMES[name])
    r = run_case(case)
    s = r["series"]
    _assert_stable(r, case)
    assert s["t"][-1] == pytest.approx(case.end_time)
    assert _closure(s) < 0.02, _closure(s)
    if name == "roof_impact":
        assert r["stats"]["max_z"] > case.height - 2 * case.h  # liquid reached the roof


def test_viscous_time_step_limit_engages_for_syrup():
    raw = {"tank": {"length": 0.1, "width": 0.0125, "height": 0.1}, "fill_height": 0.05,
           "liquid": {"density": 1400.0, "kinematic_viscosity": 0.1, "name": "syrup"},
           "forcing": {"amplitude": 0.002, "period": "auto"}, "resolution": 20,
           "end_time": 0.004, "output": {"sample_every_periods": 0.001},
           # from the hydrostatic lattice: the settling phase (acoustic steps, no viscosity) says
           # nothing about the viscous limit and took ~80 s of the test
           "model": {"settling_time": 0}}
    case = resolve(raw)
    r = run_case(case)
    counts = r["stats"]["dt_limit_counts"]
    assert counts["viscous"] == sum(counts.values()) > 0
    s = r["series"]
    assert np.all(s["dt_limit"] == 1.0)  # index of "viscous" in DT_LIMITS
    # dt = 0.031 min (2h)^2 rho_i / (mu + mu_T,i): at most the molecular value, LES lowers it a bit
    dt_nu = 0.031 * (2 * case.h) ** 2 / case.nu
    assert 0.9 * dt_nu < s["dt"][0] <= dt_nu * 1.01
    _assert_stable(r, case)
    assert _closure(s) < 0.02


def test_roof_drop_falls():
    """A drop just below the roof is not glued to it (roof-ghost pressure clamp, docs/model.md §5.2)."""
    case = resolve(make_raw(resolution=5))
    solver = Solver(case)
    d = case.dz
    k = np.arange(2) * d
    X, Y, Z = np.meshgrid(0.2 + k, 0.15 + k, case.height - 0.5 * d - k, indexing="ij")
    pos = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    n = pos.shape[0]
    st = State(pos.copy(), np.zeros((n, 3)), np.full(n, case.rho0), np.full(n, case.rho0 * d ** 3))
    sums = solver.rates(0.0, st.pos, st.vel, st.rho, st.mass)
    for _ in range(40):
        dt, _ = solver.time_step(sums)
        solver.step(st, dt, sums)
        sums = solver.rates(st.t, st.pos, st.vel, st.rho, st.mass)
    fall = (pos[:, 2] - st.pos[:, 2]).mean()
    assert fall > 0.25 * 0.5 * G * st.t ** 2  # falls under gravity, not held by suction
