# The seed paper's matrix: four liquids x N = 40, 60, 80, 85 forcing periods, 15-period ramp.
# For a cluster: snakemake --configfile config/paper.yaml --profile profiles/slurm
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [40, 60, 80]
tank: {length: 0.5901, width: 0.5901, height: 0.6}
fill_height: 0.2998
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
duration_periods: 85
# The paper's kernel support 2h = 2.7 dx, as the paper ran it (the auto rule would take 3.3 dx at
# N = 40-80 from the period-error law extrapolated beyond its measured N = 5-12, at 1.4x the cost;
# docs/validation.md "Numerical natural frequency and damping").
model: {kernel_support: 2.7}
model_per_liquid: {}
output: {sample_every_periods: 0.025}
analysis: {window_periods: 20, swirl_ratio: 0.3, swirl_persist: 3}
threads_per_run: 16
# One run per case, as the paper: each N = 80 run is ~90 h on 16 threads of CPU by the
# cost model (its speed-up beyond 2 threads is not measured); raise K where
# the budget allows (the runs of a case share the settled state and run in parallel).
realizations: 1
results: results/paper
# What run_case asks SLURM for (solver.runtime.cost; `snakemake -n ...` prints the table): the cost model's
# wall time and peak memory times the safety factors; a run longer than the partition's longest
# job is split into submissions that resume from the checkpoint; no run may need more than a node.
cluster: {runtime_safety: 2.0, memory_safety: 1.5, max_runtime_hours: 72, node_memory_gb: 64}
