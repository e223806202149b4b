# Snakemake script: one run's row of the realizations table (JSON).
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

from solver.post.campaign import RunFileError, summarise_run, write_json  # noqa: E402

a = sm.params.analysis
spec = dict(sm.params.spec)
try:
    row = summarise_run(sm.input.h5, spec["liquid"], int(spec["N"]), a["window_periods"],
                        a["swirl_ratio"], a["swirl_persist"], benchmark=sm.input.benchmark,
                        spec=spec, regime=a.get("regime") or {},
                        quasi_periodic_tolerance=a.get("quasi_periodic_tolerance", 0.1))
except RunFileError as exc:
    print(f"summarise: {exc}")
    raise SystemExit(1)
write_json(row, sm.output[0])
