# Local runs (picked up automatically by snakemake): both cores, keep going past a failed case,
# rerun jobs left incomplete by an interruption.
cores: 2
keep-going: true
rerun-incomplete: true
printshellcmds: true
