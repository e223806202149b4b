"""Compare the two refinement methods (start_from.method: lattice, split) on one parent instant:
the jump each makes and the noise of the first steps (docs/model.md, "Refinement of a running
flow").

    python benchmarks/refine_methods.py PARENT.h5 --at SECONDS --resolution N [--periods P]
        [--threads T] [--out DIR]

Runs ``sph-slosh refine`` with each method for P periods (default 1) after the instant and
prints, per method: particles, the jumps of E_K (%), E_P and E_M (J), the numerical dissipation
E_N over the first quarter period against the parent's over the same quarter (a measure of the
noise the fine state starts with: the density diffusion and shifting spend it), the density
band rho_max - rho_min of the first samples against the parent's, the mean kinetic energy over
the refined span against the parent's over the same span (whether the jump feeds the flow), and
the wall time.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import h5py
import numpy as np


def _quarter(ts, t0, period, name):
    t = ts["t"][()]
    i0 = int(np.searchsorted(t, t0 - 1e-9 * period))
    i1 = int(np.searchsorted(t, t0 + 0.25 * period - 1e-9 * period))
    v = ts[name][()]
    return float(v[min(i1, len(v) - 1)] - v[i0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("parent")
    ap.add_argument("--at", type=float, required=True)
    ap.add_argument("--resolution", type=int, required=True)
    ap.add_argument("--periods", type=float, default=1.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="refine_methods")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    with h5py.File(a.parent, "r") as f:
        import yaml
        period = float(yaml.safe_load(f.attrs["case_yaml"])["period"])
        tp = f["timeseries"]
        eN_parent = _quarter(tp, a.at, period, "E_N")
        k = int(np.searchsorted(tp["t"][()], a.at - 1e-9 * period))
        band_parent = float(np.max(tp["rho_max"][k:k + 5] - tp["rho_min"][k:k + 5]))
        t_p = tp["t"][()]
        span = (t_p >= a.at - 1e-9 * period) & (t_p <= a.at + a.periods * period + 1e-9 * period)
        ek_parent = float(np.mean(tp["E_K"][()][span])) if span.sum() > 1 else float("nan")
    print(f"parent {a.parent} at t = {a.at:.6g} s: E_N over the next quarter period "
          f"{eN_parent:.4g} J, density band {band_parent:.4g} kg/m^3, mean E_K over the next "
          f"{a.periods:g} T {ek_parent:.4g} J")
    print("| method | particles | E_K jump | E_P jump [J] | E_M jump [J] | E_N first T/4 [J] | "
          "density band first samples [kg/m^3] | mean E_K over the span [J] | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for method in ("lattice", "split"):
        out = os.path.join(a.out, f"{method}.h5")
        for p in (out, out.replace(".h5", ".xdmf")):
            if os.path.exists(p):
                os.remove(p)
        t0 = time.time()
        r = subprocess.run([sys.executable, "-m", "solver", "refine", a.parent, "--resolution",
                            str(a.resolution), "--at", str(a.at), "-o", out, "--threads",
                            str(a.threads), "--quiet", "--set",
                            f"end_time={a.at + a.periods * period}", "--set",
                            f"start_from.method={method}"], capture_output=True, text=True)
        wall = time.time() - t0
        if r.returncode != 0:
            print(f"| {method} | failed: {r.stderr.strip().splitlines()[-1]} |")
            continue
        with h5py.File(out, "r") as f:
            at = f.attrs
            ts = f["timeseries"]
            kk = int(at["parent_samples"])
            dK = at["refine_E_K_fine"] / at["refine_E_K_coarse"] - 1.0
            dP = at["refine_E_P_fine"] - at["refine_E_P_coarse"]
            band = float(np.max(ts["rho_max"][kk:kk + 5] - ts["rho_min"][kk:kk + 5]))
            print(f"| {method} | {at['refine_n']:,} | {100 * dK:+.1f} % | {dP:+.4g} | "
                  f"{dP + at['refine_E_K_fine'] - at['refine_E_K_coarse']:+.4g} | "
                  f"{_quarter(ts, a.at, period, 'E_N'):.4g} | {band:.4g} | "
                  f"{float(np.mean(ts['E_K'][kk:])):.4g} | {wall:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
