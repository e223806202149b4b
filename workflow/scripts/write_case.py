# Snakemake script: write the case file of one (liquid, N) job.
from solver.campaign import write_case

write_case(snakemake.params.config, snakemake.wildcards.liquid, int(snakemake.wildcards.N),  # noqa: F821
           snakemake.output[0])  # noqa: F821
