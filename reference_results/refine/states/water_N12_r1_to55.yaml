name: water_N12_r1_to55
tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: water
resolution: 12
forcing:
  amplitude: 0.0092
  period: 0.9059
  ramp_periods: 15
  realization: 1
duration_periods: 55
model:
  kernel_support: 3.3
output:
  sample_every_periods: 0.05
  snapshot_every_periods: 4
