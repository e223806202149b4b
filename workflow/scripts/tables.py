# Snakemake script: <results>/tables/dissipation.{csv,md} and cases.csv.
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import json  # noqa: E402

from solver.campaign import cases_table, dissipation_table, markdown_table  # noqa: E402

rows = [json.load(open(p, encoding="utf-8")) for p in sm.input]
df = dissipation_table(rows)
df.to_csv(sm.output.csv, index=False)
show = df[["liquid", "N", "status", "Re", "P_diss_W", "P_input_W", "closure_error",
           "P_diss_paper_W", "rel_diff_paper", "swirl_onset_T", "swirl_direction", "t_end_T",
           "wall_seconds"]]
with open(sm.output.md, "w", encoding="utf-8") as fh:
    fh.write("# Dissipation rate in the quasi-periodic window (seed paper Table II analogue)\n\n")
    fh.write(f"P_diss: least-squares slope of E_diss over the last "
             f"{df['window_T'].iloc[0]:g} forcing periods; P_input: mean power of the non-inertial "
             "forces over the same window; closure_error: |E_diss - (W_NF - Delta E_M)| / E_diss at "
             "the end; Re = sqrt(gH) H / nu (the paper prints half of it); P_diss_paper_W: the "
             "paper's Table II at the same N where it has one (N = 40, 60, 80).\n\n")
    fh.write(markdown_table(show))
    failed = df[df["status"] != "complete"]
    if len(failed):
        fh.write("\nNot complete: " + "; ".join(f"{r.liquid} N = {r.N}: {r.status} ({r.note})"
                                               for r in failed.itertuples()) + "\n")
cases_table(sm.params.config).to_csv(sm.output.cases, index=False)
