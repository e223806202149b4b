"""The settling phase (docs/model.md 6.3): interruptible, resumable, shared through the cache.

Comparisons are BITWISE (same thread count): the settling and the run are deterministic functions
of the lattice, the jitter seed and the saved neighbour-list reference positions.
"""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from conftest import assert_same_outputs, make_raw

from solver.case import resolve
from solver.runtime.settle_cache import settle_inputs, settle_key
from solver.runtime.settling import settle, settling_damping, settling_start, settling_time
from solver.sph.integrate import Solver

# N = 6 in the small tank: 1,152 particles, ~500 settling steps of ~10 ms: a few seconds of
# settling, long enough to interrupt it, short enough for the default test run.
RAW = make_raw(resolution=6, duration_periods=1, forcing={"amplitude": 0.004, "ramp_periods": 0.5},
               output={"sample_every_periods": 0.1, "progress_every_seconds": 0.2,
                       "checkpoint_every_seconds": 1000})


def _cmd(case, out, *extra):
    return [sys.executable, "-m", "solver", "run", str(case), "-o", str(out), "--threads", "1",
            *extra]


def _env():
    return dict(os.environ, OMP_WAIT_POLICY="passive")


def _same(a, b):
    assert_same_outputs(a, b, attrs=("steps", "n_rebuilds", "n_inner_rebuilds", "settling_steps"))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("settle_ref")
    case = d / "case.yaml"
    case.write_text(yaml.safe_dump(RAW))
    out = d / "ref.h5"
    r = subprocess.run(_cmd(case, out, "--no-settle-cache"), capture_output=True, text=True,
                       timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    return case, out


def test_sigint_during_settling_checkpoints_and_resumes_bitwise(uninterrupted, tmp_path):
    case, ref = uninterrupted
    out = tmp_path / "run.h5"
    p = subprocess.Popen(_cmd(case, out, "--no-settle-cache"), stderr=subprocess.PIPE, text=True,
                         env=_env())
    seen = []
    for line in p.stderr:  # wait until the settling phase is under way (progress lines)
        seen.append(line)
        if "settling: t =" in line:
            break
    else:
        raise AssertionError("no settling progress line:\n" + "".join(seen))
    t0 = time.time()
    p.send_signal(signal.SIGINT)
    rest = p.stderr.read()
    p.wait(timeout=60)
    latency = time.time() - t0
    assert p.returncode == 130, rest
    # stopped inside the settling phase (t < 0), within a step plus the checkpoint write
    stop_line = [ln for ln in rest.splitlines() if "stopped by signal 2" in ln]
    assert stop_line and "at t = -" in stop_line[0], rest
    assert latency < 5.0, latency
    assert os.path.exists(str(out) + ".ckpt") and not out.exists()
    r = subprocess.run(_cmd(case, out, "--no-settle-cache"), capture_output=True, text=True,
                       timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert "resuming from the checkpoint (settling phase" in r.stderr
    _same(out, ref)


def test_second_run_reuses_the_settled_state_and_equals_an_uncached_run(uninterrupted, tmp_path):
    """Two cases that share the settling inputs but differ in viscosity, wall condition,
    turbulence model, forcing and duration: the second reads the cache, and its result is bitwise
    the one with the cache disabled."""
    _, ref = uninterrupted
    cache = tmp_path / "cache"
    first = tmp_path / "first.yaml"
    first.write_text(yaml.safe_dump(RAW))
    r = subprocess.run(_cmd(first, tmp_path / "first.h5", "--settle-cache", str(cache)),
                       capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert "settling: t =" in r.stderr and "read from the cache" not in r.stderr
    assert len(list(cache.glob("*.h5"))) == 1
    _same(tmp_path / "first.h5", ref)  # storing the state changes nothing
    other = dict(RAW, liquid={"density": 997.0, "kinematic_viscosity": 2e-4, "name": "syrupy"},
                 forcing={"amplitude": 0.006, "ramp_periods": 1.0}, duration_periods=0.5,
                 model={"boundary": "no-slip", "turbulence": "les"})
    second = tmp_path / "second.yaml"
    second.write_text(yaml.safe_dump(other))
    r = subprocess.run(_cmd(second, tmp_path / "second.h5", "--settle-cache", str(cache)),
                       capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    assert "read from the cache" in r.stderr and "settling: t =" not in r.stderr
    assert len(list(cache.glob("*.h5"))) == 1
    r = subprocess.run(_cmd(second, tmp_path / "second_nocache.h5", "--no-settle-cache"),
                       capture_output=True, text=True, timeout=600, env=_env())
    assert r.returncode == 0, r.stderr
    _same(tmp_path / "second.h5", tmp_path / "second_nocache.h5")


def _settled(raw):
    case = resolve(raw)
    solver = Solver(case)
    state = settling_start(case)
    n = settle(solver, state, settling_damping(case))
    return state, n


def test_the_settled_state_does_not_depend_on_viscosity_wall_or_les():
    base = make_raw(resolution=4, duration_periods=1, forcing={"amplitude": 0.004},
                    model={"settling_time": 0.3})
    a, na = _settled(base)
    b, nb = _settled(dict(base, liquid={"density": 997.0, "kinematic_viscosity": 1e-2},
                          model={"settling_time": 0.3, "boundary": "no-slip",
                                 "turbulence": "les"},
                          forcing={"amplitude": 0.01, "period": 0.5}))
    assert na == nb > 0
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.rho, b.rho)
    c, _ = _settled(dict(base, liquid={"density": 900.0, "kinematic_viscosity": 1.02e-6}))
    assert not np.array_equal(a.pos, c.pos)  # the density does enter (through the masses)


def test_the_cache_key_holds_exactly_the_settling_inputs():
    base = make_raw(resolution=5, duration_periods=2, forcing={"amplitude": 0.004})

    def key(raw, threads=1):
        c = resolve(raw)
        return settle_key(settle_inputs(c, threads, settling_time(c), settling_damping(c)))

    k0 = key(base)
    same = [dict(base, liquid={"density": 997.0, "kinematic_viscosity": 1e-3}),
            dict(base, forcing={"amplitude": 0.01, "period": 0.7, "ramp_periods": 3}),
            dict(base, duration_periods=7),
            dict(base, model={"boundary": "no-slip", "turbulence": "none",
                              "density_diffusion": "constant", "smagorinsky_constant": 0.1,
                              "delta_max": "none", "shifting_u_max": 0.3}),
            dict(base, output={"sample_every_periods": 0.1, "snapshot_every_periods": None})]
    for raw in same:
        assert key(raw) == k0, raw
    differ = [dict(base, liquid="glycerin"), dict(base, resolution=6),
              dict(base, fill_height=0.16), dict(base, tank=dict(base["tank"], width=0.31)),
              dict(base, model={"kernel_support": 3.3}), dict(base, model={"cfl": 0.5}),
              dict(base, model={"sound_speed": 20.0}), dict(base, model={"shifting": False}),
              dict(base, model={"precision": "float64"}), dict(base, model={"settling_jitter": 0.2}),
              dict(base, model={"neighbour_skin": 0.2})]
    keys = {key(raw) for raw in differ}
    assert k0 not in keys and len(keys) == len(differ)
    assert key(base, threads=2) != k0


def test_the_cache_key_covers_every_module_the_settling_phase_imports():
    """A settled state must not outlive a change to the code that computed it: every module of
    the case, physics and sph layers that runtime.settling imports (directly or not) is hashed
    into the key."""
    import grimp

    from solver.runtime.settle_cache import settle_source_files
    graph = grimp.build_graph("solver")
    used = {m for m in graph.find_upstream_modules("solver.runtime.settling")
            if m.split(".")[1] in ("case", "physics", "sph")}
    hashed = set(settle_source_files())
    for module in used:
        path = module.split(".", 1)[1].replace(".", "/")
        assert f"{path}.py" in hashed or f"{path}/__init__.py" in hashed, module
    assert "runtime/settling.py" in hashed and "sph/rowread.py" in hashed
