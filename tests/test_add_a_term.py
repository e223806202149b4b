"""Adding a pair term is one edit in solver/sph/terms.py (docs/architecture.md, "Adding a pair
term"): the worked example, done and undone in a copy of the package.

A toy term, a constant extra pressure P_TOY in every pair (rho_i du_i/dt gains
-P_TOY sum_j grad_i W_ij V_j), is added by editing ``terms.pair_force`` alone in a copy of the
package; loop B of that copy, on a free particle cloud (float64 rows), must give the package's
accelerations plus exactly that term (computed here by brute force from the Wendland kernel),
and the package itself is untouched (the copy is thrown away).  Slow: the copy compiles its
loops from scratch (about a minute).
"""
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from test_rates import lattice, pair_loops

pytestmark = pytest.mark.slow
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
P_TOY = 50.0  # Pa

EDIT = ("    return kc.k_visc * pij * (mu + mt_ij) - (pi_ + pj)\n",
        f"    return kc.k_visc * pij * (mu + mt_ij) - (pi_ + pj + {P_TOY!r})  # the toy term\n")

CHILD = r"""
import sys, json, numpy as np
sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[2])
import solver
assert solver.__file__.startswith(sys.argv[1]), solver.__file__
from test_rates import pair_loops
d = np.load(sys.argv[3])
out = pair_loops(d["pos"], d["vel"], d["rho"], d["mass"], float(d["h"]), mu=1e-3)
np.save(sys.argv[4], out["acc"])
"""


def _cloud():
    dx = 0.01
    pos = lattice(6, dx, jitter=0.15, seed=4)
    nf = pos.shape[0]
    rng = np.random.default_rng(5)
    return dict(pos=pos, vel=rng.normal(0.0, 0.02, (nf, 3)), rho=1000.0 + rng.normal(0.0, 0.3, nf),
                mass=1000.0 * dx ** 3 * np.ones(nf), h=np.array(1.65 * dx))


def _toy_term(pos, rho, mass, h):
    """-P_TOY sum_j grad_i W_ij V_j / rho_i, by brute force (Wendland C2, 3-D)."""
    rij = pos[:, None, :] - pos[None, :, :]
    r = np.sqrt((rij ** 2).sum(-1))
    q = r / h
    alpha = 21.0 / (16.0 * math.pi * h ** 3)
    f = np.where(q < 2.0, -5.0 * alpha / h ** 2 * np.clip(1.0 - q / 2.0, 0.0, None) ** 3, 0.0)
    vol = mass / rho
    grad = (f[:, :, None] * rij * vol[None, :, None]).sum(axis=1)
    return -P_TOY * grad / rho[:, None]


def test_a_toy_pair_term_is_one_edit_in_terms(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(os.path.join(ROOT, "solver"), pkg / "solver",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    terms = pkg / "solver" / "sph" / "terms.py"
    src = terms.read_text()
    assert src.count(EDIT[0]) == 1, "terms.pair_force changed: update the worked example"
    terms.write_text(src.replace(EDIT[0], EDIT[1]))
    d = _cloud()
    np.savez(tmp_path / "cloud.npz", **d)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, str(pkg), HERE, str(tmp_path / "cloud.npz"),
                        str(tmp_path / "acc.npy")], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    acc_toy = np.load(tmp_path / "acc.npy")
    acc = pair_loops(d["pos"], d["vel"], d["rho"], d["mass"], float(d["h"]), mu=1e-3)["acc"]
    toy = _toy_term(d["pos"], d["rho"], d["mass"], float(d["h"]))
    assert np.abs(toy).max() > 1e-3 * np.abs(acc).max()  # the term is not negligible
    np.testing.assert_allclose(acc_toy - acc, toy, rtol=1e-7, atol=1e-9 * np.abs(acc).max())
    # undone: the package's own terms.py was never changed
    assert open(os.path.join(ROOT, "solver", "sph", "terms.py")).read().count(EDIT[0]) == 1
