"""The particle row: the columns of one particle that the pair loops read of a neighbour.

A stage holds every particle (fluid first, then ghosts) as one row of ``NJ`` numbers, so that a
neighbour is one address (``backends``: ``jd``; the named arrays of a backend are views of its
columns).  Loop A reads the first 8 columns (position, velocity, density, volume), loop B all.

The pair loops read the columns two at a time (``rowread.pair_at``: one 64-bit gather per two
float32 columns), as the column pairs ``E_* = (2e, 2e + 1)`` of a row of ``W_ROW`` pairs:
(x, y), (z, u_x), (u_y, u_z), (rho, V), (p, du_x), (du_y, du_z), (grad rho x, y),
(grad rho z, nu_delta), (mu_t, u_visc x), (u_visc y, z).  Offsets are unsigned: numba tests
every signed index for a negative value (Python's wrap-around), which made LLVM load the index
list with a gather and recompute each row address per column (measured at N = 10, one thread:
loop A 1.29x, loop B 1.21x faster, bit-identical).
"""
import numpy as np

J_X, J_U, J_RHO, J_VOL, J_P, J_S, J_GR, J_ND, J_MT, J_UV = 0, 3, 6, 7, 8, 9, 12, 15, 16, 17
NJ = 20
(E_XY, E_ZU, E_UU, E_RV, E_PS, E_SS, E_GG, E_GN, E_MV, E_VV) = (np.uint64(e) for e in range(NJ // 2))
W_ROW = np.uint64(NJ // 2)
assert (J_X, J_U, J_RHO, J_VOL, J_P, J_S, J_GR, J_ND, J_MT, J_UV, NJ) == (
    0, 3, 6, 7, 8, 9, 12, 15, 16, 17, 20), "the column pairs E_* follow this layout"
