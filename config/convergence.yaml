# Convergence campaign toward the seed paper's Table II (`snakemake convergence --cores 2`): the
# paper's case (85 forcing periods with a 15-period ramp, P_diss over the last 20), the four
# liquids at N = 5, 7, 10 and glycerin (planar, not chaotic) also at N = 12, with the default
# (auto) model rules; K = 3 realizations at N <= 7, K = 2 at N >= 10. Written under
# <results>/convergence: convergence.csv, convergence.md, figures/convergence.png.
# Its keys replace the campaign's (config/config.yaml); docs/campaign.md "Convergence campaign".
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [5, 7, 10]
resolutions_per_liquid: {glycerin: [5, 7, 10, 12]}
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
realizations: 3
realizations_per_resolution: {10: 2, 12: 2}
