# Default campaign: the seed paper's tank, forcing and four liquids, at resolutions a 2-core
# machine can afford, three realizations of each case (docs/campaign.md documents every key).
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
# The flow is chaotic from ~7 T on: every case is run K times, the runs differing only in the
# transverse seed (realization k: eps (1 + 0.001 k)); the tables give the mean, its 95 %
# confidence interval and the spread. K = 3 triples the cost of K = 1.
realizations: 3
threads_per_run: 1
# Output folder (git-ignored; the committed reference run of this file is in reference_results/).
results: results
# Settled states shared by the runs (the solver's --settle-cache): null = <results>/settled,
# a folder, or false (settle every run from the lattice).
settle_cache: null
# Regime map (`snakemake regimes --cores 2`, ~20 minutes here): water in the paper's tank, swept
# in forcing frequency (sigma/sigma1 of the linear theory) and amplitude (A/L; the paper's is
# 0.0156), at N = 5 with 2h = 3.0 dx (the cheapest setting whose mode-(1,0) period error is under
# 1 %, docs/campaign.md "Forcing sweeps and regimes"), 50 periods after a 5-period ramp, the
# regime judged over the last 15, two realizations per point. Written under <results>/regimes.
regimes:
  liquids: [water]
  resolutions: [5]
  model: {kernel_support: 3.0}
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 5}
  duration_periods: 50
  analysis: {window_periods: 15}
  sweep:
    frequency_ratios: [0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15]
    amplitude_ratios: [0.0078, 0.0156, 0.03]
  realizations: 2
# Settings comparison (`snakemake settings --cores 2`): every liquid at N = 6, the
# paper's forcing and 15-period ramp, 40 periods (P_diss over the last 20), two realizations
# per variant; each variant's P_diss is compared with the seed paper's N = 80 value. Written
# under <results>/settings (tables/settings.csv, settings.md).
settings:
  resolutions: [6]
  # frozen as it ran: the oils' wall as the auto rule gave it before this comparison (free-slip at
  # N = 6); its `no_slip` row is what the wall rule of 0.3.0 now chooses for them
  model_per_liquid: {sunflower_oil: {boundary: free-slip}, castor_oil: {boundary: free-slip}}
  duration_periods: 40
  analysis: {window_periods: 20}
  realizations: 2
  variants:
    default: {}
    support_2.7: {kernel_support: 2.7}
    support_3.3: {kernel_support: 3.3}
    shifting_off: {shifting: false}
    c0_x0.7: {sound_speed_factor: 0.7}
    no_slip: {boundary: no-slip}
# Speed/accuracy study and stability map (`snakemake study --cores 2`): one liquid, a
# short window of the paper's case, swept in resolution and in the numerical knobs.
study:
  liquid: sunflower_oil
  # the study's base keeps the paper's 2h = 2.7 dx (its committed run predates the auto support
  # rule, which would give 3.0-3.3 dx at N = 4-8); support_* variants vary it
  model: {kernel_support: 2.7}
  forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 4}
  duration_periods: 12
  window_periods: 4
  base_resolution: 6
  resolutions: [4, 5, 6, 7, 8]
  variants:
    c0_x0.5: {sound_speed_factor: 0.5}
    c0_x0.7: {sound_speed_factor: 0.7}
    c0_x1.5: {sound_speed_factor: 1.5}
    support_2.4: {kernel_support: 2.4}
    support_3.0: {kernel_support: 3.0}
    shifting_off: {shifting: false}
    les_off: {turbulence: none}
    cfl_1.2: {cfl: 1.2}
    no_slip: {boundary: no-slip}
  stability_periods: 4
  extremes:
    N3: {resolution: 3}
    c0_x0.2: {sound_speed_factor: 0.2}
    cfl_1.5: {cfl: 1.5}
    cfl_2.0: {cfl: 2.0}
    cfl_3.0: {cfl: 3.0}
    nu_1e-7: {kinematic_viscosity: 1.0e-7}
    nu_0.1: {kinematic_viscosity: 0.1}
    amplitude_0.05L: {amplitude: 0.0295}
    amplitude_0.1L: {amplitude: 0.059}
