"""Physical constants used throughout the package (docs/model.md)."""

G = 9.81  # gravity [m/s^2]
KARMAN = 0.41  # von Karman's constant: the mixing length kappa y at a wall
