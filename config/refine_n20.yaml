# The paper's case at N = 20 for the price of its window (campaign key refine), as the committed
# runs of reference_results/refine were made: the two oils refined from their N = 14 runs at 55 T
# (castor oil's N = 12 run is still planar at 55 T, its N = 14 run swirls), water and glycerin from
# their N = 12 runs (in the regime by then); sunflower oil with two realizations, the others one.
# The coarse runs are rows of their own (to the end, with a snapshot at 55 T). Run it as
#   snakemake convergence --cores 2 --config convergence_config=config/refine_n20.yaml results=results_n20
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [20]
refine:
  sunflower_oil: {from: 14, at_periods: 55}
  castor_oil: {from: 14, at_periods: 55}
  water: {from: 12, at_periods: 55}
  glycerin: {from: 12, at_periods: 55}
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
model: {kernel_support: 3.3}
output: {sample_every_periods: 0.05}
realizations: 1
realizations_per_liquid: {sunflower_oil: 2}
threads_per_run: 2
