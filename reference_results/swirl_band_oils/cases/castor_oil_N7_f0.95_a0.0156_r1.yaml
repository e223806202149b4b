name: castor_oil_N7_f0.95_a0.0156_r1
tank:
  length: 0.5901
  width: 0.5901
  height: 0.6
fill_height: 0.2998
liquid: castor_oil
resolution: 7
forcing:
  amplitude: 0.00920556
  period: 0.9535899220273328
  ramp_periods: 15
  realization: 1
duration_periods: 85
model:
  kernel_support: auto
output:
  sample_every_periods: 0.05
