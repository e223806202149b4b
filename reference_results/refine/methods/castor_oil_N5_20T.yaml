name: castor_oil_N5_20T
tank: {length: 0.5901, width: 0.5901, height: 0.6}
fill_height: 0.2998
liquid: castor_oil
resolution: 5
forcing: {amplitude: 0.0092, period: 0.9059, ramp_periods: 15}
duration_periods: 20
output: {sample_every_periods: 0.05, snapshot_every_periods: 4}
