# Default campaign: the seed paper's tank, forcing and four liquids, at resolutions a 2-core
# machine can afford in about half an hour (config/README.md documents every key).
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [5, 7]
tank: {length: 0.5901, width: 0.5901, height: 0.6}
fill_height: 0.2998
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
# The paper runs 85 periods; 70 keep the 15-period ramp, all five Fig. 3 instants (up to 63.25 T)
# and a 20-period quasi-periodic window (50-70 T) inside a ~30-minute budget on 2 cores.
duration_periods: 70
model: {}
model_per_liquid: {}
output: {sample_every_periods: 0.05}
analysis: {window_periods: 20, swirl_ratio: 0.3, swirl_persist: 3}
threads_per_run: 1
results: results
