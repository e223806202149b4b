# The convergence campaign around N = 14 for sunflower oil: the only liquid whose N = 14 P_diss
# is outside 15 % of the paper's N = 80 (-19 %), and the one whose paper values follow a
# convergence law (P = 6.15 - 21.6/N through its N = 40/60/80: 4.35 W at N = 12, 4.61 W at
# N = 14, 4.88 W at N = 17). N = 12 tells whether the swirl (planar at N = 10, swirling at N = 14)
# is there already and gives a second swirling N for a trend of our own; N = 17 tests the law
# above N = 14. The same case and model as config/convergence.yaml (2h = 3.3 dx, every other rule
# auto), two threads per run, one run at a time (N = 12: 6,912 fluid particles, about 40-60 min
# a run on the 2-core machine; N = 17: 19,652, about 1.5-3 h). One run:
#   snakemake --cores 2 results_sunflower/convergence/summaries/sunflower_oil_N12_r0.json \
#       --config convergence_config=config/convergence_sunflower.yaml results=results_sunflower
# or all four: snakemake convergence --cores 2 --config convergence_config=... results=...
liquids: [sunflower_oil]
resolutions: [12, 17]
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
model: {kernel_support: 3.3}
realizations: 2
threads_per_run: 2
