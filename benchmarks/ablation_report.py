"""Table of the oils' ablation runs (config/ablation_oils.yaml, benchmarks/ablation_oils.sh).

usage: python benchmarks/ablation_report.py RESULTS_DIR [RESULTS_DIR ...] OUT.md [--keep OLD.csv]

RESULTS_DIR is the `settings` folder the ablation wrote (results_ablation/settings): for every
finished run (runs/*.h5 with its summary) one row: liquid, variant, realization, the regime and
swirl onset, P_diss over the last 20 periods and its split (molecular, eddy, numerical; ν_t/ν as
P_eddy/P_molecular), the work of the forcing in stage II, and the wall time of the run.
OUT.md gets the table, OUT.csv the same rows.  ``--keep OLD.csv`` (a table this script wrote
before) keeps its rows of runs whose HDF5 files are gone; a run found again replaces its old row.
"""
import glob
import json
import math
import os
import sys

import pandas as pd

from solver.api import load
from solver.post.energy import dissipation_rate
from solver.post.summary import dissipation_split


def rows(folder):
    out = []
    for path in sorted(glob.glob(os.path.join(folder, "summaries", "*.json"))):
        name = os.path.splitext(os.path.basename(path))[0]
        h5 = os.path.join(folder, "runs", name + ".h5")
        if not os.path.exists(h5):
            continue
        with open(path, encoding="utf-8") as fh:
            sm = json.load(fh)
        r = load(h5)
        s, period = r.series, float(r.case["period"])
        window = float(sm.get("window_T", 20.0)) * period
        split = dissipation_split(s["t"], s, window, r.case)
        bench = os.path.join(folder, "benchmarks", name + ".tsv")
        wall = (float(pd.read_csv(bench, sep="\t")["s"].iloc[0]) if os.path.exists(bench)
                else float(r.attrs.get("wall_seconds", math.nan)))
        out.append({
            "liquid": sm["liquid"], "N": sm.get("N"), "variant": sm.get("variant"), "run": name,
            "regime": sm.get("regime"), "swirl_onset_T": sm.get("swirl_onset_T"),
            "P_diss_W": sm.get("P_diss_W"), "P_molecular_W": split["P_molecular_W"],
            "P_eddy_W": split["P_eddy_W"],
            "P_numerical_W": dissipation_rate(s["t"], s["E_N"], window),
            "nu_t_over_nu": split["nu_t_over_nu"], "eddy_wall_share": split.get("eddy_wall_share"),
            "W_NF_II_J": sm.get("W_NF_II_J"),
            "turbulence": r.case.get("turbulence"), "boundary": r.case.get("boundary"),
            "kernel_support": (r.case.get("model") or {}).get("kernel_support"),
            "t_end_T": float(s["t"][-1]) / period, "wall_s": wall,
        })
    return pd.DataFrame(out)


def main(argv):
    keep = None
    if "--keep" in argv:
        k = argv.index("--keep")
        if k + 1 >= len(argv):
            raise SystemExit("--keep: give the CSV of an earlier table")
        keep, argv = argv[k + 1], argv[:k] + argv[k + 2:]
    if len(argv) < 2:
        raise SystemExit(__doc__.strip().splitlines()[2])
    *folders, out = argv
    df = pd.concat([rows(f) for f in folders], ignore_index=True)
    if keep is not None:
        old = pd.read_csv(keep)
        old = old[~old["run"].isin(df["run"])] if not df.empty else old
        df = pd.concat([old, df], ignore_index=True)
        df["variant"] = df["variant"].astype(object).where(df["variant"].notna(), None)
    if df.empty:
        raise SystemExit(f"{', '.join(folders)}: no finished runs")
    df = df.sort_values(["liquid", "N", "variant", "run"])
    cols = ["liquid", "N", "variant", "run", "turbulence", "boundary", "kernel_support", "regime",
            "swirl_onset_T", "P_diss_W", "P_molecular_W", "P_eddy_W", "P_numerical_W",
            "nu_t_over_nu", "eddy_wall_share", "W_NF_II_J", "t_end_T", "wall_s"]
    with open(out, "w", encoding="utf-8") as fh:
        fh.write(df[cols].to_markdown(index=False, floatfmt=".4g") + "\n")
    df[cols].to_csv(os.path.splitext(out)[0] + ".csv", index=False)
    print(df[cols].to_string(index=False))


if __name__ == "__main__":
    main(sys.argv[1:])
