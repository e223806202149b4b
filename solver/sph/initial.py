"""Initial particle state (docs/model.md §6.3)."""
import math

import numpy as np

from solver.physics.constants import G
from solver.physics.linear import wavenumber
from solver.sph.eos import hydrostatic_ratio


def lattice(case):
    """Cubic-like lattice that fits the tank: n_x x n_y x N, first layer half a spacing from walls.

    Returns positions (n, 3) and the particle volume V0 = dx_h dy_h dz.
    """
    xs = (np.arange(case.nx) + 0.5) * case.dx_h
    ys = (np.arange(case.ny) + 0.5) * case.dy_h
    zs = (np.arange(case.nz) + 0.5) * case.dz
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    pos = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    return np.ascontiguousarray(pos), case.dx_h * case.dy_h * case.dz


def hydrostatic_density(case, z):
    """rho = rho0 exp(g (H - z) / c0^2): hydrostatics with the linear EOS p = c0^2 (rho - rho0)."""
    return case.rho0 * hydrostatic_ratio(case.depth - z, case.c0, G)


def hydrostatic_state(case):
    """Lattice positions, zero velocity, hydrostatic density, masses m = rho V0."""
    pos, v0 = lattice(case)
    rho = hydrostatic_density(case, pos[:, 2])
    vel = np.zeros_like(pos)
    mass = rho * v0
    return pos, vel, rho, mass


def wave_shape(case, x, y):
    m, n = case.initial_wave["mode"]
    a = case.initial_wave["amplitude"]
    return a * np.cos(m * math.pi * x / case.length) * np.cos(n * math.pi * y / case.width)


def apply_initial_wave(case, pos, rho, mass):
    """Linear standing wave of docs/model.md §6.3, applied to a (settled) flat state.

    Each column is stretched, z <- z (1 + eta(x, y)/H); the density gets the hydrostatic change of
    the displacement plus the dynamic pressure rho0 g eta cosh(k z)/cosh(k H) of the mode; masses
    follow from m = rho V with the stretched volume.  Velocity stays zero.
    """
    m, n = case.initial_wave["mode"]
    k = wavenumber(case.length, case.width, m, n)
    eta = wave_shape(case, pos[:, 0], pos[:, 1])
    z_old = pos[:, 2].copy()
    z_new = z_old * (1.0 + eta / case.depth)
    vol_old = mass / rho
    dyn = eta * np.cosh(k * z_new) / np.cosh(k * case.depth)
    rho_new = rho * hydrostatic_ratio((z_old - z_new) + dyn, case.c0, G)
    pos = pos.copy()
    pos[:, 2] = z_new
    mass_new = rho_new * vol_old * (1.0 + eta / case.depth)
    return pos, rho_new, mass_new
