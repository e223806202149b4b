"""The rotating tank frame's per-particle terms (docs/model.md §0.1a), as the per-row functions
both backends share: the cpu backend calls ``frame_block`` in a parallel loop over particle
blocks, the cuda backend in a kernel of one thread per particle chunk, and each adds the blocks
into its stage sums with ``add_frame_sums``.

A particle at r' = r - p (p: the pivot) moving at u relative to the tank feels, per unit mass
and in the tank's axes, beyond the uniform body force b = g_b - a_b of the stage,

    f = -alpha x r' - omega x (omega x r') - 2 omega x u      (Euler, centrifugal, Coriolis)

(walls.frame_acceleration, walls.add_coriolis). Its power u . f = u . (-alpha x r'
- omega x (omega x r')) belongs to P_NF (the Coriolis term does no work, u . (omega x u) = 0;
docs/model.md §0.1a "Energy identity"), and sum m f is no force on the tank: the global force
balance leaves it out, Fg = -sum m (a - b - f).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from solver.sph import diagnostics as dg
from solver.sph.walls import add_coriolis, frame_acceleration

_I_P_NF, _I_FG_X, _I_FG_Y, _I_FG_Z = dg.S["P_NF"], dg.S["Fg_x"], dg.S["Fg_y"], dg.S["Fg_z"]
N_FRAME = 4  # a block's frame sums: sum m f (x, y, z) and the power sum m u . f


def frame_vector(body, omega, alpha, pivot):
    """(b, omega, alpha, p) as one float64 vector of 12: the ``g_eff`` with which the ghosts'
    hydrostatic extrapolation takes the frame's position terms (walls.ghost_state_row)."""
    return np.concatenate([body, omega, alpha, pivot]).astype(np.float64, copy=False)


@nb.njit(cache=True, inline="always")
def frame_row(i, pos, vel, omega, alpha, pivot):
    """(f_x, f_y, f_z, q) of particle i: f = -alpha x r' - omega x (omega x r') - 2 omega x u
    with r' = pos[i] - pivot, u = vel[i] (tank axes), and q = u . (-alpha x r' - omega x
    (omega x r')) = u . f, its power per unit mass (the Coriolis term does none)."""
    wx, wy, wz = omega[0], omega[1], omega[2]
    fx, fy, fz = frame_acceleration(pos[i, 0] - pivot[0], pos[i, 1] - pivot[1],
                                    pos[i, 2] - pivot[2], wx, wy, wz, alpha[0], alpha[1],
                                    alpha[2])
    ux, uy, uz = vel[i, 0], vel[i, 1], vel[i, 2]
    q = ux * fx + uy * fy + uz * fz
    fx, fy, fz = add_coriolis(fx, fy, fz, wx, wy, wz, ux, uy, uz)
    return fx, fy, fz, q


@nb.njit(cache=True, inline="always")
def frame_block(lo, hi, pos, vel, mass, omega, alpha, pivot, acc, out):
    """The frame terms f of particles [lo, hi) added to acc (frame_row), and the block's sums
    into out (N_FRAME slots): sum m f (x, y, z) and the power sum m u . f, each in particle
    order."""
    sx = sy = sz = pw = 0.0
    for i in range(lo, hi):
        fx, fy, fz, q = frame_row(i, pos, vel, omega, alpha, pivot)
        m = mass[i]
        pw += m * q
        acc[i, 0] += fx
        acc[i, 1] += fy
        acc[i, 2] += fz
        sx += m * fx
        sy += m * fy
        sz += m * fz
    out[0], out[1], out[2], out[3] = sx, sy, sz, pw


@nb.njit(cache=True, inline="always")
def add_frame_sums(part, sums):
    """The frame_block rows of ``part`` summed in block order into the stage sums (computed
    from the accelerations with the frame terms): P_NF += sum m u . f (the frame's power), and
    Fg += sum m f, so that Fg = -sum m (a - b - f), the global balance without the frame."""
    tx = ty = tz = tp = 0.0
    for blk in range(part.shape[0]):
        tx += part[blk, 0]
        ty += part[blk, 1]
        tz += part[blk, 2]
        tp += part[blk, 3]
    sums[_I_P_NF] += tp
    sums[_I_FG_X] += tx
    sums[_I_FG_Y] += ty
    sums[_I_FG_Z] += tz


@nb.njit(cache=True)
def rotation_accelerations(pos, vel, omega, alpha, pivot):
    """The frame terms f of every particle (frame_row) as an (n, 3) array, to take them out of
    the accelerations a backend returns (the samples' global moment balance)."""
    out = np.empty_like(pos)
    for i in range(pos.shape[0]):
        fx, fy, fz, _ = frame_row(i, pos, vel, omega, alpha, pivot)
        out[i, 0], out[i, 1], out[i, 2] = fx, fy, fz
    return out
