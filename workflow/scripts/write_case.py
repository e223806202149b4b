# Snakemake script: write (and validate) one case file: a campaign (liquid, N) job or a study run.
import sys
from pathlib import Path

sm = snakemake  # noqa: F821
sys.stdout = sys.stderr = open(sm.log[0], "w", encoding="utf-8", buffering=1)  # into the job's log
sys.path.insert(0, str(Path(sm.scriptdir).resolve().parents[1]))  # this repository's solver

import yaml  # noqa: E402

from solver.case import resolve  # noqa: E402

raw = sm.params.raw
resolve(raw)
with open(sm.output[0], "w", encoding="utf-8") as fh:
    yaml.safe_dump(raw, fh, sort_keys=False)
