"""The CLI run and the HDF5 / XDMF output contract (docs/case-file.md and docs/output.md)."""
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import yaml
from conftest import make_raw

CONTRACT = ("t", "E_K", "E_P", "E_M", "W_NF", "P_NF", "P_V", "P_V_turb", "P_N", "E_diss",
            "E_diss_balance", "F_x", "F_y", "F_z", "x_tank", "a_tank", "dt")
ROOT_ATTRS = ("status", "case_yaml", "solver_version", "n_fluid", "dx", "h", "c0", "mass", "steps",
              "wall_seconds")


def test_cli_run_writes_the_contract(tmp_path):
    raw = make_raw(resolution=4, duration_periods=0.5, liquid="sunflower_oil",
                   forcing={"amplitude": 0.004, "period": 0.8},
                   model={"settling_time": 0.05, "boundary": "no-slip"},
                   output={"sample_every_periods": 0.05, "snapshot_periods": [0, 0.25, 0.5]})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run.h5"
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(case), "-o", str(out),
                        "--threads", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "[sph-slosh]" in r.stderr and "done" in r.stderr
    with h5py.File(out, "r") as f:
        for a in ROOT_ATTRS:
            assert a in f.attrs, a
        assert f.attrs["status"] == "complete"
        resolved = yaml.safe_load(f.attrs["case_yaml"])
        assert resolved["boundary"] == "no-slip" and "boundary" in resolved["decisions"]
        n = f["timeseries/t"].shape[0]
        assert n == 11
        for k in CONTRACT:
            d = f["timeseries"][k]
            assert d.dtype == np.float64 and d.shape == (n,), k
        t = f["timeseries/t"][()]
        assert np.allclose(np.diff(t), 0.05 * 0.8)
        snaps = sorted(f["snapshots"])
        assert len(snaps) == 3
        g = f["snapshots"][snaps[1]]
        assert abs(g.attrs["t"] - 0.2) < 1e-9
        nf = int(f.attrs["n_fluid"])
        assert g["position"].shape == (nf, 3) and g["velocity"].shape == (nf, 3)
        assert g["pressure"].shape == (nf,) and g["density"].shape == (nf,)
        e, b = f["timeseries/E_diss"][()], f["timeseries/E_diss_balance"][()]
        assert abs(e[-1] - b[-1]) < 0.02 * abs(e[-1])
    xdmf = ET.parse(tmp_path / "run.xdmf").getroot()
    grids = xdmf.findall(".//Grid[@GridType='Uniform']")
    assert len(grids) == 3
    assert "run.h5:/snapshots/00001/position" in ET.tostring(grids[1], encoding="unicode")


def test_unstable_run_exits_3_and_keeps_data(tmp_path):
    raw = make_raw(resolution=4, duration_periods=2, model={"settling_time": 0, "sound_speed": 1.5},
                   forcing={"amplitude": 0.01, "period": 0.8})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "bad.h5"
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(case), "-o", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 3, r.stderr
    assert "unstable" in r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed"
        reason = f.attrs["reason"]
        assert "t =" in reason and "step" in reason
        assert f["timeseries/t"].shape[0] >= 1


def test_interrupted_run_is_not_marked_complete(tmp_path, monkeypatch):
    from solver.case import resolve
    from solver.runtime import simulation

    calls = {"n": 0}

    def interrupt(self, state, force=False):
        calls["n"] += 1
        if calls["n"] == 30 and not force:
            raise KeyboardInterrupt

    monkeypatch.setattr(simulation.Progress, "__call__", interrupt)
    case = resolve(make_raw(resolution=4, duration_periods=2, model={"settling_time": 0}))
    out = tmp_path / "int.h5"
    try:
        simulation.run_case(case, out_path=str(out))
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("the interrupt did not propagate")
    # the run has not ended: no result file, the partial file says what it is
    assert not out.exists()
    with h5py.File(str(out) + ".partial", "r") as f:
        assert f.attrs["status"] == "interrupted"
        assert "interrupted" in f.attrs["reason"] and "KeyboardInterrupt" in f.attrs["reason"]
        assert f["timeseries/t"].shape[0] >= 1
