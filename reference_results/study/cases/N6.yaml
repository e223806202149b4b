tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: sunflower_oil
resolution: 6
forcing:
  amplitude: 0.0092
  period: 0.9059
  ramp_periods: 4
duration_periods: 12
model: {}
output:
  sample_every_periods: 0.05
