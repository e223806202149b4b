# Snakemake script: the campaign figures (seed paper Figs. 2, 4, 5, 6, 7).
import os

import pandas as pd

from solver import plots
from solver.campaign import PAPER_P_DISS, read_run

sm = snakemake  # noqa: F821
runs = {}
for path in sm.input.runs:
    series, attrs, case = read_run(path)
    if len(series.get("t", [])) < 2:
        continue
    runs[(case["liquid_name"], int(case["resolution"]))] = (series, case)
table = pd.read_csv(sm.input.table)
folder = sm.params.folder
plots.energy_histories(runs, os.path.join(folder, "energy_histories.png"))
plots.force_histories(runs, os.path.join(folder, "force_histories.png"))
plots.force_orbits(runs, os.path.join(folder, "force_orbits.png"))
plots.energy_budget(runs, os.path.join(folder, "energy_budget.png"))
plots.pdiss_vs_re(table, PAPER_P_DISS, os.path.join(folder, "pdiss_vs_re.png"))
