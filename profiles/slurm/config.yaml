# SLURM cluster (needs: pip install snakemake-executor-plugin-slurm, or the [cluster] extra).
#   snakemake --configfile config/paper.yaml --profile profiles/slurm [--use-conda]
# Per-rule resources: run_case asks for runtime (minutes per submission) and mem_mb from the
# solver's cost model (solver.cost.scheduler_request, config key `cluster`: safety factors, the
# partition's longest job, the node memory); every dry run prints the table of requests first.
# The threads of a run (SLURM --cpus-per-task) are the config's threads_per_run.
# Set your account/partition below or with --default-resources.
executor: slurm
# At most this many jobs are queued at once: a 200-run sweep or ensemble is fed to the scheduler
# 12 at a time instead of flooding it. On clusters that prefer job arrays, add (tried only as a
# dry run here):  slurm-array-jobs: run_case   and   slurm-array-limit: 100
jobs: 12
keep-going: true
rerun-incomplete: true
latency-wait: 60
# A run longer than cluster.max_runtime_hours needs several submissions: SLURM sends SIGTERM to
# the job at its time limit, the solver writes its checkpoint (it also writes one every
# output.checkpoint_every_seconds) and exits, Snakemake sees the job fail and resubmits it, and
# the retry resumes the run from the checkpoint (<run>.h5.ckpt, not a declared output, so it is
# kept). retries must be at least the largest `submissions` of the table minus one; the margin
# also covers a node failure. (A run that fails for another reason is retried as often.)
retries: 10
default-resources:
  slurm_partition: "compute"
  runtime: 30
  mem_mb: 2000
