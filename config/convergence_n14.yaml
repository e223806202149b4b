# The convergence campaign (config/convergence.yaml) one resolution further: N = 14 for the three
# liquids that swirl in the paper (water, sunflower oil, castor oil), K = 2, the same case and the
# same model (2h = 3.3 dx, every other rule auto), two threads per run (an N = 14 run is 10,976
# fluid particles and 50-85 min of running on the 2-core machine with both cores; docs/performance.md).
# Run it with the committed convergence results beside it:
#   snakemake convergence --cores 2 --config convergence_config=config/convergence_n14.yaml results=results_n14
liquids: [water, sunflower_oil, castor_oil]
resolutions: [14]
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
model: {kernel_support: 3.3}
realizations: 2
threads_per_run: 2
