# An earthquake-like record (a tabulated motion): a synthetic band-limited (0.5-3 Hz)
# ground acceleration along x, peak 1 m/s^2, 12 s, integrated to the displacement with a
# baseline correction (make_tables.py writes earthquake.csv), under a 0.6 x 0.3 m tank filled to
# 0.2 m (first natural period 0.97 s: inside the band). Wave gauges at both end walls and the
# middle, pressure sensors on the end wall. Not timed end to end: its first 3 s took 278 s on
# one thread while two other runs shared the 2 cores (2304 particles, 1210 steps).
#   sph-slosh run examples/motion/earthquake.yaml -o earthquake.h5
#   python examples/motion/plot_probes.py earthquake.h5 earthquake.png
name: earthquake
tank: {length: 0.6, width: 0.3, height: 0.4}
fill_height: 0.2
liquid: water
resolution: 8
end_time: 12.0
motion: {file: earthquake.csv, interpolation: cubic}
output:
  sample_every_periods: 0.02
  probes:
    - {name: gauge_x0, type: elevation, x: 0.0, y: 0.15}
    - {name: gauge_mid, type: elevation, x: 0.3, y: 0.15}
    - {name: gauge_xL, type: elevation, x: 0.6, y: 0.15}
    - {name: p_x0_low, type: pressure, position: [0.0, 0.15, 0.03]}
    - {name: p_x0_high, type: pressure, position: [0.0, 0.15, 0.15]}
