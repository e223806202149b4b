"""Bad input: one-line errors naming the key, exit code 2, nothing written (docs/case-file.md)."""
import os
import subprocess
import sys

import pytest
import yaml
from conftest import make_raw

from solver.case import CaseError, resolve, set_by_path

BAD = [
    ("unknown top key", {"resolutoin": 5}, "resolutoin"),
    ("unknown model key", {"model": {"bondary": "no-slip"}}, "model.bondary"),
    ("wrong type", {"resolution": "ten"}, "resolution"),
    ("float resolution", {"resolution": 5.5}, "resolution"),
    ("bad choice", {"model": {"boundary": "slippy"}}, "model.boundary"),
    ("negative length", {"tank": {"length": -0.4, "width": 0.3, "height": 0.3}}, "tank.length"),
    ("zero width", {"tank": {"length": 0.4, "width": 0.0, "height": 0.3}}, "tank.width"),
    ("negative viscosity", {"liquid": {"density": 1000, "kinematic_viscosity": -1e-6}},
     "liquid.kinematic_viscosity"),
    ("zero density", {"liquid": {"density": 0, "kinematic_viscosity": 1e-6}}, "liquid.density"),
    ("unknown liquid", {"liquid": "honey"}, "liquid"),
    ("fill at roof", {"fill_height": 0.3}, "fill_height"),
    ("fill above roof", {"fill_height": 0.5}, "fill_height"),
    ("too coarse", {"resolution": 1}, "resolution"),
    ("zero resolution", {"resolution": 0}, "resolution"),
    ("no layers across", {"tank": {"length": 0.4, "width": 0.01, "height": 0.3}}, "resolution"),
    ("zero period", {"forcing": {"amplitude": 0.01, "period": 0}}, "forcing.period"),
    ("negative period", {"forcing": {"amplitude": 0.01, "period": -1.0}}, "forcing.period"),
    ("negative amplitude", {"forcing": {"amplitude": -0.01, "period": 1.0}}, "forcing.amplitude"),
    ("both durations", {"end_time": 1.0}, "duration_periods"),
    ("bad wave mode", {"initial_wave": {"mode": [0, 0], "amplitude": 0.01}}, "initial_wave.mode"),
    ("negative c0", {"model": {"sound_speed": -3}}, "model.sound_speed"),
    ("bool as number", {"model": {"cfl": True}}, "model.cfl"),
    ("inner skin above skin", {"model": {"neighbour_skin": 0.1, "neighbour_inner_skin": 0.2}},
     "model.neighbour_inner_skin"),
    ("early stop of a free decay", {"early_stop": True}, "early_stop"),
    ("early stop unknown key", {"forcing": {"amplitude": 0.01}, "early_stop": {"ci": 0.01}},
     "early_stop.ci"),
    ("early stop negative share", {"forcing": {"amplitude": 0.01},
                                   "early_stop": {"ci_share": -0.01}}, "early_stop.ci_share"),
    ("early stop too few periods", {"forcing": {"amplitude": 0.01},
                                    "early_stop": {"min_periods": 2}}, "early_stop.min_periods"),
    ("early stop lag above 1", {"forcing": {"amplitude": 0.01}, "early_stop": {"max_lag1": 2}},
     "early_stop.max_lag1"),
    ("early stop window longer than the run", {"forcing": {"amplitude": 0.01},
                                               "early_stop": {"window_periods": 2}},
     "early_stop.window_periods"),
    ("early stop minimum beyond the window", {"forcing": {"amplitude": 0.01}, "duration_periods": 9,
                                              "early_stop": {"window_periods": 4}},
     "early_stop.min_periods"),
    ("early stop not a mapping", {"forcing": {"amplitude": 0.01}, "early_stop": "soon"},
     "early_stop"),
]


@pytest.mark.parametrize("what,over,key", BAD, ids=[b[0] for b in BAD])
def test_resolve_rejects(what, over, key):
    with pytest.raises(CaseError) as e:
        resolve(make_raw(**over))
    msg = str(e.value)
    assert f"'{key}" in msg and "\n" not in msg


def test_missing_duration():
    raw = make_raw()
    del raw["duration_periods"]
    with pytest.raises(CaseError, match="duration_periods"):
        resolve(raw)


def test_set_override_parsed_as_yaml_scalar():
    raw = make_raw()
    set_by_path(raw, "model.boundary=no-slip")
    set_by_path(raw, "model.cfl=0.5")
    set_by_path(raw, "forcing.amplitude=1e-3")
    c = resolve(raw)
    assert c.boundary == "no-slip" and c.model["cfl"] == 0.5 and c.amplitude == 1e-3
    set_by_path(raw, "model.cfl=__import__('os')")
    with pytest.raises(CaseError, match="model.cfl"):
        resolve(raw)


def _cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "solver", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


CLI_BAD = [BAD[0], BAD[2], BAD[5], BAD[7], BAD[10], BAD[12], BAD[15]]


@pytest.mark.parametrize("what,over,key", CLI_BAD, ids=[b[0] for b in CLI_BAD])
def test_cli_exit_code_2_and_nothing_written(tmp_path, what, over, key):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(**over)))
    out = tmp_path / "out.h5"
    r = _cli(["run", str(case), "-o", str(out)], tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0]
    assert sorted(os.listdir(tmp_path)) == ["case.yaml"]


def test_cli_set_error_and_unwritable_output(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw()))
    r = _cli(["run", str(case), "-o", str(tmp_path / "o.h5"), "--set", "model.kernel_support=-2"],
             tmp_path)
    assert r.returncode == 2 and "model.kernel_support" in r.stderr
    r = _cli(["run", str(case), "-o", str(tmp_path / "missing" / "o.h5")], tmp_path)
    assert r.returncode == 2 and "does not exist" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["case.yaml"]


def test_cli_info(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(liquid="castor_oil")))
    r = _cli(["info", str(case)], tmp_path)
    assert r.returncode == 0, r.stderr
    for word in ("dx =", "c0 =", "Re =", "no-slip", "Stokes", "fluid particles", "steps"):
        assert word in r.stdout
    assert sorted(os.listdir(tmp_path)) == ["case.yaml"]
