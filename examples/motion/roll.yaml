# A rolling tank (a tabulated motion with a rotation): the 0.4 x 0.3 m tank, filled to
# 0.15 m, rolls about the x axis through its bottom centre, 3 degrees at the first natural
# period of its transverse mode (0,1), after a two-period smooth start (make_tables.py writes
# roll.csv): a ship's tank in beam seas. Gauges at both side walls, a side-wall pressure sensor;
# the roll moment about the pivot is the series M_x. Either backend (--backend cpu|cuda).
#   sph-slosh run examples/motion/roll.yaml -o roll.h5
#   python examples/motion/plot_probes.py roll.h5 roll.png
name: roll
tank: {length: 0.4, width: 0.3, height: 0.3}
fill_height: 0.15
liquid: water
resolution: 8
forcing: {period: 0.64731}   # the roll period: the time unit of duration_periods and the sampling
duration_periods: 10
motion: {file: roll.csv, interpolation: cubic, pivot: [0.2, 0.15, 0.0]}
output:
  sample_every_periods: 0.025
  probes:
    - {name: gauge_y0, type: elevation, x: 0.2, y: 0.0}
    - {name: gauge_yW, type: elevation, x: 0.2, y: 0.3}
    - {name: p_wall_y0, type: pressure, position: [0.2, 0.0, 0.05]}
