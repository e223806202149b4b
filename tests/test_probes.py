"""Wave gauges and pressure probes (output.probes)."""
import os

import numpy as np
import pytest
from conftest import SMALL_TANK, make_raw

from solver.case import CaseError, resolve
from solver.runtime.output import read_probes, read_timeseries
from solver.runtime.simulation import run_case
from solver.runtime.stop import Interrupted

L, W = SMALL_TANK["length"], SMALL_TANK["width"]
PROBES = [{"name": "gauge_wall", "type": "elevation", "x": 0.0, "y": W / 2},
          {"name": "gauge_mid", "type": "elevation", "x": L / 2, "y": W / 2},
          {"name": "p_low", "type": "pressure", "position": [L / 2, W / 2, 0.03]},
          {"name": "p_mid", "type": "pressure", "position": [L / 2, W / 2, 0.075]},
          {"name": "p_air", "type": "pressure", "position": [L / 2, W / 2, 0.25]}]


def test_pressure_probes_at_rest_read_the_hydrostatic_pressure(tmp_path):
    case = resolve(make_raw(duration_periods=3, output={"sample_every_periods": 0.1,
                                                        "probes": PROBES}))
    out = str(tmp_path / "r.h5")
    run_case(case, out_path=out)
    pr, ts = read_probes(out), read_timeseries(out)
    assert set(pr) == {p["name"] for p in PROBES}
    assert all(len(v) == len(ts["t"]) for v in pr.values())
    g, H = 9.81, case.depth
    for name, z in (("p_low", 0.03), ("p_mid", 0.075)):
        p = pr[name][-10:].mean()
        assert abs(p / (case.rho0 * g * (H - z)) - 1.0) < 0.01, (name, p)  # -0.05 %, -0.75 % seen
    assert np.all(np.isnan(pr["p_air"]))  # above the liquid: dry
    assert abs(pr["gauge_mid"][-1] - H) < case.dz  # the gauge's resolution


def test_a_gauge_at_the_wall_mid_point_is_the_wall_elevation_and_probes_survive_a_resume(tmp_path):
    raw = make_raw(duration_periods=1.2, forcing={"amplitude": 0.01, "ramp_periods": 0.3},
                   output={"sample_every_periods": 0.05, "probes": PROBES[:1] + PROBES[2:3],
                           "checkpoint_every_seconds": 1e9})
    full, part = str(tmp_path / "full.h5"), str(tmp_path / "part.h5")
    run_case(resolve(raw), out_path=full)
    pr, ts = read_probes(full), read_timeseries(full)
    assert np.ptp(ts["eta_x0"]) > 0.003  # the liquid moves
    assert np.array_equal(pr["gauge_wall"] - resolve(raw).depth, ts["eta_x0"])

    class StopAfter:
        calls = 0

        @property
        def signum(self):
            StopAfter.calls += 1
            return 15 if StopAfter.calls > 40 else 0

    with pytest.raises(Interrupted):
        run_case(resolve(raw), out_path=part, stop=StopAfter())
    assert os.path.exists(part + ".ckpt")
    run_case(resolve(raw), out_path=part)
    resumed = read_probes(part)
    for k in pr:
        assert np.array_equal(pr[k], resumed[k]), k


@pytest.mark.parametrize("probes,key", [
    ([PROBES[0], dict(PROBES[1], name="gauge_wall")], "output.probes[1].name"),
    ([{"name": "p", "type": "pressure", "position": [L / 2, W / 2, 0.31]}], "output.probes[0]"),
    ([{"name": "g", "type": "elevation", "x": -0.01, "y": 0.1}], "output.probes[0]"),
    ([{"name": "g", "type": "elevation", "x": 0.1, "y": 0.1, "z": 0.0}], "output.probes[0].z"),
    ([{"name": "g", "type": "gauge", "x": 0.1, "y": 0.1}], "output.probes[0].type"),
    ([{"name": "g", "type": "elevation", "x": 0.1}], "output.probes[0].y"),
    ([{"name": "a b", "type": "elevation", "x": 0.1, "y": 0.1}], "output.probes[0].name"),
    ({"name": "g"}, "output.probes"),
])
def test_bad_probes_are_clear_errors(probes, key):
    with pytest.raises(CaseError) as e:
        resolve(make_raw(output={"probes": probes}))
    assert key in str(e.value)
