"""Kernels compiled in this process or loaded from numba's cache give bitwise the same run.

numba runs a fast-math parallel kernel it has just compiled from another copy of its code than the
one it writes to the cache (solver/sph/fromcache.py); before the fix a tiny run with an empty cache
differed from the cached-kernel run in 56 of 65 series from the first sample,
so a run stopped during the compilation resumed to a result equal to neither.  One cold compile
of every kernel: ~20-50 s on a 2-core machine.
"""
import os
import shutil
import signal
import subprocess

import numba
import pytest
import yaml
from conftest import assert_same_outputs, make_raw, quiet_env, run_cmd

RAW = make_raw(resolution=4, duration_periods=0.2, forcing={"amplitude": 0.004, "ramp_periods": 1},
               output={"sample_every_periods": 0.05})


def _env(cache_dir):
    env = dict(quiet_env(), NUMBA_CACHE_DIR=str(cache_dir))
    env.pop("SPH_SLOSH_KERNEL_CHILD", None)
    return env


def _run(case, out, cache_dir):
    r = subprocess.run(run_cmd(case, out, "--no-settle-cache"), capture_output=True, text=True,
                       timeout=900, env=_env(cache_dir))
    assert r.returncode == 0, r.stderr
    assert "RuntimeWarning" not in r.stderr, r.stderr  # every fast-math kernel came from the cache
    return r


def _cached_kernels(folder):
    return sorted(f for _, _, files in os.walk(folder) for f in files if f.endswith(".nbi"))


@pytest.fixture(scope="module")
def cold_and_warm(tmp_path_factory):
    """The same run with an empty numba cache (it compiles every kernel) and with that cache filled."""
    d = tmp_path_factory.mktemp("compile-cache")
    case = d / "case.yaml"
    case.write_text(yaml.safe_dump(RAW))
    cache = d / "numba-cache"
    cache.mkdir()
    _run(case, d / "cold.h5", cache)
    filled = _cached_kernels(cache)
    assert any(f.startswith("rates.loop_a_gradients") for f in filled), filled
    _run(case, d / "warm.h5", cache)
    assert _cached_kernels(cache) == filled  # nothing compiled the second time
    return case, cache, d / "cold.h5", d / "warm.h5"


def test_an_empty_and_a_filled_kernel_cache_give_the_same_bits(cold_and_warm):
    _, _, cold, warm = cold_and_warm
    assert_same_outputs(cold, warm)  # every series, every snapshot (the final one too), steps


def test_a_run_stopped_while_its_kernels_compile_resumes_bitwise(cold_and_warm, tmp_path):
    """SIGTERM while the pair loops compile (the cache lacks them, has the other kernels): the run
    stops after the compilation and its first step, with a checkpoint; the same command resumes
    to the bits of the run that loaded every kernel from the cache."""
    case, cache, _, warm = cold_and_warm
    part = tmp_path / "numba-cache"
    shutil.copytree(cache, part, ignore=shutil.ignore_patterns("rates.*"))
    out = tmp_path / "run.h5"
    cmd = [a for a in run_cmd(case, out, "--no-settle-cache") if a != "--quiet"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=_env(part))
    for line in p.stderr:  # the progress says when the kernels load (or compile)
        if "loading the numba kernels" in line:
            break
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=900)
    assert p.returncode == 128 + signal.SIGTERM, err
    assert "stopping after the compilation" in err and "(step 1); checkpoint written" in err, err
    assert any(f.startswith("rates.loop_b_rates") for f in _cached_kernels(part))
    r = subprocess.run(run_cmd(case, out, "--no-settle-cache"), capture_output=True, text=True,
                       timeout=900, env=_env(part))
    assert r.returncode == 0 and "resuming from the checkpoint" in r.stderr, r.stderr
    assert_same_outputs(out, warm)


def _fast_math_kernels():
    import importlib
    import pkgutil

    import solver.sph
    for m in pkgutil.walk_packages(solver.sph.__path__, "solver.sph."):
        if "cuda" in m.name:
            continue
        mod = importlib.import_module(m.name)
        for name, obj in vars(mod).items():
            if (isinstance(obj, numba.core.registry.CPUDispatcher) and obj.__module__ == m.name
                    and obj.targetoptions.get("fastmath")):
                yield f"{m.name}.{name}", obj


def test_every_fast_math_kernel_runs_from_the_cache():
    """A fast-math kernel compiled here may run other bits than the cached one: each is marked
    ``run_from_cache`` (compiled by a child process into the cache, then loaded)."""
    kernels = dict(_fast_math_kernels())
    assert "solver.sph.rates.loop_b_rates" in kernels
    unmarked = [n for n, d in kernels.items() if "_compile_for_args" not in vars(d)]
    assert not unmarked, f"fast-math kernels without solver.sph.fromcache.run_from_cache: {unmarked}"


KERNEL = """
import numba as nb
from solver.sph.fromcache import run_from_cache


@run_from_cache
@nb.njit(cache=True, parallel=True, fastmath=True)
def scaled_sum(x, a):
    s = 0.0
    for i in nb.prange(x.shape[0]):
        s += a * x[i]
    return s
"""


def test_a_new_signature_is_compiled_by_a_child_and_loaded_from_the_cache(tmp_path, monkeypatch):
    """run_from_cache on a small kernel: the first call of a signature loads it from the cache (a
    child compiled it), never compiles it in this process."""
    import importlib
    import sys

    import numpy as np
    from solver.sph import fromcache
    (tmp_path / "fm_kernel_probe.py").write_text(KERNEL)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    # (the child reads the same NUMBA_CACHE_DIR, or none, as this process)
    monkeypatch.delenv("SPH_SLOSH_KERNEL_CHILD", raising=False)
    sys.modules.pop("fm_kernel_probe", None)
    disp = importlib.import_module("fm_kernel_probe").scaled_sum
    x = np.arange(100.0)
    sig = (numba.typeof(x), numba.typeof(2.0))
    assert not fromcache._in_cache(disp, sig)
    assert disp(x, 2.0) == 2.0 * x.sum()
    assert fromcache._in_cache(disp, sig)
    assert sum(disp.stats.cache_hits.values()) == 1 and not sum(disp.stats.cache_misses.values())
    sys.modules.pop("fm_kernel_probe", None)
