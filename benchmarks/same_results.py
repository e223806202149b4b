"""Do two source trees compute the same bits?  The regression cases of tests/test_regression.py
(float64, as the reference pins them) and the same cases in float32, run by each tree in a child
process on one thread; every series and the final state compared element by element.

    python benchmarks/same_results.py OLD_TREE NEW_TREE [--cases castor_forced water_roof]
                                      [--precisions float64 float32] [--out DIR]

A tree is a checkout of the repository (e.g. ``git worktree add /tmp/old HEAD~1``).  Prints, per
case and precision, "bitwise" or the number of series that differ and the largest relative
difference of each; exit 1 when any differs.  For a refactor that must keep the results.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

CHILD = r"""
import sys, numpy as np, numba
sys.path.insert(0, sys.argv[1] + "/tests/data"); sys.path.insert(0, sys.argv[1] + "/tests")
numba.set_num_threads(1)
import solver
assert solver.__file__.startswith(sys.argv[1]), solver.__file__
from make_regression_reference import CASES
from solver.case import resolve
from solver.runtime.simulation import run_case
raw = CASES[sys.argv[2]]
raw["model"]["precision"] = sys.argv[3]
r = run_case(resolve(raw))
out = {f"series/{k}": np.asarray(v) for k, v in r["series"].items()}
out["state/pos"], out["state/vel"], out["state/rho"] = r["state"].pos, r["state"].vel, r["state"].rho
np.savez(sys.argv[4], **out)
"""


def run_tree(tree, case, precision, path):
    env = dict(os.environ, PYTHONPATH=tree, NUMBA_NUM_THREADS="1")
    env.setdefault("OMP_WAIT_POLICY", "passive")
    subprocess.run([sys.executable, "-c", CHILD, os.path.abspath(tree), case, precision, path],
                   check=True, env=env, cwd=tree)
    return dict(np.load(path))


def compare(a, b):
    """[(key, max relative difference)] of the entries of a and b that are not bitwise equal."""
    bad = []
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            bad.append((k, float("nan")))
        elif not np.array_equal(a[k], b[k], equal_nan=True):
            scale = max(float(np.nanmax(np.abs(a[k]))), 1e-300)
            bad.append((k, float(np.nanmax(np.abs(a[k] - b[k]))) / scale))
    return bad


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--cases", nargs="+", default=["castor_forced", "water_roof"])
    ap.add_argument("--precisions", nargs="+", default=["float64", "float32"])
    ap.add_argument("--out", default=None, help="keep the result files here")
    args = ap.parse_args(argv)
    out = args.out or tempfile.mkdtemp(prefix="same-results-")
    os.makedirs(out, exist_ok=True)
    differ = False
    for case in args.cases:
        for prec in args.precisions:
            a = run_tree(args.old, case, prec, os.path.join(out, f"old_{case}_{prec}.npz"))
            b = run_tree(args.new, case, prec, os.path.join(out, f"new_{case}_{prec}.npz"))
            bad = compare(a, b)
            differ |= bool(bad)
            print(f"{case} {prec}: " + ("bitwise" if not bad else
                  f"{len(bad)} of {len(a)} differ: " + ", ".join(f"{k} {d:.1e}" for k, d in bad[:8])),
                  flush=True)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
