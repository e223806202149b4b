"""The cuda backend without a GPU: numba's CUDA simulator runs the backend's kernels,
which call the same per-row functions as the CPU loops, on a tiny case (~150 particles, N = 3,
forcing, an initial wave, no-slip walls, LES, shifting, density diffusion) for 3 RK4 steps, and
stops there with a checkpoint; the CPU backend resumes it to the end.  The whole result must agree
with an uninterrupted CPU run to the float32 tolerance of test_precision.py, for every series.
The same for the tiny case in a rolling, pitching and yawing tank (the rotating frame's terms),
run whole on each backend, and one stage of it in a rotating frame element by element.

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
    assert full["steps"] >= 6
    stopped = _py("run", "cuda", mixed, "float32", "3", sim=True)
    assert "interrupted" in stopped and os.path.exists(mixed + ".ckpt")
    resumed = _py("run", "cpu", mixed, "float32")
    assert resumed["steps"] == full["steps"]
    dev = _py("compare", ref, mixed)
    assert dev["backend"] == ["cpu", "cuda,cpu"]
    for k in SERIES:
        assert dev[k] < 1e-5, (k, dev[k])
    assert dev["final/position_abs"] < 1e-4 * dev["dx"], dev["final/position_abs"] / dev["dx"]


def test_cuda_backend_builds_the_cpu_ghosts_and_lists_element_by_element():
    """The device ghost generation, counting sort and list passes give the CPU backend's ghost
    set and both lists in the same order (so the pair sums run in the same order too), for a
    jittered state with particles near every face, edge and corner."""
    r = _py("lists", sim=True)
    assert all(r["same"].values()), r["same"]
    assert r["n_ghosts"] > 500 and r["n_pairs"] > 10000
    assert r["rates_deviation"]["acc"] < 1e-12 and r["rates_deviation"]["drho"] < 1e-12


def test_a_cpu_checkpoint_resumes_on_the_cuda_backend(tmp_path):
    ref, mixed = str(tmp_path / "cpu.h5"), str(tmp_path / "mixed.h5")
    _py("run", "cpu", ref, "float32")
    assert "interrupted" in _py("run", "cpu", mixed, "float32", "3")
    _py("run", "cuda", mixed, "float32", sim=True)  # restores the lists on the device
    dev = _py("compare", ref, mixed)
    assert dev["backend"] == ["cpu", "cpu,cuda"]
    for k in SERIES:
        assert dev[k] < 1e-5, (k, dev[k])
    assert dev["final/position_abs"] < 1e-4 * dev["dx"]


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


def test_every_cuda_kernel_compiles_for_the_device(tmp_path):
    """Where numba-cuda and the CUDA compilers are installed (not in CI): the simulator records
    the argument types of every kernel's first launch (float32 and float64 pair loops), then each
    kernel is compiled to PTX for compute capability 9.0 (H100) - what the simulator cannot check."""
    pytest.importorskip("numba_cuda")
    script = os.path.join(HERE, "data", "cuda_compile_check.py")
    sigs = str(tmp_path / "sigs.json")
    env = dict(os.environ, OMP_WAIT_POLICY="passive", NUMBA_ENABLE_CUDASIM="1",
               NUMBA_DISABLE_JIT="1")
    r = subprocess.run([sys.executable, script, "record", sigs], capture_output=True, text=True,
                       timeout=900, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    r = subprocess.run([sys.executable, script, "compile", sigs], capture_output=True, text=True,
                       timeout=900, env=env)
    if r.returncode != 0 and ("nvrtc" in r.stderr.lower() or "libnvvm" in r.stderr.lower()):
        pytest.skip("the CUDA compilers (libnvvm, NVRTC) are not installed here")
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    failed = {k: v for k, v in res.items() if not isinstance(v, int)}
    if failed and all("nvrtc" in str(v).lower() or "nvvm" in str(v).lower() or "driver" in str(v).lower()
                      for v in failed.values()):
        pytest.skip("the CUDA compilers (libnvvm, NVRTC) are not usable here: "
                    + next(iter(failed.values()))[:200])
    assert not failed, failed
    with open(os.path.join(os.path.dirname(HERE), "solver", "sph", "backends",
                           "cuda_kernels.py")) as fh:
        n_kernels = sum(1 for line in fh if line.strip().startswith("def k_"))
    assert len(res) == 2 * n_kernels  # every kernel, float32 and float64 pair loops


def test_a_cuda_campaign_job_asks_for_one_gpu_and_says_its_throughput_is_assumed():
    from conftest import PAPER_TANK

    from solver.case import resolve
    from solver.runtime.cost import scheduler_request
    raw = {"tank": PAPER_TANK, "fill_height": 0.2998, "liquid": "water", "resolution": 40,
           "duration_periods": 85, "forcing": {"amplitude": 0.0092, "period": 0.9059,
                                               "ramp_periods": 15}}
    cpu = scheduler_request(resolve(raw), 16)
    gpu = scheduler_request(resolve(dict(raw, model={"backend": "cuda"})), 16)
    assert cpu["gpus"] == 0 and gpu["gpus"] == 1
    assert "assumed (not measured)" in gpu["note"]
    # at the assumed 2e7 fluid-particle steps/s the N = 40 case is well under the CPU estimate
    assert gpu["estimate_s"] < 0.2 * cpu["estimate_s"]
    assert gpu["mem_mb"] == cpu["mem_mb"]  # the host keeps the state and builds the lists


def test_the_rotating_frame_terms_on_the_cuda_backend_are_the_cpu_ones():
    """One stage of the jittered state in a rotating frame (every component of omega and alpha
    non-zero, an off-centre pivot; float64) on both backends: the accelerations, the ghosts'
    pressures (their extrapolation with the frame's position terms) and the stage sums the frame
    terms enter (P_NF, the global force, dE_K) agree to round-off, while the frame's share of
    each is far above it: without the terms on the device this fails."""
    r = _py("frame", sim=True)
    dev, share = r["deviation"], r["frame_share"]
    assert dev["acc"] < 1e-12 and dev["drho"] < 1e-12 and dev["p_ghost"] < 1e-12, dev
    assert dev["wall_acc"] < 1e-12, dev
    for k, v in dev.items():
        assert v < 1e-10, (k, v)
    for k, v in share.items():
        assert v > 1e-3, (k, v)


def test_a_rotating_tank_on_the_cuda_backend_agrees_with_the_cpu(tmp_path):
    """The tiny case in a tank that rolls, pitches and yaws (frame terms of several m/s^2) run
    whole on the simulated cuda backend and on the cpu backend: every series of the float32 test,
    the global force (the frame terms taken out) and the final positions agree to the tolerance
    of the translating case above."""
    ref, dev_out = str(tmp_path / "cpu.h5"), str(tmp_path / "cuda.h5")
    full = _py("run-rotating", "cpu", ref, "float32")
    assert full["steps"] >= 6
    assert _py("run-rotating", "cuda", dev_out, "float32", sim=True)["steps"] == full["steps"]
    dev = _py("compare", ref, dev_out)
    assert dev["backend"] == ["cpu", "cuda"]
    for k in SERIES + ("F_global_x", "F_global_y", "F_global_z", "P_NF"):
        assert dev[k] < 1e-5, (k, dev[k])
    assert dev["final/position_abs"] < 1e-4 * dev["dx"], dev["final/position_abs"] / dev["dx"]
