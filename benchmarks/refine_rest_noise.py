"""Where a refined state's pressure noise comes from (docs/validation.md, "Refinement"): a liquid
at rest in the 0.4 x 0.2 x 0.3 m tank (castor oil, H 0.15 m, no-slip) run at N_coarse to 1.5 s,
the same at N_fine, and the coarse state at 1.0 s refined to N_fine with each method and with
parts of the refined state replaced by the fine case's settled state; prints the high-frequency
rms of F_x and F_z (the series minus its 9-sample running mean) after the switch.

    python benchmarks/refine_rest_noise.py OUTDIR [--coarse 5] [--fine 10] [--threads 1]

The variants run in child processes that wrap solver.runtime.refine.refined_state (VARIANT in
the environment): ``zero_velocity``; ``flat_positions`` (the settled positions unstretched);
``settled_density`` (the settled densities on the stretched positions); ``settled_state``
(positions, densities and masses of the settled state: the harness's control).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys

import numpy as np
import yaml

SWITCH = 0.9997481302056295
CHILD = r'''
import os, sys
import solver.runtime.refine as R
orig, v = R.refined_state, os.environ["VARIANT"]
def patched(case, parent, settled=None, coarse=None):
    st, rep = orig(case, parent, settled, coarse)
    pos_s, rho_s, m_s = settled
    if v == "zero_velocity":
        st.vel[:] = 0.0
    if v in ("flat_positions", "settled_state"):
        st.pos[:] = pos_s
    if v in ("settled_density", "settled_state"):
        st.rho[:] = rho_s
    if v == "settled_state":
        st.mass[:] = m_s * st.mass.sum() / m_s.sum()
    return st, rep
R.refined_state = patched
from solver.cli import main
sys.exit(main(sys.argv[1:]))
'''


def hf_rms(path, t_from, series, width=9):
    import h5py
    with h5py.File(path, "r") as f:
        t, x = f["timeseries/t"][()], f[f"timeseries/{series}"][()]
    k = t >= t_from
    return float(np.std((x - np.convolve(x, np.ones(width) / width, "same"))[k][width:-width]))


def _solver(args, env=None, child=False):
    cmd = [sys.executable, "-c", CHILD] if child else [sys.executable, "-m", "solver"]
    r = subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True,
                       env=dict(os.environ, **(env or {})))
    if r.returncode != 0:
        raise SystemExit(f"failed: {' '.join(map(str, args))}\n{r.stderr[-2000:]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("--coarse", type=int, default=5)
    ap.add_argument("--fine", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    os.makedirs(a.outdir, exist_ok=True)
    cache = os.path.join(a.outdir, "settled")
    common = ["--threads", a.threads, "--quiet", "--settle-cache", cache]
    paths = {}
    for tag, n in (("coarse", a.coarse), ("full", a.fine)):
        raw = {"name": f"rest_rect_N{n}", "tank": {"length": 0.4, "width": 0.2, "height": 0.3},
               "fill_height": 0.15, "liquid": "castor_oil", "resolution": n, "end_time": 1.5,
               "model": {"boundary": "no-slip"},
               "output": {"sample_every_periods": 0.01, "snapshot_every_periods": None,
                          "snapshot_times": [SWITCH]}}
        case = os.path.join(a.outdir, f"{tag}.yaml")
        with open(case, "w") as fh:
            yaml.safe_dump(raw, fh)
        paths[tag] = os.path.join(a.outdir, f"{tag}.h5")
        if not os.path.exists(paths[tag]):
            _solver(["run", case, "-o", paths[tag], *common])
    runs = [("lattice", "lattice", None), ("settled", "settled", None)]
    runs += [(v, "settled", v) for v in ("zero_velocity", "flat_positions", "settled_density",
                                         "settled_state")]
    for tag, method, variant in runs:
        out = os.path.join(a.outdir, f"refined_{tag}.h5")
        if not os.path.exists(out):
            _solver(["refine", paths["coarse"], "--resolution", a.fine, "--at", SWITCH, "-o", out,
                     *common, "--set", f"start_from.method={method}"],
                    env={"VARIANT": variant or ""}, child=variant is not None)
        paths[tag] = out
    print(f"high-frequency rms after t = {SWITCH:.4g} s [N]:")
    for tag, p in paths.items():
        print(f"  {tag:16s} F_x {hf_rms(p, SWITCH, 'F_x'):.4f}  F_z {hf_rms(p, SWITCH, 'F_z'):.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
