name: water_N7_r1
tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: water
resolution: 7
forcing:
  amplitude: 0.0092
  period: 0.9059
  ramp_periods: 15
  realization: 1
duration_periods: 70
model: {}
output:
  sample_every_periods: 0.05
  snapshot_periods:
  - 10.5
  - 20.5
  - 53.75
  - 58.0
  - 63.25
