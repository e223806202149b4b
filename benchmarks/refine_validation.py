"""Refined runs against full runs at the same N (docs/validation.md, "Refinement"): the P_diss of
the window, the regime, the swirl onset and sense, the energy closure and the wall time of each
refined run, beside the committed full runs' summaries of the same liquid and N with the mean
and 95 % confidence interval of their P_diss.

    python benchmarks/refine_validation.py SUMMARIES_DIR REFINED.h5 [REFINED.h5 ...]
        [--window 20] [--parent-wall SECONDS ...] [--json OUT.json]

SUMMARIES_DIR holds the campaign's per-run JSON summaries (e.g.
reference_results/convergence_n14/summaries); the liquid of a refined run is read from its case.
``--parent-wall``: the wall time of each refined run's parent up to the switch (one per run, in
order), to give the wall time of the refined path.
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os

import h5py
import numpy as np
import yaml


def _ci95(values):
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return math.nan
    from solver.post.ensembles import t975
    return float(t975(len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))


def main(argv=None):
    from solver.post.summary import summarise_run
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("summaries")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--window", type=float, default=20.0)
    ap.add_argument("--parent-wall", type=float, nargs="*", default=[])
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    out = []
    print("| run | N (from) | switch | regime | onset | sense | P_diss [W] | full runs' P_diss "
          "(mean ± 95 % CI) | inside? | closure | wall: refined (+ parent to switch) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for i, path in enumerate(a.runs):
        with h5py.File(path, "r") as f:
            case = yaml.safe_load(f.attrs["case_yaml"])
            attrs = dict(f.attrs)
        liquid, n = case["liquid_name"], int(case["resolution"])
        row = summarise_run(path, liquid, n, window_periods=a.window)
        full = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(
            a.summaries, f"{liquid}_N{n}_r*.json")))]
        pd = [r["P_diss_W"] for r in full if r.get("status") == "complete"]
        mean, ci = (float(np.mean(pd)), _ci95(pd)) if pd else (math.nan, math.nan)
        inside = abs(row["P_diss_W"] - mean) <= ci if pd and ci == ci else None
        wall = float(attrs.get("wall_seconds", math.nan))
        pw = a.parent_wall[i] if i < len(a.parent_wall) else math.nan
        print(f"| {os.path.basename(path)} | {n} ({int(attrs.get('parent_resolution', -1))}) | "
              f"{float(attrs.get('parent_time', math.nan)) / case['period']:.1f} T | "
              f"{row['regime']} | {row['swirl_onset_T']:.1f} T | {row['swirl_direction']} | "
              f"{row['P_diss_W']:.3f} | {mean:.3f} ± {ci:.3f} ({', '.join(f'{p:.2f}' for p in pd)}) "
              f"| {inside} | {100 * row['closure_error']:.3f} % | {wall:.0f} s"
              + (f" (+ {pw:.0f} s = {wall + pw:.0f} s)" if pw == pw else "") + " |")
        out.append({"run": path, "liquid": liquid, "N": n, **{k: row[k] for k in (
            "P_diss_W", "regime", "swirl_onset_T", "swirl_direction", "closure_error")},
            "full_P_diss_W": pd, "full_mean_W": mean, "full_ci95_W": ci, "inside_ci": inside,
            "wall_seconds": wall, "parent_wall_seconds": pw,
            "full_wall_seconds": [r.get("wall_seconds") for r in full]})
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
