"""Runs that survive: kill -9 and resume, SIGTERM, changed case, instability, bad folder.

Resumed runs are compared with an uninterrupted run of the same command and thread count
BITWISE: every pair loop is a gather loop with a fixed order, the reductions split the same way
for the same thread count, and the checkpoint restores the neighbour list exactly (it is a
function of the saved reference positions), and every run executes the same compiled code (the
fast-math kernels always run as loaded from numba's cache: tests/test_compile_cache.py).
"""
import os
import random
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest
import yaml
from conftest import assert_same_outputs, make_raw, quiet_env, run_cmd

RAW = make_raw(resolution=4, duration_periods=6, forcing={"amplitude": 0.004, "ramp_periods": 1},
               output={"sample_every_periods": 0.05, "snapshot_periods": [1, 3, 5],
                       "checkpoint_every_seconds": 0.5})


_cmd, _env = run_cmd, quiet_env


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    case = d / "case.yaml"
    case.write_text(yaml.safe_dump(RAW))
    # Warm numba's cache first, so that the runs below time their checkpoints without compiling
    # (compiled or loaded, the kernels give the same bits: tests/test_compile_cache.py).
    warm = d / "warm.yaml"
    warm.write_text(yaml.safe_dump(dict(RAW, duration_periods=0.1)))
    r = subprocess.run(_cmd(warm, d / "warm.h5"), capture_output=True, text=True, timeout=600,
                       env=_env())
    assert r.returncode == 0, r.stderr
    out = d / "ref.h5"
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    return case, out


def _same_results(a, b):
    assert_same_outputs(a, b)


def _wait_for(path, timeout=120):
    t0 = time.time()
    while not os.path.exists(path):
        if time.time() - t0 > timeout:
            raise AssertionError(f"{path} never appeared")
        time.sleep(0.05)


def test_kill_9_then_resume_is_bitwise_equal(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "run.h5"
    p = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    _wait_for(str(out) + ".ckpt")  # at least one checkpoint, then a random moment
    time.sleep(random.uniform(0.0, 1.5))
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert p.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    assert not out.exists() and os.path.exists(str(out) + ".partial")
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert "resuming from the checkpoint" in r.stderr
    assert not os.path.exists(str(out) + ".ckpt") and not os.path.exists(str(out) + ".partial")
    _same_results(out, ref)


def test_sigterm_checkpoints_exits_fast_and_resumes(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "run.h5"
    p = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    _wait_for(str(out) + ".partial")
    time.sleep(1.0)
    t0 = time.time()
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    assert time.time() - t0 < 5.0
    assert p.returncode == 128 + signal.SIGTERM
    assert "checkpoint written" in p.stderr.read()
    assert not out.exists()
    with h5py.File(str(out) + ".partial", "r") as f:  # a valid file that says what it is
        assert f.attrs["status"] == "interrupted"
    # a changed case is refused (nothing touched), unless --restart
    r = subprocess.run(_cmd(case, out, "--set", "model.cfl=0.5"), capture_output=True, text=True,
                       timeout=600, env=_env())
    assert r.returncode == 2 and "different case" in r.stderr and "--restart" in r.stderr
    assert os.path.exists(str(out) + ".ckpt")
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    _same_results(out, ref)


def test_restart_ignores_the_checkpoint(reference, tmp_path):
    case, _ = reference
    out = tmp_path / "run.h5"
    p = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    _wait_for(str(out) + ".ckpt")
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    r = subprocess.run(_cmd(case, out, "--set", "duration_periods=1", "--restart"),
                       capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert "resuming" not in r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "complete" and f.attrs["steps"] > 0


def test_checkpoint_of_another_format_is_refused_with_the_way_out(reference, tmp_path):
    """A checkpoint from a solver with another checkpoint format: exit 2, the message names the
    file and --restart, nothing is touched (the output does not appear, the checkpoint stays)."""
    case, _ = reference
    out = tmp_path / "run.h5"
    ckpt = str(out) + ".ckpt"
    with h5py.File(ckpt, "w") as f:
        f.attrs["format"] = 1
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 2, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1  # one line
    assert "format 1" in errors[0] and "--restart" in errors[0] and ckpt in errors[0]
    assert not out.exists() and os.path.exists(ckpt)


def test_unstable_run_names_cause_step_and_particle(tmp_path):
    raw = make_raw(resolution=4, duration_periods=2, model={"settling_time": 0, "sound_speed": 1.5},
                   forcing={"amplitude": 0.01, "period": 0.8})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "bad.h5"
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 3
    msg = r.stderr
    assert "t =" in msg and "step" in msg and "particle" in msg
    assert any(q in msg for q in ("density", "non-finite", "left the tank", "time step"))
    assert not os.path.exists(str(out) + ".partial") and not os.path.exists(str(out) + ".ckpt")
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed" and "step" in f.attrs["reason"]
        t = f["timeseries/t"][()]
        assert len(t) >= 1 and np.all(np.isfinite(f["timeseries/E_K"][()]))


def test_read_only_output_folder_fails_at_once(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(RAW))
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        folder = ro
        try:  # root ignores permission bits: fall back on a folder nobody may create files in
            (ro / "probe").touch()
            (ro / "probe").unlink()
            folder = "/sys"
        except OSError:
            pass
        t0 = time.time()
        r = subprocess.run(_cmd(case, os.path.join(folder, "out.h5")), capture_output=True,
                           text=True, timeout=120, env=_env())
        assert r.returncode == 2
        assert "not writable" in r.stderr and r.stderr.count("\n") == 1
        assert time.time() - t0 < 30
        assert not os.path.exists(os.path.join(folder, "out.h5.partial"))
    finally:
        ro.chmod(0o755)


def test_a_time_step_far_too_large_is_caught_by_the_energy_budget(tmp_path):
    """cfl = 3 keeps positions and densities finite, but the integrated powers run away: the run
    must stop (exit 3) instead of completing with a meaningless energy budget."""
    raw = make_raw(resolution=4, duration_periods=3, model={"cfl": 3.0},
                   forcing={"amplitude": 0.004, "ramp_periods": 0.5})
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "big_dt.h5"
    r = subprocess.run(_cmd(case, out), capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 3, r.stderr
    assert "energy budget broken" in r.stderr and "step" in r.stderr and "particle" in r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "failed" and "energy budget" in f.attrs["reason"]
