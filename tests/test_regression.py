"""Speed work must not change the physics.

The reference (tests/data/regression_reference.npz) was computed by the solver before the
pair-loop optimisations and validated them; it was recomputed once since, when the settling
phase became independent of the liquid's viscosity and wall condition (a deliberate
change of the initial state; it moved E_diss at the end of the two cases by 0.6 % and 2.2 %,
W_NF by 0.2 %).  These tests rerun the same small cases with the current code, on one thread,
and compare every time series and the final particle state.

Tolerance: the optimised pair loops sum the same terms in a different order (fused momentum
accumulators, fastmath reassociation), so results are not bitwise equal; round-off differences
of ~1e-15 per stage grow over the run.  We require 1e-9 of each time series' scale and 1e-7 for
the final state of single particles (a splashing particle amplifies round-off most: 9e-10 seen
for the roof case after the pair-loop rewrite, 8e-12 for the series), far below any physical
effect (a changed formula or a dropped term moves these numbers by > 1e-4).
"""
import os
import sys

import numba
import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "data"))

from make_regression_reference import CASES, run  # noqa: E402

REF = np.load(os.path.join(HERE, "data", "regression_reference.npz"))
RTOL = 1e-9
RTOL_STATE = 1e-7
# round-off monitors (differences of equal sums, ~1e-15 of their terms): not comparable
ROUNDOFF = {"series/P_N_residual_error"}
# series added after the reference was computed (the moments and the near-wall powers): not in it
NEW_SERIES = {f"series/{k}" for k in ("M_x", "M_y", "M_z", "M_global_x", "M_global_y",
                                      "M_global_z", "P_V_wall", "P_V_turb_wall", "E_V_wall",
                                      "E_V_turb_wall")}


@pytest.mark.parametrize("name", sorted(CASES))
def test_same_results_as_before_optimisation(name):
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        new = run(name)
    finally:
        numba.set_num_threads(saved)
    bad = []
    stored = {k.split("/", 1)[1] for k in REF.files if k.startswith(f"{name}/")}
    assert stored - set(new) == set(), "the run lacks series of the reference"
    for key, value in new.items():
        if key in ROUNDOFF or (key in NEW_SERIES and key not in stored):
            continue
        ref = REF[f"{name}/{key}"]
        assert value.shape == ref.shape, key
        scale = max(np.abs(ref).max(), 1e-300)
        if key.startswith("state/pos"):
            scale = 1.0  # metres: compare positions to 1e-9 m
        err = np.abs(value - ref).max() / scale
        if not err < (RTOL_STATE if key.startswith("state/") else RTOL):
            bad.append(f"{key}: max deviation {err:.3e} of scale {scale:.3e}")
    assert not bad, f"{name}: " + "; ".join(bad)
