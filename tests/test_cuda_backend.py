"""The cuda backend without a GPU (issue 15): numba's CUDA simulator runs the backend's kernels,
which call the same per-row functions as the CPU loops, on a tiny case (~150 particles, N = 3:
forcing, an initial wave, no-slip walls, LES, shifting, density diffusion) for 5 RK4 steps, and
stops there with a checkpoint; the CPU backend resumes it to the end.  The whole result must agree
with an uninterrupted CPU run to the float32 tolerance of test_precision.py, for every series.

What this proves: the kernels' indexing, launches, the device lists and ghosts, the RK4 sums,
the fixed-order reduction of the stage sums and the state transfers are right, and a cuda
checkpoint resumes on the CPU.  What it does not: that the kernels compile for and run fast on a
real device (the simulator interprets them as Python; benchmarks/gpu_check.sh does that on a
GPU), or float32 arithmetic on the device (the simulator computes in the host's arithmetic).
"""
import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "data", "cuda_vs_cpu.py")
from test_precision import SERIES  # noqa: E402  (the series and tolerance of the float32 test)


def _py(*args, sim=False):
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    if sim:
        env.update(NUMBA_ENABLE_CUDASIM="1", NUMBA_DISABLE_JIT="1")
    r = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True,
                       timeout=900, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_cuda_backend_in_the_simulator_agrees_with_the_cpu_and_resumes_on_it(tmp_path):
    ref, mixed = str(tmp_path / "cpu.h5"), str(tmp_path / "mixed.h5")
    full = _py("run", "cpu", ref, "float32")
    assert full["steps"] >= 8
    stopped = _py("run", "cuda", mixed, "float32", "5", sim=True)
    assert "interrupted" in stopped and os.path.exists(mixed + ".ckpt")
    resumed = _py("run", "cpu", mixed, "float32")
    assert resumed["steps"] == full["steps"]
    dev = _py("compare", ref, mixed)
    assert dev["backend"] == ["cpu", "cuda,cpu"]
    for k in SERIES:
        assert dev[k] < 1e-5, (k, dev[k])
    assert dev["final/position_abs"] < 1e-4 * dev["dx"], dev["final/position_abs"] / dev["dx"]


def test_cuda_backend_without_a_device_is_a_clear_input_error(tmp_path):
    from numba import cuda
    if os.environ.get("NUMBA_ENABLE_CUDASIM") == "1" or cuda.is_available():
        pytest.skip("a CUDA device (or the simulator) is available here")
    import yaml
    sys.path.insert(0, os.path.join(HERE, "data"))
    from cuda_vs_cpu import tiny_raw
    case = tmp_path / "c.yaml"
    case.write_text(yaml.safe_dump(tiny_raw()))
    out = tmp_path / "r.h5"
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(case), "-o", str(out),
                        "--backend", "cuda"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert "model.backend = cuda" in r.stderr and "GPU" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["c.yaml"]  # nothing written
