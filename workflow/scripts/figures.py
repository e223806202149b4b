# Snakemake script: the campaign figures (seed paper Figs. 2, 4, 5, 6, 7).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import pandas as pd  # noqa: E402

from solver.post import plots  # noqa: E402
from solver.post.campaign import PAPER_P_DISS, read_run  # noqa: E402

runs = {}  # one run per (liquid, N): realization 0 of an ensemble (its name says which)
for path in sm.input.runs:
    series, attrs, case = read_run(path)
    if len(series.get("t", [])) < 2:
        continue
    runs[(case["liquid_name"], int(case["resolution"]))] = (series, case)
table = pd.read_csv(sm.input.table)
out = dict(zip(sm.params.figures, sm.output))  # figure name -> output file
plots.energy_histories(runs, out["energy_histories"])
plots.force_histories(runs, out["force_histories"])
plots.force_orbits(runs, out["force_orbits"])
plots.energy_budget(runs, out["energy_budget"])
plots.pdiss_vs_re(table, PAPER_P_DISS, out["pdiss_vs_re"])
