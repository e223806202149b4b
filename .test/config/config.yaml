# Tiny test campaign (tests/test_campaign.py): 2 liquids x 2 small N, a few periods, small tank.
liquids: [water, glycerin]
resolutions: [4, 5]
tank: {length: 0.4, width: 0.3, height: 0.3}
fill_height: 0.15
forcing: {amplitude: 0.004, period: auto, ramp_periods: 0.5}
duration_periods: 3
model: {settling_time: 0}
output:
  sample_every_periods: 0.05
  # a wave gauge at the wall mid-point x = 0 (its columns probe_gauge_x0_max / _amp in the tables)
  probes: [{name: gauge_x0, type: elevation, x: 0.0, y: 0.15}]
analysis: {window_periods: 1.5, swirl_ratio: 0.3, swirl_persist: 2, surface_instants: [1.5, 2.5, 10.5]}
threads_per_run: 1
results: results
study:
  liquid: water
  forcing: {amplitude: 0.004, period: auto, ramp_periods: 0.5}
  model: {settling_time: 0}
  duration_periods: 2
  window_periods: 1
  base_resolution: 4
  resolutions: [3, 4, 5]
  variants:
    c0_x0.7: {sound_speed_factor: 0.7}
    shifting_off: {shifting: false}
  stability_periods: 1
  extremes:
    c0_x0.2: {sound_speed_factor: 0.2}
    cfl_1.0: {cfl: 1.0}
