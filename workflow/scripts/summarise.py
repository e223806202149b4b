# Snakemake script: one run's row of the realizations table (JSON).
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

from solver.post.defaults import QUASI_PERIODIC_TOLERANCE
from solver.post.runs import RunFileError
from solver.post.summary import summarise_run
from solver.post.tables import write_json

a = sm.params.analysis
spec = dict(sm.params.spec)
try:
    row = summarise_run(sm.input.h5, spec["liquid"], int(spec["N"]), a["window_periods"],
                        a["swirl_ratio"], a["swirl_persist"], benchmark=sm.input.benchmark,
                        spec=spec, regime=a.get("regime") or {},
                        quasi_periodic_tolerance=a.get("quasi_periodic_tolerance",
                                                             QUASI_PERIODIC_TOLERANCE))
except RunFileError as exc:
    print(f"summarise: {exc}")
    raise SystemExit(1)
write_json(row, sm.output[0])
