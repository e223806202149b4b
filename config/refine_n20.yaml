# The paper's case at N = 20 for the price of its window: every liquid refined from its
# N = 14 run at 55 T (campaign key refine); sunflower oil with two realizations, the others one.
# The N = 14 runs are rows of their own (to the end, with a snapshot at 55 T). Run it as
#   snakemake convergence --cores 2 --config convergence_config=config/refine_n20.yaml results=results_n20
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [20]
refine: {all: {from: 14, at_periods: 55}}
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
model: {kernel_support: 3.3}
output: {sample_every_periods: 0.05}
realizations: 1
realizations_per_liquid: {sunflower_oil: 2}
threads_per_run: 2
