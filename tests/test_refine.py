"""Refinement of a running flow (``sph-slosh refine``, case key ``start_from``): the interpolation
is exact where it must be, the refined state holds the parent's mass and momentum exactly, the
refined run continues the parent's series and energy budget, resumes bitwise, and bad parents or
instants are refused in one line.  Tiny cases (a small tank, N = 5 -> 8)."""
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import yaml
from conftest import assert_same_outputs, make_raw, quiet_env, run_tiny

RAW = make_raw(resolution=5, duration_periods=3, forcing={"amplitude": 0.006, "ramp_periods": 1},
               output={"sample_every_periods": 0.05, "snapshot_every_periods": 0.5})


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=quiet_env())


@pytest.fixture(scope="module")
def parent(tmp_path_factory):
    out = run_tiny(RAW, tmp_path_factory.mktemp("refine"), "parent")
    with h5py.File(out, "r") as f:
        period = yaml.safe_load(f.attrs["case_yaml"])["period"]
    return out, period


def _refine(parent, out, at_periods, *extra, end_periods=2.0):
    path, period = parent
    return _cli("refine", path, "--resolution", 8, "--at", at_periods * period, "-o", out,
                "--threads", 1, "--quiet", "--set", f"end_time={end_periods * period}", *extra)


def _stop_after_a_checkpoint(cmd, out):
    """Start ``cmd`` (a run into ``out``), SIGTERM it once it has checkpointed; its exit code."""
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=quiet_env())
    t0 = time.time()
    while not os.path.exists(str(out) + ".ckpt"):
        assert p.poll() is None and time.time() - t0 < 300
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=120)
    return p.returncode


# --- the interpolation and the fill, without a run ---------------------------------------------

def test_mls_is_exact_for_linear_fields_and_the_fill_keeps_the_volume():
    from solver.sph import refine as rf
    dx, n = 0.05, 20
    xs = (np.arange(n) + 0.5) * dx
    X, Y, Z = np.meshgrid(xs, xs, xs[:10], indexing="ij")
    pos = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    vol = np.full(len(pos), dx ** 3)
    box, h = (1.0, 1.0, 1.0), 1.65 * dx
    fine = 1.0 / 30
    cand = rf.candidate_lattice(30, 30, fine, fine, fine, 1.0)
    pts, colour, threshold = rf.fill_liquid(pos, vol, h, box, cand, fine ** 3)
    assert len(pts) == round(vol.sum() / fine ** 3) == 30 * 30 * 15
    assert pts[:, 2].max() < 0.5 < pts[:, 2].max() + fine  # exactly the layers below the surface
    assert 0.3 < threshold < 0.7
    fields = np.column_stack([1.0 + 2.0 * pos[:, 0] - pos[:, 2], 3.0 * pos[:, 1], 0.0 * pos[:, 0]])
    vals, share = rf.interpolate(pts, pos, vol, fields, h, box)
    assert share == 1.0
    assert np.abs(vals[:, 0] - (1.0 + 2.0 * pts[:, 0] - pts[:, 2])).max() < 1e-12
    assert np.abs(vals[:, 1] - 3.0 * pts[:, 1]).max() < 1e-12
    assert np.abs(vals[:, 2]).max() == 0.0


def test_the_refined_state_holds_mass_and_momentum_exactly(parent):
    from solver.case import resolve
    from solver.runtime.parent import read_parent
    from solver.runtime.refine import raw_of_case, refined_state
    path, period = parent
    with h5py.File(path, "r") as f:
        raw = raw_of_case(yaml.safe_load(f.attrs["case_yaml"]))
    raw["resolution"] = 8
    raw["start_from"] = {"run": str(path), "time": 1.5 * period}
    case = resolve(raw)
    par = read_parent(path, 1.5 * period, case)
    state, rep = refined_state(case, par)
    from solver.runtime.refine import parent_masses
    m = parent_masses(par)
    assert abs(state.mass.sum() - m.sum()) <= 1e-12 * m.sum()
    p_c = (m[:, None] * par["vel"]).sum(axis=0)
    assert np.abs((state.mass[:, None] * state.vel).sum(axis=0) - p_c).max() <= 1e-12 * m.sum()
    assert len(state.pos) == rep["refine_n"] and rep["refine_parent_n"] == len(m)
    assert abs(rep["refine_volume_fine"] / rep["refine_volume_coarse"] - 1.0) < 0.01
    assert 0.7 < rep["refine_E_K_fine"] / rep["refine_E_K_coarse"] < 1.1  # smoothed, not made
    assert state.t == par["t"] and state.works["W_NF"] == par["works"]["W_NF"]


def test_the_settled_method_stretches_columns_to_the_coarse_liquids_thickness():
    from solver.sph import refine as rf
    dx, n = 0.05, 20
    xs = (np.arange(n) + 0.5) * dx
    X, Y, Z = np.meshgrid(xs, xs, xs, indexing="ij")
    pos = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    depth = lambda x: 0.5 + 0.2 * (x - 0.5)  # a tilted surface, 0.4 to 0.6  # noqa: E731
    pos = pos[pos[:, 2] < depth(pos[:, 0])]
    vol = np.full(len(pos), dx ** 3)
    box, h = (1.0, 1.0, 1.0), 1.65 * dx
    fine = 1.0 / 30
    cand = rf.candidate_lattice(30, 30, fine, fine, fine, 1.0)
    thick = rf.column_thickness(rf.colour_at(cand, pos, vol, h, box), 30, 30, fine)
    assert abs(thick.sum() * fine ** 2 / vol.sum() - 1.0) < 0.02  # the colour's volume
    col = (np.arange(30) + 0.5) * fine
    coarse_col = np.array([dx * np.sum(xs < depth(x)) for x in col])  # the coarse columns' heights
    inner = slice(3, 27)  # (the coarse columns step every dx; compare away from the side walls)
    assert np.abs(thick[inner, 15] - coarse_col[inner]).max() < dx
    assert np.abs(thick[:, 3:27].std(axis=1)).max() < 1e-3 * thick.mean()  # uniform in y
    # bilinear: exact for a linear field between the outer centres, constant beyond
    g = 2.0 * col[:, None] + 3.0 * col[None, :]
    x, y = np.array([0.2, 0.5, 0.81]), np.array([0.3, 0.7, 0.5])
    assert np.abs(rf.bilinear(g, x, y, fine, fine) - (2 * x + 3 * y)).max() < 1e-12
    assert rf.bilinear(g, np.array([0.0]), np.array([0.0]), fine, fine)[0] == g[0, 0]


def test_the_momentum_correction_follows_the_flow_and_leaves_rest_at_rest():
    from solver.runtime.refine import momentum_corrected
    rng = np.random.default_rng(3)
    vel = rng.normal(size=(500, 3))
    vel[:100, 0] = 0.0  # (particles against an x-wall: no wall-normal velocity)
    mass = rng.uniform(0.5, 1.5, 500)
    P = (mass[:, None] * vel).sum(axis=0) + np.array([3.0, -2.0, 0.5])
    out = momentum_corrected(vel, mass, P)
    assert np.abs((mass[:, None] * out).sum(axis=0) - P).max() < 1e-10
    assert np.all(out[:100, 0] == 0.0)  # a uniform shift would set them moving into the wall
    ratio = (out - vel)[100:] / np.abs(vel[100:])
    assert np.allclose(ratio[:, 0], ratio[0, 0])  # lambda_d |u_d|: one factor per component
    still = momentum_corrected(np.zeros((4, 3)), np.ones(4), [4.0, 0.0, 0.0])  # nothing to follow
    assert np.allclose(still, [[1.0, 0.0, 0.0]] * 4)


def test_the_settled_method_keeps_mass_momentum_and_the_fine_rest_state(parent):
    from solver.case import resolve
    from solver.runtime.parent import read_parent
    from solver.runtime.refine import parent_masses, raw_of_case, refined_state
    from solver.sph.initial import hydrostatic_state
    path, period = parent
    with h5py.File(path, "r") as f:
        raw = raw_of_case(yaml.safe_load(f.attrs["case_yaml"]))
    raw["resolution"] = 8
    raw["start_from"] = {"run": str(path), "time": 1.5 * period, "method": "settled"}
    case = resolve(raw)
    par = read_parent(path, 1.5 * period, case)
    pos_s, _, rho_s, m_s = hydrostatic_state(case)  # (rest states of the fine and coarse cases)
    pc, _, rc, mc = hydrostatic_state(resolve(raw_of_case(par["case"])))
    state, rep = refined_state(case, par, (pos_s, rho_s, m_s), (pc, rc, mc))
    m = parent_masses(par)
    assert len(state.pos) == len(pos_s) and rep["refine_method"] == "settled"
    assert abs(state.mass.sum() - m.sum()) <= 1e-12 * m.sum()
    p_c = (m[:, None] * par["vel"]).sum(axis=0)
    assert np.abs((state.mass[:, None] * state.vel).sum(axis=0) - p_c).max() <= 1e-12 * m.sum()
    assert np.array_equal(state.pos[:, :2], pos_s[:, :2])  # columns only stretched
    assert 0.8 < rep["refine_stretch_min"] <= 1.0 <= rep["refine_stretch_max"] < 1.2
    assert rep["refine_misfit"] < 0.05
    assert abs(rep["refine_volume_fine"] / rep["refine_volume_coarse"] - 1.0) < 0.01
    with pytest.raises(Exception, match="no settled state"):
        refined_state(case, par)


# --- the refined run ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def refined(parent, tmp_path_factory):
    out = tmp_path_factory.mktemp("refined") / "r.h5"
    r = _refine(parent, out, 1.5)
    assert r.returncode == 0, r.stderr
    assert "refined from" in r.stderr
    return out


def test_the_refined_run_continues_the_parents_series_and_budget(parent, refined):
    from solver.runtime.parent import file_sha256
    path, period = parent
    with h5py.File(path, "r") as fp, h5py.File(refined, "r") as fr:
        assert fr.attrs["status"] == "complete"
        assert fr.attrs["parent_sha256"] == file_sha256(path)
        assert fr.attrs["parent_resolution"] == 5
        assert abs(fr.attrs["parent_time"] - 1.5 * period) < 1e-9
        k = int(fr.attrs["parent_samples"])
        tr = fr["timeseries/t"][()]
        assert np.all(np.diff(tr) > 0) and abs(tr[-1] - 2.0 * period) < 1e-9
        for name in ("t", "E_K", "W_NF", "E_diss", "F_x"):  # the parent's samples, bitwise
            assert np.array_equal(fp["timeseries"][name][:k], fr["timeseries"][name][:k]), name
        # the works carry on at the instant: the refined run's first sample is the parent's
        for name in ("W_NF", "E_diss", "E_V", "E_N"):
            assert fr["timeseries"][name][k] == fp["timeseries"][name][k], name
        # the budget closes from t = 0 as well as the parent's does (E_diss against W_NF - dE_M)
        def closure(f):
            ts = f["timeseries"]
            return abs(ts["E_diss_balance"][-1] - ts["E_diss"][-1]) / max(ts["E_diss"][-1], 1e-12)
        assert closure(fr) < max(0.02, 3 * closure(fp))
        first = sorted(fr["snapshots"])[0]
        assert abs(fr["snapshots"][first].attrs["t"] - 1.5 * period) < 1e-9
        assert fr["snapshots"][first]["mass"].shape[0] == fr.attrs["refine_n"]
        assert fr.attrs["refine_mass_fine"] == pytest.approx(fr.attrs["refine_mass_coarse"],
                                                             rel=1e-12)


def test_a_stopped_refined_run_resumes_bitwise(parent, refined, tmp_path):
    path, period = parent
    out = tmp_path / "r.h5"
    cmd = [sys.executable, "-m", "solver", "refine", str(path), "--resolution", "8", "--at",
           str(1.5 * period), "-o", str(out), "--threads", "1", "--quiet", "--set",
           f"end_time={2.0 * period}", "--set", "output.checkpoint_every_seconds=0.3"]
    assert _stop_after_a_checkpoint(cmd, out) == 143
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=quiet_env())
    assert r.returncode == 0 and "resuming from the checkpoint" in r.stderr, r.stderr
    # (the checkpoint cadence is not part of the solution: the same series, bitwise)
    assert_same_outputs(out, refined, attrs=("steps", "parent_sha256", "refine_n"))


# --- what is refused -------------------------------------------------------------------------------

def test_bad_refinements_are_one_line_and_write_nothing(parent, tmp_path):
    path, period = parent
    cases = [
        (("refine", path, "--resolution", 5, "--at", 1.5 * period), "finer than"),
        (("refine", path, "--resolution", 8, "--at", 1.23 * period), "allowed: one of its snapshots"),
        (("refine", path, "--resolution", 8, "--at", 1.5 * period, "--set", "liquid=glycerin"),
         "same tank, liquid"),
        (("refine", path, "--resolution", 8, "--at", 1.5 * period, "--set",
          "tank.width=0.31"), "same tank"),
        (("refine", tmp_path / "missing.h5", "--resolution", 8, "--at", 1.0), "not found"),
    ]
    for args, expect in cases:
        r = _cli(*args, "-o", tmp_path / "x.h5")
        errors = [ln for ln in r.stderr.splitlines() if ln.startswith("sph-slosh: error")]
        assert r.returncode == 2 and len(errors) == 1 and expect in errors[0], r.stderr
        assert "Traceback" not in r.stderr
    assert sorted(os.listdir(tmp_path)) == []
    import shutil
    partial = tmp_path / "partial.h5"
    shutil.copy(path, partial)
    with h5py.File(partial, "r+") as f:
        f.attrs["status"] = "running"
    r = _cli("refine", partial, "--resolution", 8, "--at", 1.5 * period, "-o", tmp_path / "x.h5")
    assert r.returncode == 2 and "allowed: a complete run" in r.stderr
    assert not (tmp_path / "x.h5").exists()


def test_a_parent_that_changed_under_a_stopped_refined_run_is_refused(parent, tmp_path):
    import shutil
    src, period = parent
    path = tmp_path / "parent.h5"
    shutil.copy(src, path)
    out = tmp_path / "r.h5"
    cmd = ["refine", path, "--resolution", 8, "--at", 1.5 * period, "-o", out, "--threads", 1,
           "--quiet", "--set", f"end_time={2.0 * period}",
           "--set", "output.checkpoint_every_seconds=0.3"]
    _stop_after_a_checkpoint([sys.executable, "-m", "solver", *map(str, cmd)], out)
    with h5py.File(path, "r+") as f:
        f.attrs["note"] = "edited"
    r = _cli(*cmd)
    assert r.returncode == 2 and "changed or gone" in r.stderr, r.stderr


def test_a_case_file_with_start_from_runs_like_refine_and_info_estimates_it(parent, refined,
                                                                           tmp_path):
    path, period = parent
    raw = dict(RAW, resolution=8, start_from={"run": os.path.relpath(path, tmp_path),
                                              "time": 1.5 * period})
    raw.pop("duration_periods")
    raw["end_time"] = 2.0 * period
    case = tmp_path / "fine.yaml"
    case.write_text(yaml.safe_dump(raw))
    r = _cli("info", case)
    assert r.returncode == 0 and "start from" in r.stdout and "settling 0 s" in r.stdout
    r = _cli("info", case, "--set", f"start_from.time={1.23 * period}")
    assert r.returncode == 2 and "not an instant" in r.stderr


def _closure(f):
    ts = f["timeseries"]
    return abs(ts["E_diss_balance"][-1] - ts["E_diss"][-1]) / max(ts["E_diss"][-1], 1e-12)


def _one_error(r, expect):
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("sph-slosh: error")]
    assert r.returncode == 2 and len(errors) == 1 and expect in errors[0], r.stderr
    assert "Traceback" not in r.stderr


def test_more_bad_parents_and_instants_are_one_line(parent, tmp_path):
    """A damaged parent, an instant past its record (the error names the instants it holds),
    another realization of the forcing, a pinned checksum that differs or is malformed."""
    import shutil
    path, period = parent
    damaged = tmp_path / "damaged.h5"
    shutil.copy(path, damaged)
    with open(damaged, "r+b") as fh:
        fh.truncate(os.path.getsize(damaged) // 2)
    out = tmp_path / "x.h5"
    _one_error(_cli("refine", damaged, "--resolution", 8, "--at", 1.5 * period, "-o", out),
               "damaged")
    _one_error(_cli("refine", path, "--resolution", 8, "--at", 3.5 * period, "-o", out),
               "allowed: one of its snapshots")
    _one_error(_cli("refine", path, "--resolution", 8, "--at", 1.5 * period, "-o", out,
                    "--set", "forcing.realization=1"), "forcing (realization included)")
    raw = dict(RAW, resolution=8, start_from={"run": str(path), "time": 1.5 * period,
                                              "sha256": "0" * 64})
    case = tmp_path / "pinned.yaml"
    case.write_text(yaml.safe_dump(raw))
    _one_error(_cli("run", case, "-o", out, "--threads", 1, "--quiet"), "start_from.sha256")
    _one_error(_cli("run", case, "-o", out, "--set", "start_from.sha256=abc"),
               "64 hex digits")
    os.remove(damaged)
    os.remove(case)
    assert sorted(os.listdir(tmp_path)) == []


def test_a_pinned_parent_that_matches_runs(parent, refined, tmp_path):
    from solver.runtime.parent import file_sha256
    path, period = parent
    raw = dict(RAW, resolution=8, start_from={"run": str(path), "time": 1.5 * period,
                                              "sha256": file_sha256(path)})
    raw.pop("duration_periods")
    raw["end_time"] = 2.0 * period
    case = tmp_path / "pinned.yaml"
    case.write_text(yaml.safe_dump(raw))
    r = _cli("info", case)
    assert r.returncode == 0, r.stderr
    from solver.case import resolve
    from solver.runtime.checkpoint import case_hash
    unpinned = dict(raw, start_from={"run": str(path), "time": 1.5 * period})
    assert case_hash(resolve(raw)) == case_hash(resolve(unpinned))  # (a pin may come and go)


def test_a_refined_run_refined_again_keeps_the_budget_closed(refined, tmp_path):
    """N = 5 -> 8 at 1.5 T, then that run's own snapshot at 1.5 T -> 10: the second refinement's
    budget reference carries the first one's jump as well (E_diss_balance against E_diss)."""
    with h5py.File(refined, "r") as f:
        period = yaml.safe_load(f.attrs["case_yaml"])["period"]
        c1 = _closure(f)
    out = tmp_path / "rr.h5"
    r = _cli("refine", refined, "--resolution", 10, "--at", 1.5 * period, "-o", out,
             "--threads", 1, "--quiet", "--set", f"end_time={1.75 * period}")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["parent_resolution"] == 8
        assert _closure(f) < max(0.02, 3 * c1), (_closure(f), c1)


def _checkpointed_parent(folder):
    """A parent run stopped after its first checkpoint: (its checkpoint, its period)."""
    raw = dict(RAW, output=dict(RAW["output"], checkpoint_every_seconds=0.5))
    case = folder / "p.yaml"
    case.write_text(yaml.safe_dump(raw))
    out = folder / "p.h5"
    from conftest import run_cmd

    from solver.runtime.checkpoint import read_checkpoint
    p = subprocess.Popen(run_cmd(case, out), stderr=subprocess.PIPE, text=True, env=quiet_env())
    t0, ckpt = time.time(), str(out) + ".ckpt"
    while True:  # (a checkpoint of the run itself, not of the settling before t = 0)
        assert p.poll() is None and time.time() - t0 < 300
        try:
            if read_checkpoint(ckpt)["loop"]["phase"] == "run":
                break
        except OSError:  # (not there yet, or being replaced)
            pass
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=120)
    assert p.returncode == 143
    with h5py.File(str(out) + ".partial", "r") as f:
        period = yaml.safe_load(f.attrs["case_yaml"])["period"]
    return str(out) + ".ckpt", period


def test_a_checkpoint_is_a_parent_at_its_own_instant(tmp_path):
    """A run stopped at its checkpoint refined from that checkpoint: the instant is the
    checkpoint's, the series before it are the checkpoint's, the budget closes; another instant,
    a damaged checkpoint and one of another case are refused in one line; a checkpoint written
    before checkpoints carried their case takes it from the partial output beside it."""
    import shutil

    from solver.runtime.checkpoint import _digest, read_checkpoint
    ckpt, period = _checkpointed_parent(tmp_path)
    ck = read_checkpoint(ckpt)
    t = ck["t"]
    if t > 2.5 * period:  # (a slow machine: the first checkpoint came late; still a test)
        pytest.skip(f"the first checkpoint came at {t / period:.2f} T")
    copy = tmp_path / "copy.ckpt"  # (the run would overwrite its own)
    shutil.copy(ckpt, copy)
    out = tmp_path / "r.h5"
    _one_error(_cli("refine", copy, "--resolution", 8, "--at", t + 0.1 * period, "-o", out),
               "the checkpoint's instant")
    r = _cli("refine", copy, "--resolution", 8, "--at", t, "-o", out, "--threads", 1,
             "--quiet", "--set", f"end_time={t + 0.25 * period}")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["parent_path"] == str(copy.resolve())
        assert abs(f.attrs["parent_time"] - t) < 1e-12
        k = int(f.attrs["parent_samples"])
        ts = f["timeseries"]
        assert k > 0 and ts["t"][k - 1] < t <= ts["t"][k]
        for name in ("t", "E_K", "W_NF", "F_x"):  # the checkpoint's series, bitwise
            assert np.array_equal(ts[name][:k], np.asarray(ck["series"][name])[:k]), name
        assert _closure(f) < 0.02
    old = tmp_path / "p.h5.ckpt.prev"  # (an old checkpoint: no case_yaml, signed again)
    shutil.copy(copy, old)
    with h5py.File(old, "r+") as f:
        del f.attrs["case_yaml"]
        f.attrs["checksum"] = _digest(f)
    r = _cli("refine", old, "--resolution", 8, "--at", t, "-o", tmp_path / "o.h5", "--threads",
             1, "--quiet", "--set", f"end_time={t + 0.1 * period}")
    assert r.returncode == 0, r.stderr
    settling = tmp_path / "settling.ckpt"  # (a checkpoint of the settling phase, signed again)
    shutil.copy(copy, settling)
    with h5py.File(settling, "r+") as f:
        loop = json.loads(f.attrs["loop"])
        f.attrs["loop"] = json.dumps(dict(loop, phase="settling"))
        f.attrs["checksum"] = _digest(f)
    _one_error(_cli("refine", settling, "--resolution", 8, "--at", t, "-o", tmp_path / "s.h5"),
               "settling phase")
    with h5py.File(copy, "r+") as f:  # damaged: a position changed after it was written
        f["pos"][0, 0] += 1e-3
    _one_error(_cli("refine", copy, "--resolution", 8, "--at", t, "-o", tmp_path / "d.h5"),
               "checksum mismatch")
    assert not (tmp_path / "d.h5").exists()
