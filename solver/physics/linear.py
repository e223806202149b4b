"""Linear theory of sloshing in a rectangular tank (docs/model.md §9-§10): the natural
frequencies, the viscous damping of mode (1,0), the steady and the transient forced response,
and the Reynolds number of the scene. Each formula lives here once."""
from __future__ import annotations

import math

import numpy as np

from solver.physics.constants import G


def wavenumber(length, width, m, n):
    """k_mn = pi sqrt((m/L)^2 + (n/W)^2) [1/m] of mode (m, n)."""
    return math.pi * math.sqrt((m / length) ** 2 + (n / width) ** 2)


def dispersion(k, depth, g=G):
    """sigma^2 = g k tanh(k H) [rad^2/s^2]: the linear dispersion relation of gravity waves of
    wavenumber k over the depth H (docs/model.md §9.2)."""
    return g * k * math.tanh(k * depth)


def surface_horizontal_amplitude(vertical, k, depth):
    """The amplitude of the horizontal motion at the surface of a standing wave of wavenumber k
    over the depth H whose vertical motion there has the amplitude ``vertical`` (linear potential
    flow): vertical / tanh(k H). An elevation gives the horizontal excursion, a vertical speed
    (sigma times an elevation) the horizontal speed."""
    return vertical / math.tanh(k * depth)


def natural_frequency(length, width, depth, m, n, g=G):
    """Linear natural frequency sigma_mn = sqrt(g k tanh(k H)) [rad/s] of a box tank
    (docs/model.md §9.2)."""
    return math.sqrt(dispersion(wavenumber(length, width, m, n), depth, g))


def stokes_damping(length, width, depth, nu, sigma):
    """Amplitude decay rate of mode (1,0) from the laminar Stokes layers on the walls and bottom.

    gamma_s = sqrt(nu sigma / 2) [1/L + 1/W + k (1 - 2H/L) / sinh(2kH)], the boundary-layer
    dissipation of a standing wave in a rectangular basin (Keulegan 1959; Miles 1967,
    Proc. R. Soc. A 297, 459), the wall part of docs/model.md §10.3.
    """
    k = math.pi / length
    return math.sqrt(nu * sigma / 2) * (1 / length + 1 / width
                                        + k * (1 - 2 * depth / length) / math.sinh(2 * k * depth))


def viscous_linear(length, width, depth, nu, no_slip, g=G):
    """(sigma, gamma) of mode (1,0) of a viscous liquid, linear theory.

    gamma = 2 nu k^2 (bulk) + gamma_s (Stokes layers, no-slip only).  The Stokes layers also lower
    the frequency, by as much as they damp to first order in sqrt(nu): sigma = sigma0 - gamma_s
    (the boundary-layer correction of Miles 1967, §3; the bulk term shifts sigma only at O(nu^2)).
    """
    sigma0 = natural_frequency(length, width, depth, 1, 0, g)
    k = wavenumber(length, width, 1, 0)
    gamma_s = stokes_damping(length, width, depth, nu, sigma0) if no_slip else 0.0
    return sigma0 - gamma_s, 2 * nu * k * k + gamma_s


def linear_damping_rate(length, width, depth, nu, no_slip, g=G):
    """Amplitude decay rate of mode (1,0) (docs/model.md §10.3): bulk, plus Stokes layers if no-slip."""
    return viscous_linear(length, width, depth, nu, no_slip, g)[1]


def linear_wall_amplitude(length, depth, amplitude, sigma, n_modes=41, g=G):
    """Steady linear wall elevation |eta(0)| for X = A sin(sigma t) (docs/model.md §10.5), in metres."""
    total = 0.0
    for n in range(1, n_modes + 1, 2):
        kn = n * math.pi / length
        sn2 = dispersion(kn, depth, g)
        if abs(sn2 - sigma ** 2) < 1e-12:
            return math.inf
        total += sn2 / (n * n * (sn2 - sigma ** 2))
    return abs(4 * length * amplitude * sigma ** 2 / (g * math.pi ** 2) * total)


def linear_forced_response(t, length, width, depth, amplitude, sigma, rho, n_modes=25, g=G):
    """Linear potential-flow response to X = A sin(sigma t) from rest (docs/model.md §10.5).

    Returns (eta at x = 0, F_x on the tank) as arrays over t.  F includes the frozen-liquid
    inertia -M X''.
    """
    t = np.asarray(t, dtype=float)
    eta = np.zeros_like(t)
    f_slosh = np.zeros_like(t)
    for n in range(1, 2 * n_modes, 2):
        kn = n * math.pi / length
        sn = math.sqrt(dispersion(kn, depth, g))
        den = sn ** 2 - sigma ** 2
        eta += (sn ** 2 * np.sin(sigma * t) - sigma * sn * np.sin(sn * t)) / (n * n * den)
        adot = (4 * length * amplitude * sigma ** 3 / (n * n * math.pi ** 2)
                * (sigma * np.sin(sigma * t) - sn * np.sin(sn * t)) / den)
        f_slosh += 2 * rho * width * math.tanh(kn * depth) / kn * adot
    eta *= -4 * length * amplitude * sigma ** 2 / (g * math.pi ** 2)
    mass = rho * length * width * depth
    xdd = -amplitude * sigma ** 2 * np.sin(sigma * t)
    return eta, -mass * xdd + f_slosh


def reynolds(depth, nu, g=G):
    """Re = sqrt(g H) H / nu (the seed paper's stated definition; its printed values are half of
    this, docs/model.md §9.4)."""
    return math.sqrt(g * depth) * depth / nu
