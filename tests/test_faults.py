"""Faults that must not corrupt a result: two writers, a full disk or a file-size limit, a damaged
checkpoint or partial file, memory the machine does not have, files that are not case files,
signals.  Every test runs tiny cases through the command line (docs/output.md, "Reliability").

Resumed runs are compared BITWISE with an uninterrupted run of the same command (see
test_resilience.py for why that holds).
"""
import os
import resource
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml
from conftest import assert_same_outputs, make_raw, quiet_env, run_cmd

RAW = make_raw(resolution=4, duration_periods=3, forcing={"amplitude": 0.004, "ramp_periods": 1},
               output={"sample_every_periods": 0.05, "snapshot_every_periods": 0.25,
                       "checkpoint_every_seconds": 0.3})


_cmd, _env = run_cmd, quiet_env


def _run(case, out, *extra, preexec_fn=None, timeout=600):
    return subprocess.run(_cmd(case, out, *extra), capture_output=True, text=True, timeout=timeout,
                          env=_env(), preexec_fn=preexec_fn)


def _errors(stderr):
    return [ln for ln in stderr.splitlines() if ln.startswith("sph-slosh: error")]


def _wait_for(path, timeout=120, proc=None):
    t0 = time.time()
    while not os.path.exists(path):
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the run ended before {path} appeared")
        if time.time() - t0 > timeout:
            raise AssertionError(f"{path} never appeared")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("faults")
    case = d / "case.yaml"
    case.write_text(yaml.safe_dump(RAW))
    warm = d / "warm.yaml"  # load every kernel from the cache once (test_resilience.py)
    warm.write_text(yaml.safe_dump(dict(RAW, duration_periods=0.1)))
    assert _run(warm, d / "warm.h5").returncode == 0
    out = d / "ref.h5"
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    return case, out


def _stop_with(case, out, sig=signal.SIGTERM, after=0.5):
    """Start a run, let it checkpoint, stop it with ``sig``; returns its stderr and exit code."""
    p = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    _wait_for(str(out) + ".ckpt", proc=p)
    time.sleep(after)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


# -- one writer per output ---------------------------------------------------------------------
def test_a_second_run_on_the_same_output_is_refused_and_the_first_completes(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "same.h5"
    first = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    _wait_for(str(out) + ".partial", proc=first)
    second = _run(case, out)
    assert second.returncode == 2
    (err,) = _errors(second.stderr)
    assert f"pid {first.pid}" in err and "another run is writing it" in err
    second_overwrite = _run(case, out, "--overwrite", "--restart")  # no option breaks the lock
    assert second_overwrite.returncode == 2 and f"pid {first.pid}" in second_overwrite.stderr
    _, ferr = first.communicate(timeout=600)
    assert first.returncode == 0, ferr
    assert_same_outputs(out, ref)
    assert not os.path.exists(str(out) + ".lock")


def test_the_lock_of_a_killed_run_is_stale(tmp_path):
    """A lock whose holder died (kill -9) is taken by the next run; a live holder is named."""
    from solver.runtime.runlock import LockHeld, OutputLock
    out = str(tmp_path / "x.h5")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; sys.path.insert(0, sys.argv[1]); from solver.runtime.runlock import OutputLock;"
        " l = OutputLock(sys.argv[2]).acquire(); print('held', flush=True); time.sleep(60)"),
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))), out],
        stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(LockHeld, match=f"pid {holder.pid} on host"):
        OutputLock(out).acquire()
    holder.kill()
    holder.wait()
    assert os.path.exists(out + ".lock")  # left behind by kill -9 ...
    lock = OutputLock(out).acquire()  # ... and stale
    lock.release()
    assert not os.path.exists(out + ".lock")


# -- I/O failures while writing ----------------------------------------------------------------
def _limit_file_size(nbytes):
    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return set_limit


def _assert_one_line_io_error(r, out):
    assert r.returncode == 4, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr
    (err,) = _errors(r.stderr)
    assert str(out) in err
    ckpt = str(out) + ".ckpt"
    if "is kept" in err:  # the message says what is true
        assert os.path.exists(ckpt)
    else:
        assert "no checkpoint yet" in err and not os.path.exists(ckpt)
    return err


def test_a_file_size_limit_is_exit_4_and_the_same_command_resumes(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "run.h5"
    size = os.path.getsize(ref)
    r = _run(case, out, preexec_fn=_limit_file_size(size // 2))
    err = _assert_one_line_io_error(r, out)
    assert "File too large" in err and "ulimit" in err
    with h5py.File(str(out) + ".partial", "r") as f:  # the partial file is whole
        assert f.attrs["status"] in ("running", "interrupted") and "snapshots" in f
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    assert "resuming from the checkpoint" in r.stderr
    assert_same_outputs(out, ref)
    with h5py.File(out, "r") as f:
        assert "snapshots_missing" not in f.attrs  # nothing was lost


def test_a_limit_below_the_first_checkpoint_says_there_is_none(reference, tmp_path):
    case, _ = reference
    out = tmp_path / "run.h5"
    r = _run(case, out, preexec_fn=_limit_file_size(60_000))
    _assert_one_line_io_error(r, out)
    r = _run(case, out)
    assert r.returncode == 0, r.stderr


FILL_DISK = """
import os, sys
import solver.runtime.storage as storage
from solver.cli import main
out = sys.argv[2]
real = os.statvfs

class Full:
    def __init__(self, st):
        self.f_frsize, self.f_bavail = st.f_frsize, 100_000 // st.f_frsize

def statvfs(folder):
    st = real(folder)
    return Full(st) if os.path.exists(out + ".ckpt") else st

storage.os.statvfs = statvfs
sys.exit(main(["run", sys.argv[1], "-o", out, "--threads", "1", "--quiet"]))
"""


def test_a_disk_that_fills_during_the_run_is_exit_4_and_resumes(reference, tmp_path):
    """The free space as the room check sees it drops to 100 kB after the first checkpoint (the
    check is what stands between HDF5 and a crash on a full disk); the run stops with exit 4 and
    the same command completes, bitwise as the uninterrupted run."""
    case, ref = reference
    out = tmp_path / "run.h5"
    r = subprocess.run([sys.executable, "-c", FILL_DISK, str(case), str(out)], capture_output=True,
                       text=True, timeout=600, env=_env())
    assert "No space left on device" in _assert_one_line_io_error(r, out)
    assert not out.exists()
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    assert_same_outputs(out, ref)


def test_a_small_filesystem_that_fills_up(reference, tmp_path):
    """A real 8 MB tmpfs filled by another process while the run goes (needs mount rights)."""
    case, ref = reference
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        shutil.copy(case, mnt / "case.yaml")
        out = mnt / "run.h5"
        p = subprocess.Popen(_cmd(mnt / "case.yaml", out), stderr=subprocess.PIPE, text=True,
                             env=_env())
        _wait_for(str(out) + ".ckpt", proc=p)
        fd = os.open(mnt / "filler", os.O_CREAT | os.O_WRONLY)
        os.posix_fallocate(fd, 0, shutil.disk_usage(mnt).free - 200_000)
        os.close(fd)
        _, err = p.communicate(timeout=600)
        r = subprocess.CompletedProcess(p.args, p.returncode, "", err)
        assert "No space left on device" in _assert_one_line_io_error(r, out)
        os.remove(mnt / "filler")
        r = _run(mnt / "case.yaml", out)
        assert r.returncode == 0, r.stderr
        assert_same_outputs(out, ref)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


# -- damaged checkpoints and partial files -----------------------------------------------------
def test_a_truncated_checkpoint_is_set_aside_and_the_previous_one_used(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "run.h5"
    rc, _ = _stop_with(case, out, after=1.0)
    assert rc == 128 + signal.SIGTERM
    ckpt = str(out) + ".ckpt"
    assert os.path.exists(ckpt + ".prev")
    with open(ckpt, "r+b") as fh:
        fh.truncate(4000)
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "damaged" in ln]
    assert len(warn) == 1 and "previous checkpoint" in warn[0]
    assert os.path.exists(ckpt + ".damaged")
    assert not os.path.exists(ckpt) and not os.path.exists(ckpt + ".prev")
    assert_same_outputs(out, ref)


@pytest.mark.parametrize("damage", ["dataset", "value"])
def test_a_checkpoint_that_fails_its_checks_restarts_from_the_start(reference, tmp_path, damage):
    """A missing dataset or a changed value (the checksum) in the only checkpoint: moved aside,
    the run starts again from t = 0 and completes as an uninterrupted run."""
    case, ref = reference
    out = tmp_path / "run.h5"
    rc, _ = _stop_with(case, out, after=0.0)
    assert rc == 128 + signal.SIGTERM
    ckpt = str(out) + ".ckpt"
    if os.path.exists(ckpt + ".prev"):
        os.remove(ckpt + ".prev")
    with h5py.File(ckpt, "r+") as f:
        if damage == "dataset":
            del f["vel"]
        else:
            f["pos"][0, 0] += 1e-3
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    (warn,) = [ln for ln in r.stderr.splitlines() if "damaged" in ln]
    assert ("lacks vel" if damage == "dataset" else "checksum mismatch") in warn
    assert "t = 0" in warn
    assert_same_outputs(out, ref)


def test_snapshots_lost_with_a_damaged_partial_file_are_recorded(reference, tmp_path):
    case, _ = reference
    out = tmp_path / "run.h5"
    rc, _ = _stop_with(case, out, after=1.0)
    assert rc == 128 + signal.SIGTERM
    with open(str(out) + ".partial", "r+b") as fh:
        fh.truncate(2000)
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    assert "recorded in the output as snapshots_missing" in r.stderr
    with h5py.File(out, "r") as f:
        n = int(f.attrs["snapshots_missing"])
        t = f.attrs["snapshots_missing_t"]
        assert n == len(t) > 0 and f.attrs["status"] == "complete"
        have = sorted(float(f["snapshots"][k].attrs["t"]) for k in f["snapshots"])
        assert not set(np.round(t, 9)) & set(np.round(have, 9))
        assert len(f["timeseries/t"]) == len(set(np.round(f["timeseries/t"][()], 9)))


# -- memory and sizes --------------------------------------------------------------------------
def _child_peak_mb():
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


@pytest.mark.parametrize("over", [
    {"resolution": 300},
    {"tank": {"length": 1.0e6, "width": 0.3, "height": 0.3}},
])
def test_info_estimates_memory_without_allocating_and_run_refuses(tmp_path, over):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(**over)))
    r = subprocess.run([sys.executable, "-m", "solver", "info", str(case)], capture_output=True,
                       text=True, timeout=300, env=_env())
    assert r.returncode == 0, r.stderr
    assert "memory estimate" in r.stdout and "would refuse it" in r.stdout
    assert _child_peak_mb() < 1500  # (the lattice of these cases alone is tens of GB)
    out = tmp_path / "out.h5"
    r = _run(case, out)
    assert r.returncode == 2
    (err,) = _errors(r.stderr)
    assert "memory" in err and "MB" in err and "--max-memory" in err
    assert os.listdir(tmp_path) == ["case.yaml"]


def test_a_kernel_that_reaches_no_neighbour_is_refused(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(model={"kernel_support": 0.01})))
    for cmd in (["info", str(case)], ["run", str(case), "-o", str(tmp_path / "o.h5")]):
        r = subprocess.run([sys.executable, "-m", "solver", *cmd], capture_output=True, text=True,
                           timeout=120, env=_env())
        assert r.returncode == 2 and r.stderr.count("\n") == 1
        assert "model.kernel_support" in r.stderr and "1.5" in r.stderr
    assert os.listdir(tmp_path) == ["case.yaml"]


def test_max_memory_overrides_the_machine(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(resolution=4, duration_periods=0.1)))
    r = _run(case, tmp_path / "a.h5", "--max-memory", "50M")
    assert r.returncode == 2 and "allowed by --max-memory" in r.stderr
    r = _run(case, tmp_path / "a.h5", "--max-memory", "lots")
    assert r.returncode == 2 and "--max-memory: got 'lots'" in r.stderr
    r = _run(case, tmp_path / "a.h5", "--max-memory", "4G")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("key,value", [("snapshot_every_periods", 1e-9),
                                       ("sample_every_periods", 1e-9)])
def test_absurd_output_counts_are_refused_in_one_line(tmp_path, key, value):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(output={key: value})))
    for cmd in (["info", str(case)], ["run", str(case), "-o", str(tmp_path / "o.h5")]):
        r = subprocess.run([sys.executable, "-m", "solver", *cmd], capture_output=True, text=True,
                           timeout=300, env=_env())
        assert r.returncode in ((0, 2) if cmd[0] == "info" else (2,)), r.stderr
        assert "Traceback" not in r.stderr
        if r.returncode == 2:
            (err,) = _errors(r.stderr)
            assert key in err or "memory" in err or "MB free" in err
    assert _child_peak_mb() < 1500
    assert os.listdir(tmp_path) == ["case.yaml"]


# -- files that are not case files -------------------------------------------------------------
CASE_TEXT = yaml.safe_dump(make_raw(duration_periods=0.1))


@pytest.mark.parametrize("content,expect", [
    (CASE_TEXT + "resolution: 40\n", "'resolution' appears twice"),
    (CASE_TEXT + "tank: {length: 1, width: 1, height: 1}\n", "'tank' appears twice"),
    (CASE_TEXT.replace("length: 0.4", "length: 0.4\n  length: 0.5"), "'length' appears twice"),
    (b"\x89HDF\r\n\x1a\n\x00\x00\x00binary", "binary content"),
    (CASE_TEXT.encode("utf-16"), "not UTF-8"),
    (CASE_TEXT.encode("utf-8").replace(b"water", b"w\xe4ter"), "not UTF-8"),
    (CASE_TEXT + "name: [1, 2]\n", "case key 'name'"),
    (CASE_TEXT + "name: ''\n", "case key 'name'"),
    (CASE_TEXT + "name: ../../etc/x\n", "case key 'name'"),
    (CASE_TEXT + "name: ..\n", "case key 'name'"),
])
def test_what_is_not_a_case_file_is_one_line_exit_2(tmp_path, content, expect):
    case = tmp_path / "case.yaml"
    case.write_bytes(content if isinstance(content, bytes) else content.encode())
    for cmd in (["info", str(case)], ["run", str(case), "-o", str(tmp_path / "o.h5")]):
        r = subprocess.run([sys.executable, "-m", "solver", *cmd], capture_output=True, text=True,
                           timeout=120, env=_env())
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and expect in r.stderr, r.stderr
    assert os.listdir(tmp_path) == ["case.yaml"]


def test_a_folder_or_a_binary_motion_table_is_one_line_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "solver", "info", str(tmp_path)], capture_output=True,
                       text=True, timeout=120, env=_env())
    assert r.returncode == 2 and "is a folder" in r.stderr and r.stderr.count("\n") == 1
    (tmp_path / "m.csv").write_bytes(b"t,x\n0,0\n\x00\xff\xfe\x00garbage\n")
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(motion={"file": "m.csv"})))
    r = subprocess.run([sys.executable, "-m", "solver", "info", str(case)], capture_output=True,
                       text=True, timeout=120, env=_env())
    assert r.returncode == 2 and "binary content" in r.stderr and "motion table" in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1


# -- signals -----------------------------------------------------------------------------------
def test_sighup_checkpoints_like_sigterm_and_resumes(reference, tmp_path):
    case, ref = reference
    out = tmp_path / "run.h5"
    rc, err = _stop_with(case, out, sig=signal.SIGHUP)
    assert rc == 128 + signal.SIGHUP
    assert "signal 1 received" in err and "checkpoint written" in err
    r = _run(case, out)
    assert r.returncode == 0, r.stderr
    assert_same_outputs(out, ref)


def test_a_signal_is_acknowledged_at_once_and_a_second_one_exits(reference, tmp_path):
    """Ctrl-C during the start (kernels loading or compiling): a message at once; a second
    Ctrl-C exits at once with 130, and the message does not claim a checkpoint."""
    case, _ = reference
    out = tmp_path / "run.h5"
    p = subprocess.Popen(_cmd(case, out), stderr=subprocess.PIPE, text=True, env=_env())
    line = p.stderr.readline()  # the header: the handlers are installed
    assert case.name.split(".")[0] in line or "fluid particles" in line
    p.send_signal(signal.SIGINT)
    ack = p.stderr.readline()
    assert "signal 2 received: stopping" in ack
    t0 = time.time()
    p.send_signal(signal.SIGINT)
    rest = p.stderr.read()
    p.wait(timeout=30)
    assert p.returncode == 130 and time.time() - t0 < 5
    assert "second signal" in rest and "without a checkpoint" in rest


def test_interrupted_without_a_checkpoint_says_so():
    from solver.runtime.stop import Interrupted
    assert "no checkpoint written" in str(Interrupted(2, 0.0, 0, checkpoint=False))
    assert "checkpoint written" in str(Interrupted(2, 0.0, 0))


# -- the campaign ------------------------------------------------------------------------------
def test_the_campaign_sets_an_unreadable_run_file_aside(tmp_path, reference):
    from solver.post.runs import RunFileError, read_run, set_aside_damaged_runs
    _, ref = reference
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copy(ref, runs / "good.h5")
    shutil.copy(ref, runs / "cut.h5")
    with open(runs / "cut.h5", "r+b") as fh:
        fh.truncate(os.path.getsize(ref) // 3)
    (runs / "cut.xdmf").write_text("<Xdmf/>")
    with pytest.raises(RunFileError, match="cannot be read"):
        read_run(str(runs / "cut.h5"))
    msgs = set_aside_damaged_runs({str(tmp_path): ({}, ["good", "cut", "absent"])})
    assert len(msgs) == 1 and "cut.h5" in msgs[0] and "redone" in msgs[0]
    assert sorted(os.listdir(runs)) == ["cut.h5.damaged", "cut.xdmf.damaged", "good.h5"]


# -- the threads' wait policy (solver/threads.py) ----------------------------------------------
def test_the_wait_policy_follows_the_idle_cores_and_the_user():
    from solver.runtime.threads import decide
    env = {}
    assert "spin" in decide(2, env, idle=1.9) and "OMP_WAIT_POLICY" not in env
    env = {}
    assert "sleep" in decide(2, env, idle=0.9) and env["OMP_WAIT_POLICY"] == "passive"
    env = {"OMP_WAIT_POLICY": "active"}
    assert "as set in the environment" in decide(2, env, idle=0.0)
    assert env["OMP_WAIT_POLICY"] == "active"
    env = {}
    assert decide(1, env, idle=0.0) == "one thread: no waiting" and env == {}
