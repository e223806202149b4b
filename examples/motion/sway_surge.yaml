# Sway and surge together (a tabulated motion): the 0.4 x 0.4 m tank's origin follows
# an ellipse, x = A sin(2 pi t/T), y = A/2 sin(2 pi t/T - pi/2), A = 4 mm, T = 1.1 T1, after a
# two-period smooth start (make_tables.py writes sway_surge.csv). Wave gauges at two corners and
# a wall mid-point, a wall pressure sensor (3528 particles; not timed end to end: `sph-slosh info`
# estimates it):
#   sph-slosh run examples/motion/sway_surge.yaml -o sway_surge.h5
#   python examples/motion/plot_probes.py sway_surge.h5 sway_surge.png
name: sway_surge
tank: {length: 0.4, width: 0.4, height: 0.3}
fill_height: 0.15
liquid: water
resolution: 8
forcing: {period: 0.86592}   # the time unit of duration_periods and of the sampling
duration_periods: 11
motion: {file: sway_surge.csv, interpolation: cubic}
output:
  sample_every_periods: 0.025
  probes:
    - {name: gauge_corner_00, type: elevation, x: 0.02, y: 0.02}
    - {name: gauge_corner_L0, type: elevation, x: 0.38, y: 0.02}
    - {name: gauge_wall_x0, type: elevation, x: 0.0, y: 0.2}
    - {name: p_wall_x0, type: pressure, position: [0.0, 0.2, 0.05]}
