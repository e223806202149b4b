name: water_N5_f1.1_a0.0156_r0
tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: water
resolution: 5
forcing:
  amplitude: 0.00920556
  period: 0.8235549326599692
  ramp_periods: 5
duration_periods: 50
model:
  kernel_support: 3.0
output:
  sample_every_periods: 0.05
