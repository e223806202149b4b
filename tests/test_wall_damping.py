"""The near-wall damping of the eddy viscosity (model.les_wall_damping: mixing-length): the factor
y^2 / (y^2 + (C_s 2h/kappa)^2) on nu_t at no-slip walls, nothing elsewhere, and an energy budget
that still closes."""
import numpy as np
import pytest

from solver.case import resolve
from solver.post.energy import closure_error
from solver.runtime.simulation import run_case
from solver.runtime.settling import settling_start
from solver.sph.discretisation import KARMAN
from solver.sph.integrate import Solver
from tests.conftest import make_raw

OIL = {"liquid": "castor_oil", "resolution": 6,
       "forcing": {"amplitude": 0.005, "ramp_periods": 0.5}}


def _mu_t(damping, precision="float32"):
    case = resolve(make_raw(**OIL, model={"turbulence": "les", "les_wall_damping": damping,
                                          "precision": precision}))
    solver = Solver(case)
    st = settling_start(case)
    rng = np.random.default_rng(3)
    st.vel[:] = 0.05 * rng.standard_normal(st.vel.shape)  # a sheared flow: ||D|| > 0
    solver.rates(0.0, st.pos, st.vel, st.rho, st.mass)
    return case, st, solver.backend.mu_t[:st.pos.shape[0]].copy()


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_damping_is_the_mixing_length_factor_of_the_wall_distance(precision):
    case, st, plain = _mu_t("none", precision)
    _, _, damped = _mu_t("mixing-length", precision)
    assert case.boundary == "no-slip"
    p = st.pos
    y = np.minimum.reduce([p[:, 0], case.length - p[:, 0], p[:, 1], case.width - p[:, 1],
                           p[:, 2], case.height - p[:, 2]])
    ell2 = (case.model["smagorinsky_constant"] * 2 * case.h / KARMAN) ** 2
    expect = plain * y * y / (y * y + ell2)
    on = plain > 0
    assert on.sum() > 0.5 * len(plain)
    tol = 1e-5 if precision == "float32" else 1e-12
    np.testing.assert_allclose(damped[on], expect[on], rtol=tol, atol=0)
    # the first layer at a wall keeps a small share, the centre almost all
    near = on & (y < 0.6 * case.dx)
    assert near.any() and np.all(damped[near] < 0.2 * plain[near])


def test_damping_off_by_default_and_inactive_on_free_slip_walls():
    case = resolve(make_raw(**OIL, model={"turbulence": "les"}))
    assert case.model["les_wall_damping"] == "none" and "les_wall_damping" not in case.decisions
    fs = resolve(make_raw(**OIL, model={"turbulence": "les", "boundary": "free-slip",
                                        "les_wall_damping": "mixing-length"}))
    assert "inactive" in fs.decisions["les_wall_damping"]
    on = resolve(make_raw(**OIL, model={"turbulence": "les", "les_wall_damping": "mixing-length"}))
    assert "mixing length" in on.decisions["les_wall_damping"]


def test_energy_budget_closes_with_the_damping():
    case = resolve(make_raw(**OIL, duration_periods=2,
                            model={"turbulence": "les", "les_wall_damping": "mixing-length"}))
    r = run_case(case)
    s = r["series"]
    assert closure_error(s["E_diss"], s["E_diss_balance"]) < 0.02  # the campaigns' bound
    assert s["E_V_turb"][-1] > 0
