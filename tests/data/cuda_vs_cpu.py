"""Run one tiny case on one backend, or compare two results (tests/test_cuda_backend.py,
benchmarks/gpu_check.sh).

  python tests/data/cuda_vs_cpu.py run cpu|cuda OUT.h5 [float32|float64] [STOP_AFTER_STEPS]
      (with STOP_AFTER_STEPS: stopped as by a signal after that many steps, checkpoint written;
      the same command with the other backend resumes it)
  python tests/data/cuda_vs_cpu.py compare A.h5 B.h5     -> JSON of the relative deviations
  python tests/data/cuda_vs_cpu.py lists                  -> JSON: do both backends build the
      same ghosts and lists (same order) for a disturbed state of the tiny case?

Under numba's CUDA simulator (NUMBA_ENABLE_CUDASIM=1) the kernels run as Python and call the
per-row functions as Python too, so the simulator run also needs NUMBA_DISABLE_JIT=1; the cpu
reference is then run in another process with the JIT on (the real CPU backend).
"""
import json
import os
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))

from conftest import make_raw  # noqa: E402


def tiny_raw(precision="float32"):
    """~150 particles (N = 3), a forced tank with an initial wave, no-slip walls, LES on: every
    term of the model in a few steps."""
    return make_raw(resolution=3, duration_periods=0.012,
                    forcing={"amplitude": 0.01, "ramp_periods": 0.0},
                    initial_wave={"mode": [1, 0], "amplitude": 0.005},
                    model={"settling_time": 0, "settling_jitter": 0, "precision": precision,
                           "boundary": "no-slip", "turbulence": "les"},
                    output={"sample_every_periods": 0.002, "snapshot_periods": [],
                            "snapshot_every_periods": None})


class StopAfter:
    """A stop request that arrives after ``n`` steps (the loop reads ``signum`` once a step)."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    @property
    def signum(self):
        self.calls += 1
        return 15 if self.calls > self.n else 0


def run(backend, out, precision="float32", stop_after=None):
    from solver.case import resolve
    from solver.runtime.simulation import run_case
    from solver.runtime.stop import Interrupted
    stop = StopAfter(int(stop_after)) if stop_after else None
    try:
        r = run_case(resolve(tiny_raw(precision)), out_path=out, backend=backend, stop=stop)
    except Interrupted as exc:
        print(json.dumps({"interrupted": str(exc)}))
        return
    print(json.dumps({"steps": r["stats"]["steps"], "n_rebuilds": r["stats"]["n_rebuilds"],
                      "n_inner_rebuilds": r["stats"]["n_inner_rebuilds"]}))


def compare(a, b):
    dev = {}
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        for k in fa["timeseries"]:
            x, y = fa["timeseries"][k][()], fb["timeseries"][k][()]
            scale = max(float(np.max(np.abs(x))), 1e-300)
            dev[k] = float(np.max(np.abs(x - y))) / scale
        last = sorted(fa["snapshots"])[-1]
        for k in ("position", "velocity", "density"):
            if k in fa["snapshots"][last]:
                x, y = fa["snapshots"][last][k][()], fb["snapshots"][last][k][()]
                dev[f"final/{k}"] = float(np.max(np.abs(x - y))) / max(float(np.max(np.abs(x))),
                                                                       1e-300)
                dev[f"final/{k}_abs"] = float(np.max(np.abs(x - y)))
        dev["dx"] = float(fa.attrs["dx"])
        dev["steps"] = [int(fa.attrs["steps"]), int(fb.attrs["steps"])]
        dev["backend"] = [str(fa.attrs.get("backend", "?")), str(fb.attrs.get("backend", "?"))]
    print(json.dumps(dev))


def lists():
    """One stage on each backend from the same jittered state of the tiny case (particles near
    every wall: face, edge and corner ghosts); the ghost set and both lists, element by element.
    A backend's first build is the CSR layout on both (the cpu backend fills slots with room
    only from its second build on), so the lists compare as flat arrays."""
    from solver.case import resolve
    from solver.sph.backends import make_backend
    from solver.sph.discretisation import Discretisation
    from solver.sph.initial import hydrostatic_state
    case = resolve(tiny_raw("float64"))
    disc = Discretisation.of(case)
    pos, vel, rho, mass = hydrostatic_state(case)
    rng = np.random.default_rng(3)
    pos = pos + 0.3 * case.dx * rng.uniform(-1, 1, pos.shape)
    pos = np.clip(pos, 1e-6, np.array(disc.bounds) - 1e-6)
    vel = 0.05 * rng.normal(size=pos.shape)
    body = np.array([0.3, 0.0, -9.81])
    out = {}
    for name in ("cpu", "cuda"):
        b = make_backend(name, disc)
        b.rates(0.0, pos, vel, rho, mass, body, np.zeros(3), disc.run, True)
        get = (lambda a: a) if name == "cpu" else (lambda a: a.copy_to_host())
        nf = pos.shape[0]
        cend = get(b.cend)
        out[name] = {"parent": get(b.parent)[:b.ng], "code": get(b.code)[:b.ng],
                     "start": get(b.start), "gstart": get(b.gstart),
                     "idx": get(b.idx)[:int(get(b.start)[-1])], "cgstart": get(b.cgstart),
                     "cend": cend, "cidx": np.concatenate(
                         [get(b.cidx)[get(b.start)[i]:cend[i]] for i in range(nf)]),
                     "acc": get(b.acc), "drho": get(b.drho)}
    same = {k: bool(np.array_equal(out["cpu"][k], out["cuda"][k]))
            for k in out["cpu"] if k not in ("acc", "drho")}
    dev = {k: float(np.max(np.abs(out["cpu"][k] - out["cuda"][k])) / np.max(np.abs(out["cpu"][k])))
           for k in ("acc", "drho")}
    print(json.dumps({"same": same, "n_ghosts": int(out["cpu"]["parent"].shape[0]),
                      "n_pairs": int(out["cpu"]["idx"].shape[0]), "rates_deviation": dev}))


if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(sys.argv[2], sys.argv[3], *(sys.argv[4:6]))
    elif sys.argv[1] == "lists":
        lists()
    else:
        compare(sys.argv[2], sys.argv[3])
