"""The equation of state of the weakly compressible liquid (docs/model.md §1): p = c0^2 (rho - rho0),
written once with its inverse and the hydrostatic density it gives; the pair loops, the ghost rows,
the stage sums, the snapshots, the initial state and the refinement call them."""
import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def pressure(c2, rho, rho0):
    """p = c0^2 (rho - rho0) for c2 = c0^2 (a number or an array of densities)."""
    return c2 * (rho - rho0)


@nb.njit(cache=True, inline="always")
def density(inv_c2, p, rho0):
    """rho = rho0 + p / c0^2, the EOS inverted, for inv_c2 = 1 / c0^2 (a number or an array of
    pressures)."""
    return rho0 + p * inv_c2


def hydrostatic_ratio(head, c0, g):
    """exp(g head / c0^2): the density at the foot of a column of liquid at rest of height
    ``head`` over the density at its top (dp = rho g dz with the linear EOS dp = c0^2 drho)."""
    return np.exp(g * head / c0 ** 2)
