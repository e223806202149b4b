# Snakemake script: one study run's row (JSON): P_diss, input power, closure, swirl, cost.
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

from solver.post.campaign import write_json  # noqa: E402
from solver.post.study import run_row  # noqa: E402

write_json(run_row(sm.input.h5, sm.wildcards.sname, sm.params.knobs, sm.params.study,
                   benchmark=sm.input.benchmark), sm.output[0])
