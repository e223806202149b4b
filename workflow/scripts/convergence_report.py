# Snakemake script: <results>/convergence/convergence.{csv,md} and figures/convergence.png from
# the convergence matrix's dissipation table (solver/post/fidelity.py).
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import pandas as pd

from solver.post.fidelity import convergence_figure, convergence_markdown, convergence_table

table = convergence_table(pd.read_csv(sm.input[0]))
table.to_csv(sm.output.csv, index=False)
with open(sm.output.md, "w", encoding="utf-8") as fh:
    fh.write(convergence_markdown(table))
convergence_figure(table, sm.output.fig)
