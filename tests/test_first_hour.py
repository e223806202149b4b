"""What a new user meets first: default outputs, the CLI's answers to wrong input, --version, info."""
import glob
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import make_raw

from solver import __version__
from solver.case import resolve
from solver.post.matrix import case_raw
from solver.runtime.cost import estimate

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def _raw(**over):
    """make_raw with end_time instead of duration_periods where given."""
    raw = make_raw(**over)
    if "end_time" in over:
        raw.pop("duration_periods")
    return raw


def _run(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ, OMP_WAIT_POLICY="passive"))


def test_a_run_without_output_keys_writes_the_final_state_and_ends_its_series_at_the_end(tmp_path):
    # 0.33 s is not a whole number of sample intervals (0.025 T = 0.0197 s): the last interval
    # is shorter, and the series still ends at the end time
    raw = _raw(resolution=4, end_time=0.33, forcing={"amplitude": 0.004, "period": 0.8},
                   model={"settling_time": 0.05})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run.h5"
    r = _run("run", case, "-o", out, "--threads", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        t = f["timeseries/t"][()]
        dt = f["timeseries/dt"][()]
        assert abs(t[-1] - 0.33) <= dt.max()
        assert abs(t[-1] - 0.33) < 1e-12
        snaps = f["snapshots"]
        times = sorted(float(snaps[k].attrs["t"]) for k in snaps)
        assert times[0] == 0.0 and abs(times[-1] - 0.33) < 1e-12  # auto cadence: 0 and the end
        last = snaps[sorted(snaps)[-1]]
        assert last["position"].shape == (f.attrs["n_fluid"], 3)
    xdmf = ET.parse(tmp_path / "run.xdmf")
    assert len(xdmf.getroot().findall(".//Grid[@GridType='Uniform']")) == len(times)


def test_snapshot_times_beyond_the_end_are_warned_about(tmp_path):
    raw = make_raw(resolution=4, duration_periods=0.2, model={"settling_time": 0.02},
                   output={"snapshot_periods": [0.1, 5.0], "snapshot_every_periods": None})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    r = _run("run", case, "-o", tmp_path / "run.h5", "--threads", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "after the end of the run" in warn[0] and "3.936" in warn[0], r.stderr
    with h5py.File(tmp_path / "run.h5", "r") as f:  # 0.1 T and the final state
        assert len(f["snapshots"]) == 2
    r = _run("info", case)
    assert "warning: output: 1 snapshot time(s) after the end" in r.stdout


@pytest.mark.parametrize("name", ["x.txt", "x", "results.csv"])
def test_an_output_name_that_is_not_hdf5_is_refused(tmp_path, name):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(resolution=4)))
    r = _run("run", case, "-o", tmp_path / name)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and ".h5" in r.stderr and name in r.stderr
    assert os.listdir(tmp_path) == ["case.yaml"]


def test_an_existing_result_is_not_overwritten_without_being_asked(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(_raw(resolution=4, end_time=0.02, model={"settling_time": 0})))
    out = tmp_path / "run.h5"
    out.write_bytes(b"precious")
    r = _run("run", case, "-o", out, "--quiet")
    assert r.returncode == 2 and "--overwrite" in r.stderr and r.stderr.count("\n") == 1
    assert out.read_bytes() == b"precious"
    r = _run("run", case, "-o", out, "--quiet", "--overwrite", "--threads", "1")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "complete"


def test_version_and_a_help_without_markup():
    r = _run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"sph-slosh {__version__}"
    r = _run("--help")
    assert r.returncode == 0 and "``" not in r.stdout and "docs/case-file.md" in r.stdout


@pytest.mark.parametrize("folder", ["benchmarks/calibration_2026-12-13",
                                    "benchmarks/calibration_2026-12-15",
                                    "benchmarks/calibration_2026-12-20"])
def test_info_estimates_the_default_campaign_within_30_percent_of_its_measured_wall_times(folder):
    """The cost model against a campaign's Snakemake benchmark files (the runs two at a time on one
    thread each, as `snakemake --cores 2` runs them): the development machine the constants were
    measured on (speed factor 1), and the reference campaign on another machine, scaled by the
    speed factor `sph-slosh calibrate` measured there in the same sitting (machine.json).

    Each campaign is scaled by the one-thread speed of the code and machine it ran on
    (machine.json: the calibrate measurement before it, or the benchmark of the day), so a
    faster solver, which moves the model's constant, leaves the older campaigns valid checks of
    the model's other factors (small N, sloshing, two jobs sharing the cores)."""
    import json

    from solver.runtime.cost import SECONDS_PER_PARTICLE_STEP
    with open(os.path.join(ROOT, folder, "machine.json"), encoding="utf-8") as fh:
        machine = json.load(fh)
    fps = machine.get("before", machine)["fluid_particle_steps_per_s"]
    speed = 1.0 / (SECONDS_PER_PARTICLE_STEP * fps)
    with open(os.path.join(ROOT, "config", "config.yaml"), encoding="utf-8") as fh:
        config = yaml.safe_load(fh)
    files = sorted(glob.glob(os.path.join(ROOT, folder, "benchmarks", "*.tsv")))
    assert len(files) >= 8
    errors = {}
    for f in files:
        liquid, n = re.match(r"(.+)_N(\d+)(_r\d+)?\.tsv", os.path.basename(f)).groups()[:2]
        measured = float(pd.read_csv(f, sep="\t")["s"].iloc[0])
        # the model settings the run had: its summary's kernel support and wall (runs of
        # sph-slosh <= 0.2.0 have neither: 2h = 2.7 dx and the wall rule of then, free-slip at
        # N = 5-7 except glycerin N = 7; the wall does not change the cost)
        summary = os.path.join(ROOT, folder, "summaries", os.path.basename(f)[:-4] + ".json")
        ran = json.load(open(summary, encoding="utf-8")) if os.path.exists(summary) else {}
        support = ran.get("kernel_support")
        config["model"] = {"kernel_support": 2.7 if support is None or support != support
                           else float(support)}
        case = resolve(case_raw(config, liquid, int(n)))
        est = estimate(case, threads=config["threads_per_run"], jobs=2, cached=True, speed=speed)
        errors[os.path.basename(f)] = est["wall_s"] / measured - 1.0
    assert all(abs(e) < 0.3 for e in errors.values()), errors


def test_progress_after_a_resume_counts_this_process_steps_only():
    import io
    import time as _time

    from solver.runtime.observers import Progress
    from solver.sph.integrate import State

    case = resolve(make_raw(resolution=4, duration_periods=10))
    buf = io.StringIO()
    prog = Progress(case, every=1e9, stream=buf)
    state = State(np.zeros((1, 3)), np.zeros((1, 3)), np.ones(1), np.ones(1),
                  t=0.5 * case.end_time, step=100000)
    prog.start(state.t, case.end_time, state.step)  # resumed at half time, step 100000
    _time.sleep(0.2)
    state.t, state.step = 0.6 * case.end_time, 100010
    prog(state, force=True)
    line = buf.getvalue()
    rate = float(re.search(r"([\d.]+) steps/s", line).group(1))
    eta = float(re.search(r"ETA\s+([\d.]+) s", line).group(1))
    wall = float(re.search(r"wall\s+([\d.]+) s", line).group(1))
    assert rate < 10 / 0.2 * 1.01  # 10 steps in >= 0.2 s, not 100010
    assert eta == pytest.approx(4 * wall, rel=0.05)  # 40 % of the run left at 10 % per wall


def test_calibrate_stores_a_speed_factor_that_info_uses(tmp_path):
    path = tmp_path / "calibration.json"
    r = _run("calibrate", "--output", path)
    assert r.returncode == 0, r.stderr
    import json
    d = json.loads(path.read_text())
    assert 0.05 < d["speed_factor"] < 20 and d["fluid_particle_steps_per_s"] > 0
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(resolution=4)))
    env = dict(os.environ, SPH_SLOSH_CALIBRATION=str(path))
    env.pop("SPH_SLOSH_SPEED_FACTOR", None)
    r = subprocess.run([sys.executable, "-m", "solver", "info", str(case)], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode == 0 and f"speed factor {d['speed_factor']:.3g} from {path}" in r.stdout


def test_info_knows_when_the_kernels_are_in_numba_s_cache():
    """`info` adds the compile time only on a cold cache: once a kernel of the pair loops has been
    compiled with cache=True here, kernels_cached() finds it (it must look where numba writes
    the cache of solver/sph/rates.py, or in $NUMBA_CACHE_DIR)."""
    from solver.runtime.cost import kernels_cached
    from solver.sph import rates
    assert rates.normalised(3.0, 0.0, 4.0)[0] == pytest.approx(0.6)
    assert kernels_cached()
