# Refinement validated off Table II: the convergence campaign's case and model at N = 14
# for the three liquids that swirl, each realization refined from its own N = 12 run at 55 T
# (campaign key refine), to compare with the committed full N = 14 runs
# (reference_results/convergence_n14) over the same window. The N = 12 runs are rows of their own
# (to the end, with a snapshot at 55 T). Run it as
#   snakemake convergence --cores 2 --config convergence_config=config/refine_validation.yaml results=results_refine
liquids: [water, sunflower_oil, castor_oil]
resolutions: [14]
refine: {all: {from: 12, at_periods: 55}}
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
model: {kernel_support: 3.3}
output: {sample_every_periods: 0.05}
realizations: 2
threads_per_run: 2
