"""model.precision = float32: the pair loops in single precision, the state in double.

What must hold:
- one evaluation of the rates on the same state agrees with float64 to float32 round-off
  (accelerations 1e-4 of their scale, 7.2e-6 measured; the continuity rate and the shifting
  2e-4, 2.0e-5 and 2.3e-5 measured; the viscous, diffusive and wall powers and the wall force
  1e-5, 2.1e-6 measured; the shifting powers, sums of cancelling terms, 5e-4, 4.7e-5 measured;
  numba 0.68.1, 2026-12-22);
- a forced, viscous, no-slip run of one period tracks the float64 run.  Round-off alone keeps
  the time series within 2.4e-6 of their scale; but the particle shifting has non-smooth
  switches (the free-surface classes at lambda = 0.4 and 0.75, the vicinity mark, the cap
  U_max/2), and where round-off moves a particle across one of them, that particle's shifting
  changes by O(1).  With numba 0.68.1 that happens once, at t = 0.78 s: the shifting powers jump
  to 2.6e-3 of their scale, E_C to 7.1e-5, F_x to 1.9e-4 (the earlier toolchain saw no switch in
  this period, 2e-6 throughout).  The bound, 1e-3 of each scale, admits such isolated switches
  and not a systematic error of single precision (the one-evaluation test holds that at round-off).
  The particles end where the float64 run's do to round-off (median 2.7e-6 dx), those around the
  switch within 1.7e-3 dx;
- the identities that hold to round-off in float64 (explicit P_N = residual form, wall-sum
  force = global balance; tests/test_physics.py, 1e-9) hold to float32 round-off (1e-6 and 1e-7
  of their scales; 1.4e-7 and 1.2e-8 measured).
The case keeps the kernel support these numbers were measured with, 2h = 2.7 dx: with the auto
support of 0.3.0 (3.0 dx at N = 5, more neighbours summed in float32) F_x agreed to 1.4e-5 of
its scale in the one run made (2026-12-15).
"""
import numpy as np
import pytest
from conftest import make_raw

from solver.case import resolve
from solver.runtime.simulation import run_case
from solver.sph.diagnostics import S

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


def test_float32_rates_agree_with_float64(pair):
    st = pair["float64"]["state"]
    out = {}
    for prec in ("float64", "float32"):
        sv = pair[prec]["solver"]
        sums = np.array(sv.rates(st.t, st.pos.copy(), st.vel.copy(), st.rho.copy(),
                                 st.mass.copy()))
        b = sv.backend
        out[prec] = {"sums": sums, "acc": np.array(b.fluid_accelerations()[0]),
                     "drho": np.array(b.drho[:b.nf]), "shift": np.array(b.shift[:b.nf])}
    a, b = out["float64"], out["float32"]
    for k, tol in (("acc", 1e-4), ("drho", 2e-4), ("shift", 2e-4)):
        assert np.max(np.abs(a[k] - b[k])) < tol * np.max(np.abs(a[k])), k
    for k, tol in (("P_V", 1e-5), ("P_V_turb", 1e-5), ("P_D", 1e-5), ("P_wall", 1e-5),
                   ("F_x", 1e-5), ("F_z", 1e-5), ("P_shift_C", 5e-4), ("P_shift_g", 5e-4)):
        i = S[k]
        assert abs(a["sums"][i] - b["sums"][i]) < tol * abs(a["sums"][i]), k


def test_float32_run_tracks_float64(pair):
    a, b = pair["float64"]["series"], pair["float32"]["series"]
    for k in SERIES:
        assert np.max(np.abs(a[k] - b[k])) < 1e-3 * np.max(np.abs(a[k])), k
    dx = resolve(make_raw()).dx
    dpos = np.linalg.norm(pair["float32"]["state"].pos - pair["float64"]["state"].pos, axis=1)
    assert np.median(dpos) < 1e-5 * dx  # 2.7e-6 dx measured
    assert dpos.max() < 1e-2 * dx  # 1.7e-3 dx: the particles around the switch (19 of 650 > 1e-4 dx)


def test_float32_identities_hold_to_single_round_off(pair):
    s = pair["float32"]["series"]
    scale = np.max(np.abs(s["P_V"])) + np.max(np.abs(s["P_NF"]))
    assert np.max(np.abs(s["P_N_residual_error"])) < 1e-6 * scale
    for a in "xyz":
        f, fg = s[f"F_{a}"], s[f"F_global_{a}"]
        assert np.max(np.abs(f - fg)) < 1e-7 * np.max(np.abs(s["F_z"]))
