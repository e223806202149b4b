# Picked up automatically by snakemake, also beside --profile profiles/slurm (and it overrides
# that profile): only settings that suit every executor belong here. Local runs give the cores
# on the command line (snakemake --cores 2): a `cores:` here would also cap the threads of every
# cluster job (Snakemake constrains a job's threads by --cores even for remote jobs).
# Keep going past a failed case, rerun jobs left incomplete by an interruption.
keep-going: true
rerun-incomplete: true
printshellcmds: true
