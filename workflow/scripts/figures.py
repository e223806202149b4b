# Snakemake script: the campaign figures (seed paper Figs. 2, 4, 5, 6, 7).
# A run without samples (it failed at once) is left out; without any run each figure says so.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import pandas as pd

from solver.post import plots
from solver.post.paper import PAPER_P_DISS
from solver.post.runs import read_run

runs = {}  # one run per (liquid, N): realization 0 of an ensemble (its name says which)
for path in sm.input.runs:
    series, attrs, case = read_run(path)
    if len(series.get("t", [])) < 2:
        print(f"figures: {path}: no time series ({attrs.get('status')}), left out of the figures")
        continue
    runs[(case["liquid_name"], int(case["resolution"]))] = (series, case)
table = pd.read_csv(sm.input.table)
out = dict(zip(sm.params.figures, sm.output))  # figure name -> output file
plots.energy_histories(runs, out["energy_histories"])
plots.force_histories(runs, out["force_histories"])
plots.force_orbits(runs, out["force_orbits"], window_periods=sm.params.window)
plots.energy_budget(runs, out["energy_budget"])
plots.pdiss_vs_re(table, PAPER_P_DISS, out["pdiss_vs_re"])
