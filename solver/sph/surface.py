"""Free-surface reconstruction from the particles: the height field of the liquid over
the tank floor, for pictures like the seed paper's Fig. 3 (docs/campaign.md, "Free-surface
pictures").

The rule is the column rule of the wave gauges, on a grid (``diagnostics.gauge_elevation`` is
this function at one node): the height at a node (x, y) is the z of the highest fluid particle
within one lattice spacing of the node along x and along y, plus dz/2 (the top layer of a lattice
sits half a spacing below the surface it represents).

Resolution and limits: one lattice spacing horizontally (the window is 2 dx wide), dz/2
vertically on a flat surface; on a slope s the window's highest particle is up to s dx above the
node (the reconstruction is biased upwards by at most |s| dx). The field is single-valued: an
overturning crest, a jet or a drop above the liquid is drawn as a column of liquid up to its
highest particle, and a column without particles (a dry patch of floor) is nan.
"""
from __future__ import annotations

import numpy as np


def lattice_spacings(case):
    """(dx_h, dy_h, dz) of the case's particle lattice from a resolved Case or the case dict
    stored in an output file (``case_yaml``): dz = depth / N and the horizontal spacings that fit
    the tank with the nearest whole number of columns."""
    if hasattr(case, "dx_h"):
        return float(case.dx_h), float(case.dy_h), float(case.dz)
    length, width, depth = float(case["length"]), float(case["width"]), float(case["depth"])
    dz = depth / int(case["resolution"])
    return length / int(round(length / dz)), width / int(round(width / dz)), dz


def grid_nodes(length, width, dx_h, dy_h):
    """The nodes of the height field: the lattice's column centres, (x of nx, y of ny)."""
    nx, ny = int(round(length / dx_h)), int(round(width / dy_h))
    return (np.arange(nx) + 0.5) * (length / nx), (np.arange(ny) + 0.5) * (width / ny)


def height_field(pos, length, width, dx_h, dy_h, dz, xs=None, ys=None):
    """Free-surface height above the floor on the grid xs x ys [m], shape (len(xs), len(ys)); nan
    where no particle is within one spacing of the node (module docstring). Default grid: the
    lattice's column centres (``grid_nodes``)."""
    if xs is None or ys is None:
        xs, ys = grid_nodes(length, width, dx_h, dy_h)
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    pos = np.asarray(pos, dtype=float)
    top = np.full((len(xs), len(ys)), -np.inf)
    if len(pos):
        # each particle reaches the nodes within one spacing: on a regular grid no wider than the
        # spacing those are the nodes from floor((x - dx)/gx) to ceil((x + dx)/gx)
        gx = xs[1] - xs[0] if len(xs) > 1 else np.inf
        gy = ys[1] - ys[0] if len(ys) > 1 else np.inf
        px, py, pz = pos[:, 0], pos[:, 1], pos[:, 2]
        reach_x = int(np.ceil(dx_h / gx)) + 1 if np.isfinite(gx) else 0
        reach_y = int(np.ceil(dy_h / gy)) + 1 if np.isfinite(gy) else 0
        ix0 = np.rint((px - xs[0]) / gx).astype(int) if np.isfinite(gx) else np.zeros(len(px), int)
        iy0 = np.rint((py - ys[0]) / gy).astype(int) if np.isfinite(gy) else np.zeros(len(py), int)
        for di in range(-reach_x, reach_x + 1):
            ix = ix0 + di
            okx = (ix >= 0) & (ix < len(xs))
            for dj in range(-reach_y, reach_y + 1):
                iy = iy0 + dj
                ok = okx & (iy >= 0) & (iy < len(ys))
                ok[ok] &= (np.abs(px[ok] - xs[ix[ok]]) < dx_h) & (np.abs(py[ok] - ys[iy[ok]]) < dy_h)
                np.maximum.at(top, (ix[ok], iy[ok]), pz[ok])
    out = top + 0.5 * dz
    out[~np.isfinite(top)] = np.nan
    return out


def case_height_field(pos, case):
    """``height_field`` on the lattice's column centres of a case (a Case or a case dict):
    (xs, ys, heights)."""
    dx_h, dy_h, dz = lattice_spacings(case)
    get = (lambda k: getattr(case, k)) if hasattr(case, "dx_h") else (lambda k: float(case[k]))
    length, width = float(get("length")), float(get("width"))
    xs, ys = grid_nodes(length, width, dx_h, dy_h)
    return xs, ys, height_field(pos, length, width, dx_h, dy_h, dz, xs, ys)
