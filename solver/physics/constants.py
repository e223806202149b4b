"""Physical constants used throughout the package (docs/model.md)."""

G = 9.81  # gravity [m/s^2]
