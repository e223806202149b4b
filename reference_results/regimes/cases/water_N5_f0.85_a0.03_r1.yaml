name: water_N5_f0.85_a0.03_r1
tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: water
resolution: 5
forcing:
  amplitude: 0.017702999999999997
  period: 1.0657769716776073
  ramp_periods: 5
  realization: 1
duration_periods: 50
model:
  kernel_support: 3.0
output:
  sample_every_periods: 0.05
