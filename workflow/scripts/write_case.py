# Snakemake script: write the case file of one (liquid, N) job.
import yaml

from solver.case import resolve

raw = snakemake.params.raw  # noqa: F821
resolve(raw)
with open(snakemake.output[0], "w", encoding="utf-8") as fh:  # noqa: F821
    yaml.safe_dump(raw, fh, sort_keys=False)
