"""After a run: the animation, the CSV export, the Python interface (docs/api.md) and the CUDA
simulator's settings."""
import csv
import os
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml
from conftest import make_raw

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _env(**extra):
    return dict(os.environ, OMP_WAIT_POLICY="passive", **extra)


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], capture_output=True,
                          text=True, timeout=600, env=env or _env())


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("after")
    raw = make_raw(resolution=4, duration_periods=2, forcing={"amplitude": 0.004, "ramp_periods": 0.5},
                   output={"snapshot_every_periods": 0.25, "sample_every_periods": 0.05,
                           "probes": [{"name": "wall", "type": "elevation", "x": 0.0, "y": 0.15},
                                      {"name": "floor", "type": "pressure",
                                       "position": [0.2, 0.15, 0.0]}]})
    case = d / "case.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = d / "run.h5"
    r = _cli("run", case, "-o", out, "--threads", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    return out


def test_animate_writes_one_frame_per_snapshot(run_file, tmp_path):
    from PIL import Image
    gif = tmp_path / "run.gif"
    r = _cli("animate", run_file, "-o", gif, "--fps", "5")
    assert r.returncode == 0, r.stderr
    with h5py.File(run_file, "r") as f:
        n = len(f["snapshots"])
    assert n == 9 and f"{n} frames" in r.stdout
    im = Image.open(gif)
    assert im.n_frames == n
    assert im.info["duration"] == pytest.approx(200, abs=20)  # 5 frames per second
    frames = []
    for k in (0, n - 1):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert np.abs(frames[0] - frames[1]).mean() > 0.5  # the picture changes with time


def test_one_colour_scale_for_the_whole_run(run_file):
    """The colour limit is the largest elevation of any frame (not of each frame)."""
    from solver.post.animate import read_frames
    from solver.sph.surface import case_height_field
    case, snaps, _ = read_frames(run_file)
    per_frame = [np.nanmax(np.abs(case_height_field(p, case)[2] - case["depth"])) for _, p in snaps]
    assert max(per_frame) > 1.5 * min(per_frame)  # the frames differ: one scale matters here


@pytest.mark.parametrize("args,expect", [
    (["-o", "x.png"], "allowed: a file name ending in .gif or .mp4"),
    (["-o", "x.gif", "--fps", "0"], "--fps"),
])
def test_animate_bad_options_are_one_line(run_file, tmp_path, args, expect):
    r = _cli("animate", run_file, *[a if a != "x.gif" and a != "x.png" else tmp_path / a
                                     for a in args])
    assert r.returncode == 2 and expect in r.stderr and r.stderr.count("\n") == 1


def test_animate_a_run_without_snapshots_is_refused(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(resolution=4, duration_periods=0.2,
                                            output={"snapshot_every_periods": None})))
    out = tmp_path / "r.h5"
    assert _cli("run", case, "-o", out, "--threads", "1", "--quiet").returncode == 0
    with h5py.File(out, "r+") as f:  # (the final state is always a snapshot: drop it)
        del f["snapshots"]
    r = _cli("animate", out, "-o", tmp_path / "r.gif")
    assert r.returncode == 2 and "no snapshots" in r.stderr
    assert not (tmp_path / "r.gif").exists()


def test_export_csv_has_every_series_with_its_unit(run_file, tmp_path):
    out = tmp_path / "run.csv"
    r = _cli("export", run_file, "--csv", out, "--probes")
    assert r.returncode == 0, r.stderr
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    with h5py.File(run_file, "r") as f:
        ts = {k: f["timeseries"][k][()] for k in f["timeseries"]}
        probes = {k: f["probes"][k][()] for k in f["probes"]}
    assert header[0] == "t [s]" and len(header) == len(ts) + len(probes)
    names = [re.fullmatch(r"(.+) \[(.+)\]", h).groups() for h in header]
    assert all(u != "?" for _, u in names), [n for n in names if n[1] == "?"]
    units = dict(names)
    assert units["E_K"] == "J" and units["P_V"] == "W" and units["F_x"] == "N"
    assert units["probe:wall"] == "m" and units["probe:floor"] == "Pa"
    assert len(body) == len(ts["t"])
    for col, (name, _) in enumerate(names):
        ref = probes[name[6:]] if name.startswith("probe:") else ts[name]
        got = np.array([float(r[col]) if r[col] else np.nan for r in body])
        assert np.array_equal(got, ref, equal_nan=True), name  # exact round trip


def test_export_a_folder_of_runs(run_file, tmp_path):
    folder = tmp_path / "csv"
    r = _cli("export", run_file.parent, "--csv", folder)
    assert r.returncode == 0, r.stderr
    assert (folder / "run.csv").exists()
    r = _cli("export", tmp_path / "missing.h5", "--csv", tmp_path / "x.csv")
    assert r.returncode == 2 and "not found" in r.stderr


def test_the_example_of_docs_api_runs_as_written(tmp_path, monkeypatch, capsys):
    text = open(os.path.join(REPO, "docs", "api.md"), encoding="utf-8").read()
    (code,) = re.findall(r"```python\n(.*?)```", text, re.S)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/api.md", "exec"), {})
    printed = capsys.readouterr().out
    assert printed.startswith("complete ")
    assert "snapshots" in printed
    assert os.listdir(tmp_path) == []  # the first run wrote nothing


def test_run_and_load_agree(tmp_path):
    import solver
    raw = make_raw(resolution=4, duration_periods=0.5)
    mem = solver.run(raw, threads=1)
    out = tmp_path / "a.h5"
    disk = solver.run(raw, output=out, threads=1)
    assert out.exists() and disk.path == str(out)
    assert set(mem.series) == set(disk.series)
    for k in mem.series:  # the same computation (file or not)
        assert np.array_equal(mem.series[k], disk.series[k]), k
    assert disk.attrs["status"] == "complete" and disk.case["resolution"] == 4
    with pytest.raises(solver.CaseError, match="resolution"):
        solver.run(dict(raw, resolution=-1))
    with pytest.raises(solver.CaseError, match="exists already"):
        solver.run(raw, output=out, threads=1)


def test_the_cuda_simulator_without_disable_jit_says_what_to_set(tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(resolution=4, duration_periods=0.1)))
    env = _env(NUMBA_ENABLE_CUDASIM="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    r = _cli("run", case, "-o", tmp_path / "o.h5", "--backend", "cuda", env=env)
    if "cannot be imported" in r.stderr:
        pytest.skip("numba.cuda is not installed")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "NUMBA_DISABLE_JIT=1" in r.stderr and "Traceback" not in r.stderr
    assert os.listdir(tmp_path) == ["case.yaml"]
