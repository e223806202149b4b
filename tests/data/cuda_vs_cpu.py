"""Run one tiny case on one backend, or compare two results (tests/test_cuda_backend.py,
benchmarks/gpu_check.sh).

  python tests/data/cuda_vs_cpu.py run cpu|cuda OUT.h5 [float32|float64] [STOP_AFTER_STEPS]
      (with STOP_AFTER_STEPS: stopped as by a signal after that many steps, checkpoint written;
      the same command with the other backend resumes it)
  python tests/data/cuda_vs_cpu.py run-rotating cpu|cuda OUT.h5 [float32|float64] [STOP...]
      the same for the tiny case in a rotating tank (rotating_raw; its table: OUT.motion.csv)
  python tests/data/cuda_vs_cpu.py compare A.h5 B.h5     -> JSON of the relative deviations
  python tests/data/cuda_vs_cpu.py lists                  -> JSON: do both backends build the
      same ghosts and lists (same order) for a disturbed state of the tiny case?
  python tests/data/cuda_vs_cpu.py frame                  -> JSON: one stage of that state in a
      rotating frame on both backends (accelerations, ghost pressures, stage sums)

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
from solver.sph.records import Particles  # noqa: E402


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


def rotating_raw(table, precision="float32"):
    """The tiny case in a tank that rolls, pitches and yaws about the bottom centre (table: a
    CSV path, written here): every component of omega and alpha non-zero from the first steps,
    frame terms of several m/s^2 (yaw rate 5 rad/s: centrifugal 5 m/s^2 at the corners; pitch
    acceleration 12 rad/s^2: Euler 2 m/s^2)."""
    t = np.linspace(0.0, 0.1, 21)
    cols = {"roll": 4.0 * np.sin(20.0 * t), "pitch": 3.0 * (1.0 - np.cos(15.0 * t)),
            "yaw": np.degrees(5.0 * t)}
    np.savetxt(table, np.column_stack([t, *cols.values()]), delimiter=",",
               header="t," + ",".join(cols), comments="")
    raw = tiny_raw(precision)
    raw.update(duration_periods=0.012, forcing={"period": 0.75}, motion={"file": str(table)})
    return raw


class StopAfter:
    """A stop request that arrives after ``n`` steps (the loop reads ``signum`` once a step)."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    @property
    def signum(self):
        self.calls += 1
        return 15 if self.calls > self.n else 0


def run(backend, out, precision="float32", stop_after=None, rotating=False):
    from solver.case import resolve
    from solver.runtime.simulation import run_case
    from solver.runtime.stop import Interrupted
    stop = StopAfter(int(stop_after)) if stop_after else None
    raw = rotating_raw(out + ".motion.csv", precision) if rotating else tiny_raw(precision)
    try:
        r = run_case(resolve(raw), out_path=out, backend=backend, stop=stop)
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


def _jittered():
    """(disc, pos, vel, rho, mass) of the tiny case (float64) with the lattice jittered by 0.3 dx
    (particles near every face, edge and corner) and random velocities of 0.05 m/s."""
    from solver.case import resolve
    from solver.sph.discretisation import Discretisation
    from solver.sph.initial import hydrostatic_state
    case = resolve(tiny_raw("float64"))
    disc = Discretisation.of(case)
    pos, vel, rho, mass = hydrostatic_state(case)
    rng = np.random.default_rng(3)
    pos = pos + 0.3 * case.dx * rng.uniform(-1, 1, pos.shape)
    pos = np.clip(pos, 1e-6, np.array(disc.bounds) - 1e-6)
    vel = 0.05 * rng.normal(size=pos.shape)
    return disc, pos, vel, rho, mass


def lists():
    """One stage on each backend from the same jittered state of the tiny case (particles near
    every wall: face, edge and corner ghosts); the ghost set and both lists, element by element.
    A backend's first build is the CSR layout on both (the cpu backend fills slots with room
    only from its second build on), so the lists compare as flat arrays."""
    from solver.sph.backends import make_backend
    disc, pos, vel, rho, mass = _jittered()
    body = np.array([0.3, 0.0, -9.81])
    out = {}
    for name in ("cpu", "cuda"):
        b = make_backend(name, disc)
        b.rates(Particles(pos, vel, rho, mass), body, np.zeros(3), disc.run, True)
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


def frame():
    """One stage of the jittered state in a rotating frame (every component of omega and alpha
    non-zero, the pivot off-centre) on each backend, and on the cpu backend without the
    rotation: the relative deviations cuda - cpu of the accelerations, drho/dt, the ghosts'
    pressures and the stage sums the frame terms enter, and the frame's share (rotating -
    not rotating, relative) of the accelerations and the ghosts' pressures."""
    from solver.sph import diagnostics as dg
    from solver.sph.backends import make_backend
    disc, pos, vel, rho, mass = _jittered()
    body = np.array([0.3, 0.1, -9.81])
    a_eff = np.array([-0.3, -0.1, 0.0])
    rotation = (np.array([1.3, -0.7, 4.0]), np.array([8.0, -5.0, 2.0]), np.array([0.15, 0.1, 0.02]))
    out = {}
    for name, rot in (("cpu", rotation), ("cuda", rotation), ("still", None)):
        b = make_backend("cuda" if name == "cuda" else "cpu", disc)
        sums = b.rates(Particles(pos, vel, rho, mass), body, a_eff, disc.run, True, rotation=rot)
        get = (lambda a: a) if name != "cuda" else (lambda a: a.copy_to_host())
        acc, wall_acc = b.fluid_accelerations()
        _, p_rows, _ = b.rows()
        out[name] = {"acc": np.array(get(b.acc)), "wall_acc": np.array(wall_acc),
                     "drho": np.array(get(b.drho)), "p_ghost": np.array(p_rows[pos.shape[0]:]),
                     "sums": np.array(sums)}

    def rel(a, b):
        return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))
    dev = {k: rel(out["cuda"][k], out["cpu"][k]) for k in ("acc", "wall_acc", "drho", "p_ghost")}
    for k in ("P_NF", "Fg_x", "Fg_y", "Fg_z", "F_x", "F_y", "F_z", "dE_K", "max_acc"):
        c, g = out["cpu"]["sums"][dg.S[k]], out["cuda"]["sums"][dg.S[k]]
        dev["sums/" + k] = float(abs(g - c) / max(abs(c), 1e-300))
    share = {k: rel(out["cpu"][k], out["still"][k]) for k in ("acc", "p_ghost")}
    for k in ("P_NF", "Fg_z"):
        c, s0 = out["cpu"]["sums"][dg.S[k]], out["still"]["sums"][dg.S[k]]
        share["sums/" + k] = float(abs(c - s0) / max(abs(c), 1e-300))
    print(json.dumps({"deviation": dev, "frame_share": share, "nf": int(pos.shape[0])}))


if __name__ == "__main__":
    if sys.argv[1] in ("run", "run-rotating"):
        run(sys.argv[2], sys.argv[3], *(sys.argv[4:6]), rotating=sys.argv[1] == "run-rotating")
    elif sys.argv[1] == "lists":
        lists()
    elif sys.argv[1] == "frame":
        frame()
    else:
        compare(sys.argv[2], sys.argv[3])
