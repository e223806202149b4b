# Snakemake script: trade-off table, Pareto figure, convergence, stability map, summary.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import json

from solver.post.study import write_study_reports

trade = [json.load(open(p, encoding="utf-8")) for p in sm.input.trade]
stab = [json.load(open(p, encoding="utf-8")) for p in sm.input.stab]
write_study_reports(trade, stab, sm.params.study, sm.output.csv, sm.output.fig,
                    sm.output.stability, sm.output.md)
