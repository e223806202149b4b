"""The equation of state of the weakly compressible liquid (docs/model.md §1): p = c0^2 (rho - rho0),
written once; the pair loops, the ghost rows, the stage sums and the snapshots call it."""
import numba as nb


@nb.njit(cache=True, inline="always")
def pressure(c2, rho, rho0):
    """p = c0^2 (rho - rho0) for c2 = c0^2 (a number or an array of densities)."""
    return c2 * (rho - rho0)
