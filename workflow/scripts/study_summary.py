# Snakemake script: one study run's row (JSON): P_diss, input power, closure, swirl, cost.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from solver.post.tables import write_json
from solver.post.study import run_row

write_json(run_row(sm.input.h5, sm.wildcards.sname, sm.params.knobs, sm.params.study,
                   benchmark=sm.input.benchmark), sm.output[0])
