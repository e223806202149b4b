# Convergence campaign toward the seed paper's Table II (`snakemake convergence --cores 2`): the
# paper's case (85 forcing periods with a 15-period ramp, P_diss over the last 20), the four
# liquids at N = 5, 7, 10 and glycerin (planar, not chaotic) also at N = 12, with the default
# (auto) model rules except the kernel support (below); K = 3 realizations at N <= 7, K = 2 at N = 10, K = 1 for glycerin at N = 12
# (a planar, periodic flow: its three realizations span 0.5 % at N = 7, 4 % at N = 5). 33 runs,
# about 13 core-hours by the cost model (6.6 h on 2 cores here; an N = 10 run is 56 min, glycerin
# at N = 12 two hours). Written under
# <results>/convergence: convergence.csv, convergence.md, figures/convergence.png.
# Its keys replace the campaign's (config/config.yaml); docs/campaign.md "Settings and convergence toward Table II".
liquids: [water, sunflower_oil, castor_oil, glycerin]
resolutions: [5, 7, 10]
resolutions_per_liquid: {glycerin: [5, 7, 10, 12]}
duration_periods: 85
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
analysis: {window_periods: 20}
# One kernel support for every N: the observed order and the Richardson estimate assume one
# discretisation family, and auto would switch from 3.0 dx (N <= 7) to 3.3 dx (N >= 8). 3.3 dx is
# the auto choice at N = 10-12, where the comparison with the paper is made; the other model
# rules (wall, LES, shifting, c0) stay auto.
model: {kernel_support: 3.3}
realizations: 3
realizations_per_resolution: {10: 2, 12: 1}
