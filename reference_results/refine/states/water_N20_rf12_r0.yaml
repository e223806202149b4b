duration_periods: 85
fill_height: 0.2998
forcing:
  amplitude: 0.0092
  direction: x
  period: 0.9059
  perturbation_periods: 2.0
  phase: 0.0
  ramp_periods: 15.0
  realization: 0
  transverse_perturbation: 0.001
liquid: water
model:
  backend: cpu
  boundary: auto
  cfl: 0.6
  delta: 0.1
  delta_constant: 2.222222222222222
  delta_length: 2h
  delta_max: auto
  density_diffusion: dynamic
  dt_force_factor: 0.3
  dt_viscous_factor: 0.031
  kernel_support: 3.3
  les_wall_damping: none
  neighbour_inner_skin: 0.03
  neighbour_skin: 0.1
  precision: float32
  settling_jitter: 0.1
  settling_time: auto
  shifting: auto
  shifting_free_surface: vicinity
  shifting_length: 2h
  shifting_normal: lambda
  shifting_u_max: auto
  smagorinsky_constant: 0.18
  sound_speed: auto
  turbulence: auto
name: water_N20_rf12_r0
output:
  checkpoint_every_periods: null
  checkpoint_every_seconds: 300.0
  probes: []
  progress_every_seconds: 5.0
  sample_every_periods: 0.05
  snapshot_every_periods: 4
  snapshot_periods: []
  snapshot_times: []
resolution: 20
start_from:
  run: water_N12_r0_55T.h5
  time: 49.8245
tank:
  height: 0.6
  length: 0.5901
  width: 0.5901
