"""Regenerate tests/data/regression_reference.npz (speed work must not change results).

The reference was produced by the solver BEFORE the pair-loop optimisations (commit 441844d);
test_regression.py reruns the same cases with the current code and compares.  Regenerate only
after a deliberate change of the numerics, and say so in the commit message.

usage: python tests/data/make_regression_reference.py
"""
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from conftest import make_raw  # noqa: E402

from solver.case import resolve  # noqa: E402
from solver.runtime.simulation import run_case  # noqa: E402

CASES = {
    # resonant forcing, viscous no-slip liquid, LES and dynamic density diffusion on
    # (the model choices are pinned: the reference was made when auto gave these, in float64,
    # the only precision before model.precision existed, with the kernel support 2.7 dx that was
    # the default before the auto support rule)
    "castor_forced": make_raw(liquid="castor_oil", duration_periods=2,
                              forcing={"amplitude": 0.006, "ramp_periods": 0.5},
                              model={"boundary": "no-slip", "turbulence": "les",
                                     "precision": "float64", "kernel_support": 2.7},
                              output={"sample_every_periods": 0.05}),
    # water, free-slip walls, a large forcing that throws liquid at the roof (roof ghosts)
    "water_roof": make_raw(tank={"length": 0.4, "width": 0.3, "height": 0.2},
                           duration_periods=1.5, forcing={"amplitude": 0.02},
                           model={"boundary": "free-slip", "turbulence": "les",
                                  "precision": "float64", "kernel_support": 2.7},
                           output={"sample_every_periods": 0.05}),
}


def run(name):
    r = run_case(resolve(CASES[name]))
    out = {f"series/{k}": np.asarray(v) for k, v in r["series"].items()}
    out["state/pos"], out["state/vel"], out["state/rho"] = r["state"].pos, r["state"].vel, r["state"].rho
    return out


def main():
    import numba
    numba.set_num_threads(1)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=HERE).stdout.strip()
    data = {"commit": np.array(commit)}
    for name in CASES:
        for k, v in run(name).items():
            data[f"{name}/{k}"] = v
    np.savez_compressed(os.path.join(HERE, "regression_reference.npz"), **data)
    print("written, commit", commit)


if __name__ == "__main__":
    main()
