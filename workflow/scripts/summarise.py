# Snakemake script: one run's row of the dissipation table (JSON).
from solver.campaign import summarise_run, write_json

sm = snakemake  # noqa: F821
a = sm.params.analysis
row = summarise_run(sm.input.h5, sm.wildcards.liquid, int(sm.wildcards.N), a["window_periods"],
                    a["swirl_ratio"], a["swirl_persist"], benchmark=sm.input.benchmark)
write_json(row, sm.output[0])
