# The swirl band of the coarse oils: sigma/sigma1 in {0.95, 0.975, 1.0, 1.025, 1.05} at the
# paper's amplitude (A/L = 0.0156), N = 7, two realizations, 85 periods (P_diss and the regime
# over the last 20), the default model (LES, no-slip walls, the auto support):
#   snakemake regimes --configfile config/swirl_band_oils.yaml --cores 2
# 20 runs of ~10 min on one thread each. Is the band of swirling forcing frequencies missing at
# this resolution, or shifted?
results: results_swirl_band
regimes:
  liquids: [castor_oil, sunflower_oil]
  resolutions: [7]
  model: {kernel_support: auto}
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
  duration_periods: 85
  analysis: {window_periods: 20}
  sweep:
    frequency_ratios: [0.95, 0.975, 1.0, 1.025, 1.05]
    amplitude_ratios: [0.0156]
  realizations: 2
