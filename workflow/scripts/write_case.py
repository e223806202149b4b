# Snakemake script: write (and validate) one case file: a campaign (liquid, N) job or a study run.
from _bootstrap import sm  # first: the job's log, this repository's solver on sys.path

import yaml

from solver.case import resolve

raw = sm.params.raw
resolve(raw)
with open(sm.output[0], "w", encoding="utf-8") as fh:
    yaml.safe_dump(raw, fh, sort_keys=False)
