"""The cost model against whole runs of this project timed on a quiet machine (the refit of
solver.runtime.cost's slosh factors, docs/performance.md "Estimating a run"): a run from rest
that swirls, and a refined run that spends every step in the established flow."""
import os
import re

import pytest

from solver.case import resolve
from solver.case.loading import load_raw
from solver.runtime.cost import estimate

HERE = os.path.dirname(os.path.abspath(__file__))
REFINE = os.path.join(os.path.dirname(HERE), "reference_results", "refine")

# (case file, its solver log): runs with nothing else on the machine, but for a test job beside
# the N = 20 one for 18 of its 86 minutes (docs/performance.md)
QUIET_RUNS = [("sunflower_oil_N14_r0_to55.yaml", "sunflower_oil_N14_r0_to55.log"),
              ("sunflower_oil_N20_rf14_r1.yaml", "sunflower_oil_N20_rf14_r1.log")]


def _wall(log):
    with open(os.path.join(REFINE, "logs", log), encoding="utf-8") as fh:
        done = [m for m in re.finditer(r"done: (\d+) steps in ([\d.]+) s", fh.read())]
    return float(done[-1].group(2))


@pytest.mark.parametrize("case_file,log", QUIET_RUNS)
def test_the_cost_model_predicts_the_committed_quiet_runs_within_20_percent(case_file, log):
    """The estimate on 2 threads with the kernels cached and the development machine's speed is
    within 20 % of the run's measured wall time (the runs' machine)."""
    case = resolve(load_raw(os.path.join(REFINE, "states", case_file)))
    est = estimate(case, threads=2, cached=True, speed=1.0)["wall_s"]
    wall = _wall(log)
    assert abs(est / wall - 1.0) < 0.2, (case_file, est, wall)
