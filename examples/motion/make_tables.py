"""Write the motion tables of the examples in this folder (run it from anywhere; it writes next
to itself). Deterministic: the earthquake-like record comes from a seeded generator.

* sway_surge.csv: the tank moves along x and y at once, x = A sin(2 pi t / T), y = A/2 sin(2 pi t
  / T - pi / 2), T = 1.1 T1 of the 0.4 x 0.4 m tank (its centre follows an ellipse), after a
  two-period smooth start;
* roll.csv: the 0.4 x 0.3 m tank rolls about x through its bottom centre, 3 degrees at the
  first natural period of its y-mode (0,1), after a two-period smooth start (a ship tank in beam
  seas);
* earthquake.csv: a synthetic band-limited ground acceleration along x (white noise filtered to
  0.5-3 Hz by an FFT band-pass, shaped by a build-up / strong-motion / decay envelope, peak
  1 m/s^2), integrated twice to the displacement, with a linear baseline correction of the
  velocity so that the ground comes to rest (as in processed strong-motion records).
"""
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
G = 9.81


def first_period(length, depth):  # mode (1,0) of a tank of this length
    k = math.pi / length
    return 2 * math.pi / math.sqrt(G * k * math.tanh(k * depth))


def write(name, header, columns):
    path = os.path.join(HERE, name)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f"# {name}: written by examples/motion/make_tables.py (see its docstring)\n")
        fh.write(",".join(header) + "\n")
        for row in zip(*columns):
            fh.write(",".join(f"{v:.9g}" for v in row) + "\n")
    return path


def sway_surge(length=0.4, depth=0.15, amplitude=0.004, periods=12, rows_per_period=80):
    T = 1.1 * first_period(length, depth)
    t = np.arange(0.0, periods * T + 1e-12, T / rows_per_period)
    ramp = np.where(t < 2 * T, 0.5 * (1 - np.cos(np.pi * t / (2 * T))), 1.0)
    x = amplitude * ramp * np.sin(2 * np.pi * t / T)
    y = 0.5 * amplitude * ramp * np.sin(2 * np.pi * t / T - np.pi / 2)
    return write("sway_surge.csv", ["t", "x", "y"], [t, x, y]), T


def roll(width=0.3, depth=0.15, degrees=3.0, periods=12, rows_per_period=80):
    T = first_period(width, depth)
    t = np.arange(0.0, periods * T + 1e-12, T / rows_per_period)
    x = np.clip(t / (2 * T), 0.0, 1.0)
    ramp = x ** 3 * (10 - 15 * x + 6 * x * x)
    return write("roll.csv", ["t", "roll"], [t, degrees * ramp * np.sin(2 * np.pi * t / T)]), T


def earthquake(duration=12.0, dt=0.005, band=(0.5, 3.0), peak=1.0, seed=16):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 1e-12, dt)
    noise = rng.standard_normal(len(t))
    f = np.fft.rfftfreq(len(t), dt)
    spec = np.fft.rfft(noise)
    spec[(f < band[0]) | (f > band[1])] = 0.0
    a = np.fft.irfft(spec, len(t))
    env = np.clip(t / 2.0, 0, 1) ** 2 * np.exp(-np.clip(t - 6.0, 0, None) / 2.0)
    a *= env
    a *= peak / np.abs(a).max()
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)])
    v -= v[-1] * t / t[-1]  # baseline: the ground ends at rest
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    return write("earthquake.csv", ["t", "x"], [t, x])


if __name__ == "__main__":
    p, T = sway_surge()
    print(f"{p}: forcing period {T:.5f} s")
    p, T = roll()
    print(f"{p}: roll period {T:.5f} s")
    print(earthquake())
