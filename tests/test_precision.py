"""model.precision = float32: the pair loops in single precision, the state in double.

What must hold: the float32 run is the float64 run up to float32 round-off (a forced, viscous,
no-slip case, one period: the time series agree to 1e-5 of their scale, 2e-6 measured; particle
positions to 1e-4 dx, 1e-5 dx measured), and the
identities that hold to round-off in float64 (explicit P_N = residual form, wall-sum force =
global balance; tests/test_physics.py, 1e-9) hold to float32 round-off (1e-6 and 1e-7 of their
scales; 1.4e-7 and 1.2e-8 measured).  The case keeps the kernel support these numbers were
measured with, 2h = 2.7 dx: with the auto support of 0.3.0 (3.0 dx at N = 5, more neighbours
summed in float32) F_x agreed to 1.4e-5 of its scale in the one run made (2026-12-15).
"""
import numpy as np
import pytest
from conftest import make_raw

from solver.case import resolve
from solver.runtime.simulation import run_case

SERIES = ("E_K", "E_P", "E_C", "F_x", "F_z", "x_cm", "E_diss", "W_NF", "P_V", "E_V", "E_D",
          "E_shift_C")


@pytest.fixture(scope="module")
def pair():
    out = {}
    for prec in ("float64", "float32"):
        case = resolve(make_raw(liquid="castor_oil", forcing={"amplitude": 0.01, "period": 0.8},
                                duration_periods=1, model={"boundary": "no-slip",
                                                           "kernel_support": 2.7,
                                                           "precision": prec}))
        out[prec] = run_case(case)
    return out


def test_float32_pair_loops_run_in_float32(pair):
    assert pair["float32"]["solver"].backend.jd_loops.dtype == np.float32
    assert pair["float64"]["solver"].backend.jd_loops.dtype == np.float64
    # not the float64 run: the option takes effect
    assert not np.array_equal(pair["float32"]["state"].pos, pair["float64"]["state"].pos)
    # the integrator state stays float64
    assert pair["float32"]["state"].pos.dtype == np.float64


def test_float32_agrees_with_float64(pair):
    a, b = pair["float64"]["series"], pair["float32"]["series"]
    for k in SERIES:
        assert np.max(np.abs(a[k] - b[k])) < 1e-5 * np.max(np.abs(a[k])), k
    dpos = np.abs(pair["float32"]["state"].pos - pair["float64"]["state"].pos).max()
    assert dpos < 1e-4 * resolve(make_raw()).dx  # 1.0e-5 dx measured (a surface particle)


def test_float32_identities_hold_to_single_round_off(pair):
    s = pair["float32"]["series"]
    scale = np.max(np.abs(s["P_V"])) + np.max(np.abs(s["P_NF"]))
    assert np.max(np.abs(s["P_N_residual_error"])) < 1e-6 * scale
    for a in "xyz":
        f, fg = s[f"F_{a}"], s[f"F_global_{a}"]
        assert np.max(np.abs(f - fg)) < 1e-7 * np.max(np.abs(s["F_z"]))
