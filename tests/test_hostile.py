"""What a hostile but ordinary user tried: commands that would write over a run, YAML
alias bombs, memory limits other than MemAvailable, huge motion tables, I/O-error statuses,
partial files read back, the Python API's arguments.  Tiny cases through the command line and
the API; each test asserts what must hold on disk."""
import os
import resource
import subprocess
import sys
import time
import warnings

import h5py
import numpy as np
import pytest
import yaml
from conftest import make_raw, quiet_env, run_tiny

HERE = os.path.dirname(os.path.abspath(__file__))
RAW = make_raw(resolution=4, duration_periods=0.5, forcing={"amplitude": 0.004, "ramp_periods": 1},
               output={"sample_every_periods": 0.05, "snapshot_every_periods": 0.25})


def _cli(*args, env=None, preexec_fn=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env or quiet_env(), preexec_fn=preexec_fn)


def _one_error_line(r, code=2):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("sph-slosh: error")]
    assert r.returncode == code, r.stderr[-2000:]
    assert len(errors) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    return errors[0]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    return run_tiny(RAW, tmp_path_factory.mktemp("hostile"))


def _digest(path):
    import hashlib
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


# --- 1. no command writes over a file it did not create, never over its input -------------------

def test_export_never_writes_over_its_run_file(run_file, tmp_path):
    before = _digest(run_file)
    for extra in ((), ("--overwrite",)):
        r = _cli("export", run_file, "--csv", run_file, *extra)
        assert "sph-slosh: error" in _one_error_line(r)
    assert _digest(run_file) == before
    with h5py.File(run_file, "r") as f:
        assert f.attrs["status"] == "complete"


def test_export_and_animate_refuse_an_existing_file_unless_told(run_file, tmp_path):
    other = tmp_path / "other.csv"
    other.write_text("someone else's table\n")
    r = _cli("export", run_file, "--csv", other)
    assert "exists already" in _one_error_line(r) and "--overwrite" in r.stderr
    assert other.read_text() == "someone else's table\n"
    r = _cli("export", run_file, "--csv", other, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert other.read_text().startswith("t [s]")
    assert sorted(os.listdir(tmp_path)) == ["other.csv"]  # no temporary file left behind
    gif = tmp_path / "a.gif"
    gif.write_bytes(b"not mine")
    r = _cli("animate", run_file, "-o", gif)
    assert "exists already" in _one_error_line(r)
    assert gif.read_bytes() == b"not mine"
    r = _cli("export", run_file, "--csv", tmp_path / "x.h5")  # a run file's name: refused
    assert ".csv" in _one_error_line(r) and not (tmp_path / "x.h5").exists()


def test_a_failed_export_leaves_no_partial_csv(run_file, tmp_path, monkeypatch):
    from solver.post import export as ex
    out = tmp_path / "x.csv"

    def boom(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(ex.csv, "writer", boom)
    with pytest.raises(OSError):
        ex.export(str(run_file), str(out))
    assert os.listdir(tmp_path) == []


# --- 2. YAML input is bounded ------------------------------------------------------------------

def _bomb(levels=9, width=9):
    text, prev = 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n', "a0"
    for i in range(1, levels):
        text += f"a{i}: &a{i} [" + ", ".join([f"*{prev}"] * width) + "]\n"
        prev = f"a{i}"
    return text, prev


@pytest.mark.parametrize("where", ["before", "snapshot_times", "name"])
def test_an_alias_bomb_is_refused_at_once_in_one_short_line(tmp_path, where):
    text, last = _bomb()
    raw = yaml.safe_dump(make_raw())
    if where == "before":
        case = text + raw
    elif where == "snapshot_times":
        case = text + raw + f"output: {{snapshot_times: *{last}}}\n"
    else:
        case = text + raw.replace("liquid: water", f"liquid: water\nname: *{last}")
    (tmp_path / "case.yaml").write_text(case)
    t0 = time.time()
    r = _cli("info", tmp_path / "case.yaml")
    line = _one_error_line(r)
    assert time.time() - t0 < 30
    assert "expands to more than" in line and len(line) < 300


def test_a_recursive_alias_a_deep_nesting_and_a_long_value_give_short_lines(tmp_path):
    from solver.util.textfile import MESSAGE_MAX
    for name, text in (("rec", "a: &a [1, *a]\n"), ("deep", "a: " + "[" * 3000 + "]" * 3000 + "\n")):
        (tmp_path / f"{name}.yaml").write_text(text + yaml.safe_dump(make_raw()))
        line = _one_error_line(_cli("info", tmp_path / f"{name}.yaml"))
        assert "recursive" in line or "nested too deeply" in line
    text, last = _bomb(levels=3, width=30)  # under the cap: 27,000 values as the name
    (tmp_path / "long.yaml").write_text(text + yaml.safe_dump(make_raw()) + f"name: *{last}\n")
    line = _one_error_line(_cli("info", tmp_path / "long.yaml"))
    assert "name" in line and len(line) <= MESSAGE_MAX + 40


def test_a_bomb_in_a_set_override_is_refused():
    from solver.case import CaseError, set_by_path
    with pytest.raises(CaseError, match="expands to more than"):
        set_by_path({}, _flow_bomb())


def _flow_bomb():
    # one flow-style document: nested anchors, each level 10 aliases of the one below
    parts = ["&l0 [0,1,2,3,4,5,6,7,8,9]"]
    for i in range(1, 7):
        parts.append(f"&l{i} [" + ",".join([f"*l{i - 1}"] * 10) + "]")
    return "output.snapshot_times=[" + ", ".join(parts) + "]"


# --- 3. memory limits other than MemAvailable --------------------------------------------------

def _limit_address_space(mb):
    def f():
        resource.setrlimit(resource.RLIMIT_AS, (mb * 2**20, resource.RLIM_INFINITY))
    return f


def test_an_address_space_limit_refuses_a_large_case_in_one_line(tmp_path):
    case = tmp_path / "big.yaml"
    case.write_text(yaml.safe_dump(make_raw(tank={"length": 0.5901, "width": 0.5901,
                                                  "height": 0.6}, fill_height=0.2998,
                                            resolution=55)))
    for extra in ((), ("--max-memory", "10T")):
        r = _cli("run", case, "-o", tmp_path / "big.h5", "--threads", "1", *extra,
                 preexec_fn=_limit_address_space(2500))
        line = _one_error_line(r)
        assert "RLIMIT_AS" in line and "memory" in line
    assert sorted(os.listdir(tmp_path)) == ["big.yaml"]
    r = _cli("info", case, preexec_fn=_limit_address_space(2500))
    assert r.returncode == 0 and "RLIMIT_AS" in r.stdout and "would refuse" in r.stdout


OUT_OF_MEMORY = """
import sys
import solver.sph.integrate as integrate
from solver.cli import main
real, calls = integrate.Solver.rates, [0]

def rates(self, *a, **k):
    calls[0] += 1
    if calls[0] == 400 and not self.settling:
        raise MemoryError("Unable to allocate 4.00 GiB for an array")
    return real(self, *a, **k)

integrate.Solver.rates = rates
sys.exit(main(["run", sys.argv[1], "-o", sys.argv[2], "--threads", "1", "--quiet"]))
"""


def test_a_memory_error_in_the_run_is_exit_2_in_one_line_and_keeps_the_checkpoint(tmp_path):
    case = tmp_path / "case.yaml"
    raw = dict(RAW, duration_periods=2)
    raw["output"] = dict(RAW["output"], checkpoint_every_periods=0.25)
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run.h5"
    r = subprocess.run([sys.executable, "-c", OUT_OF_MEMORY, str(case), str(out)],
                       capture_output=True, text=True, timeout=600, env=quiet_env())
    line = _one_error_line(r)
    assert "out of memory" in line and "MB" in line and "checkpoint" in line
    assert os.path.exists(str(out) + ".ckpt") and not out.exists()
    with h5py.File(str(out) + ".partial", "r") as f:
        assert f.attrs["status"] == "interrupted" and "MemoryError" in f.attrs["reason"]


# --- 4. motion tables are read within bounded memory -------------------------------------------

def test_a_motion_table_over_the_row_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    from solver.case import CaseError, resolve
    from solver.physics import motion
    monkeypatch.setattr(motion, "TABLE_ROWS_MAX", 1000)
    t = np.arange(2000) * 1e-3
    np.savetxt(tmp_path / "m.csv", np.column_stack([t, 1e-3 * np.sin(t)]), delimiter=",",
               header="t,x", comments="")
    raw = make_raw(duration_periods=0.5, forcing={"period": 1.0}, motion={"file": str(tmp_path / "m.csv")})
    with pytest.raises(CaseError, match="more than 1,000 rows"):
        resolve(raw)


def test_the_memory_estimate_counts_the_motion_table(tmp_path):
    from solver.case import resolve
    from solver.runtime.cost import memory_mb
    est = []
    for n in (20, 200_000):
        t = np.linspace(0.0, 2.0, n)
        path = tmp_path / f"m{n}.csv"
        np.savetxt(path, np.column_stack([t, 1e-3 * np.sin(t), 1e-3 * np.cos(t)]), delimiter=",",
                   header="t,x,y", comments="")
        est.append(memory_mb(resolve(make_raw(duration_periods=0.5, forcing={"period": 1.0},
                                              motion={"file": str(path)}))))
    assert est[1] - est[0] > 200_000 * 3 * 8 / 1e6  # at least the table itself


# --- 7, 8. statuses after a stop, partial files read back --------------------------------------

FILL_DISK = """
import os, sys
import solver.runtime.storage as storage
from solver.cli import main
out = sys.argv[2]
real = os.statvfs

class Full:
    def __init__(self, st, free):
        self.f_frsize, self.f_bavail = st.f_frsize, free // st.f_frsize

def statvfs(folder):
    st = real(folder)
    return Full(st, 100_000) if os.path.exists(out + ".ckpt") else st

storage.os.statvfs = statvfs
sys.exit(main(["run", sys.argv[1], "-o", out, "--threads", "1", "--quiet"]))
"""


def test_an_io_error_leaves_the_partial_file_interrupted_with_its_reason(tmp_path):
    """The room check refuses the write (100 kB "free" after the first checkpoint, more than the
    closing write needs): the partial file is closed whole with status interrupted."""
    case = tmp_path / "case.yaml"
    raw = dict(RAW, duration_periods=2)
    raw["output"] = dict(RAW["output"], checkpoint_every_periods=0.25)
    case.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run.h5"
    r = subprocess.run([sys.executable, "-c", FILL_DISK, str(case), str(out)], capture_output=True,
                       text=True, timeout=600, env=quiet_env())
    assert "No space left" in _one_error_line(r, 4)
    with h5py.File(str(out) + ".partial", "r") as f:
        assert f.attrs["status"] == "interrupted" and "No space left" in f.attrs["reason"]


def _partial_copy(run_file, tmp_path, status="running"):
    import shutil
    p = tmp_path / "partial.h5"
    shutil.copy(run_file, p)
    with h5py.File(p, "r+") as f:
        f.attrs["status"] = status
    return p


def test_export_animate_and_load_say_a_file_is_partial(run_file, tmp_path):
    import solver
    p = _partial_copy(run_file, tmp_path)
    r = _cli("export", p, "--csv", tmp_path / "p.csv")
    assert r.returncode == 0 and "partial run (status running" in r.stderr and "T)" in r.stderr
    r = _cli("export", p, "--csv", tmp_path / "q.csv", "--complete-only")
    assert "refused" in _one_error_line(r) and not (tmp_path / "q.csv").exists()
    r = _cli("animate", p, "-o", tmp_path / "p.gif", "--complete-only")
    assert "partial run" in _one_error_line(r) and not (tmp_path / "p.gif").exists()
    with pytest.warns(solver.PartialRunWarning, match="partial run"):
        res = solver.load(p)
    assert res.attrs["status"] == "running"
    with pytest.raises(solver.RunFileError, match="partial run"):
        solver.load(p, complete_only=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solver.load(run_file)  # a complete run: no warning


# --- 9. the Python API's arguments ---------------------------------------------------------------

@pytest.mark.parametrize("kwargs, expect", [
    ({"threads": "2"}, "threads"), ({"threads": 0}, "threads"), ({"output": 5}, "output"),
    ({"backend": "gpu"}, "backend"), ({"overrides": 5}, "overrides"),
    ({"overrides": "resolution=-1"}, "resolution"), ({"progress": "yes"}, "progress"),
    ({"max_memory": [1]}, "max_memory"), ({"overrides": ["resolution"]}, "overrides"),
])
def test_the_api_refuses_a_bad_argument_with_a_case_error_naming_it(kwargs, expect, tmp_path):
    import solver
    with pytest.raises(solver.CaseError, match=expect):
        solver.run(make_raw(duration_periods=0.01), **kwargs)
    assert os.listdir(tmp_path) == []


def test_load_says_what_a_file_is_when_it_is_not_a_run(run_file, tmp_path):
    import solver
    with pytest.raises(solver.RunFileError, match="not found"):
        solver.load(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(solver.RunFileError, match="not a readable HDF5"):
        solver.load(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = [1.0]
    with pytest.raises(solver.RunFileError, match="not an sph-slosh output"):
        solver.load(tmp_path / "other.h5")
    with h5py.File(tmp_path / "ck.h5", "w") as f:  # the layout of a checkpoint
        f.attrs["case_hash"] = "0" * 64
        f["pos"] = np.zeros((2, 3))
    with pytest.raises(solver.RunFileError, match="checkpoint"):
        solver.load(tmp_path / "ck.h5")
