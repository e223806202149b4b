"""The convergence report over several campaigns' summaries (e.g. the committed N = 5-12
campaign and the N = 14 runs of config/convergence_n14.yaml, which finish one run at a time).

usage: python benchmarks/convergence_merge.py OUT_DIR SUMMARIES_DIR [SUMMARIES_DIR ...]

Reads every summaries/*.json of the given folders (a run's summary is written when it ends, so
only finished runs count), pools them per (liquid, N) as the campaign's `tables` step does, and
writes OUT_DIR/convergence.{md,csv}, OUT_DIR/dissipation.csv and OUT_DIR/convergence.png, the
report of `snakemake convergence` (P_diss per N with its 95 % CI and K, the paper's N = 40/60/80,
observed order, Richardson, GCI, the regime against the paper's, and Table II at each liquid's
finest N with K >= 2), and OUT_DIR/pdiss_vs_re.png (the campaign's P_diss-vs-Re figure, every N).
"""
import glob
import json
import os
import sys

from solver.post.fidelity import convergence_figure, convergence_markdown, convergence_table
from solver.post.paper import PAPER_P_DISS
from solver.post.plots import pdiss_vs_re
from solver.post.tables import dissipation_table


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    out, folders = argv[1], argv[2:]
    paths = []
    for folder in folders:
        found = sorted(glob.glob(os.path.join(folder, "*.json")))
        if not found:
            sys.exit(f"convergence_merge: no summaries (*.json) in '{folder}'")
        paths += found
    rows = [json.load(open(p, encoding="utf-8")) for p in paths]
    os.makedirs(out, exist_ok=True)
    df = dissipation_table(rows)
    df.to_csv(os.path.join(out, "dissipation.csv"), index=False)
    table = convergence_table(df)
    table.to_csv(os.path.join(out, "convergence.csv"), index=False)
    note = ("Summaries: " + ", ".join(f"`{f}`" for f in folders)
            + f" ({len(rows)} runs; `python benchmarks/convergence_merge.py`).")
    with open(os.path.join(out, "convergence.md"), "w", encoding="utf-8") as fh:
        fh.write(convergence_markdown(table, wall_note=note))
    convergence_figure(table, os.path.join(out, "convergence.png"))
    pdiss_vs_re(df, PAPER_P_DISS, os.path.join(out, "pdiss_vs_re.png"))
    print(f"{len(rows)} summaries -> {out}/convergence.md, convergence.csv, convergence.png, "
          "pdiss_vs_re.png")


if __name__ == "__main__":
    main(sys.argv)
