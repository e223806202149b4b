# SLURM cluster (needs: pip install snakemake-executor-plugin-slurm).
#   snakemake --configfile config/paper.yaml --profile profiles/slurm
# Per-rule resources: run_case asks runtime/mem_mb from the case size (workflow/rules/campaign.smk);
# set your account/partition below or with --default-resources.
executor: slurm
jobs: 12
keep-going: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  slurm_partition: "compute"
  runtime: 30
  mem_mb: 2000
set-threads:
  run_case: 16
