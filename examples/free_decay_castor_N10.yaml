# Free decay of the (1,0) sloshing mode in a non-square tank (docs/model.md §10.3): castor oil,
# 4 mm initial amplitude, 4 natural periods. No-slip walls are set explicitly: the Stokes-layer
# damping is what this case compares with (docs/model.md §10.3), and the auto rule would pick
# free-slip here (the layer H/sqrt(Re) is 0.24 dx at N = 10, under its 0.25 dx threshold).
name: free_decay_castor_N10
tank: {length: 0.4, width: 0.2, height: 0.3}
fill_height: 0.15
liquid: castor_oil
initial_wave: {mode: [1, 0], amplitude: 0.004}
resolution: 10
duration_periods: 4
model: {boundary: no-slip}
output: {sample_every_periods: 0.02}
