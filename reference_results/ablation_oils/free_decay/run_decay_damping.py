"""Free decay of castor oil (the decay table's case: a (1,0) wave, 4 s, the auto support, no-slip
walls, LES) with and without the near-wall damping of the eddy viscosity, against the linear
theory with the Stokes layers.

usage (from the repository root): python reference_results/ablation_oils/free_decay/run_decay_damping.py N [paper|rect] OUTDIR
writes OUTDIR/result_<tank>_N<N>.json: for each setting the decay table's row (damping_factor =
gamma / gamma_theory, period_error, ...) and the wall time.
"""
import json
import os
import sys
import time

from solver.case import resolve
from solver.post.decay import analyse_run, decay_raw
from solver.runtime.simulation import run_case

N = int(sys.argv[1])
TANK = sys.argv[2] if len(sys.argv) > 3 else "paper"
OUT = sys.argv[-1]
os.makedirs(OUT, exist_ok=True)
result = {}
for damping in ("none", "mixing-length"):
    raw = decay_raw(TANK, "castor_oil", N, None)
    raw["model"]["les_wall_damping"] = damping
    raw["name"] += "_" + damping
    path = os.path.join(OUT, raw["name"] + ".h5")
    t0 = time.time()
    run_case(resolve(raw), out_path=path, settle_cache=os.path.join(OUT, "settled"), threads=1)
    row = analyse_run(raw, path)
    row["wall_s"] = time.time() - t0
    result[damping] = row
    print(damping, {k: row[k] for k in ("damping_factor", "period_error", "wall_s")}, flush=True)
with open(os.path.join(OUT, f"result_{TANK}_N{N}.json"), "w") as fh:
    json.dump(result, fh, indent=1)
