# Snakemake script: trade-off table, Pareto figure, convergence, stability map, summary.
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import json  # noqa: E402

from solver.post.study import write_study_reports  # noqa: E402

trade = [json.load(open(p, encoding="utf-8")) for p in sm.input.trade]
stab = [json.load(open(p, encoding="utf-8")) for p in sm.input.stab]
write_study_reports(trade, stab, sm.params.study, sm.output.csv, sm.output.fig,
                    sm.output.stability, sm.output.md)
