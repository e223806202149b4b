"""The records the pair loops take: named fields instead of numbered slots and long argument lists.

Built once per backend (the constants) or per stage (the coefficients) from the case's
``Discretisation`` and ``StageModel``, and handed to the per-row functions of ``rates.py``, which
both backends call (the cpu backend from its parallel loops, the cuda backend from its kernels).

Each record is a ``collections.namedtuple``: numba passes it as a struct of its fields (scalars by
value, arrays as their descriptors) and reads a field at no cost, both in ``njit`` code and as a
CUDA kernel argument (numba-cuda flattens tuples and namedtuples into the kernel's parameters).
Measured against the positional arguments they replace (benchmarks/ab_bench.py):
docs/architecture.md, "The core: records and named terms".

A numba bug is fixed here (open upstream: numba/numba#7135, #5872, #10338; seen with numba
0.68.1): inside a ``prange`` loop, a store into an array reached through a namedtuple's
attribute (``out.acc[i] = ...``, in the loop or in a function inlined into it) was dropped as
dead code, because numba's alias analysis does not count a field of a tuple as an alias of the
tuple (tuples are immutable; the arrays they hold are not).  ``_alias_tuple_fields``, registered
with numba's alias analysis when this module is imported, adds that alias: it only ever keeps
code numba would have removed.  ``tests/test_records.py`` checks that every output of every loop
is written, in both precisions.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba.core import ir, ir_utils, types

from solver.sph.kernels import wendland_constants
from solver.sph.terms import K_VISC, SHIFT_R

def _alias_tuple_fields(instr, args, typemap, func_ir, alias_map, arg_aliases):
    """numba alias analysis: ``a = t.field`` (or an unpacking of t) with t a tuple and a mutable
    (an array) makes a an alias of t, and a tuple built of arrays an alias of each, so that
    stores into a are not removed as dead."""
    if _previous is not None:
        _previous(instr, args, typemap, func_ir, alias_map, arg_aliases)
    expr = instr.value
    if not isinstance(expr, ir.Expr):
        return
    lhs = instr.target.name
    if (expr.op in ("getattr", "exhaust_iter")
            and isinstance(typemap.get(expr.value.name), types.BaseTuple)
            and not ir_utils.is_immutable_type(lhs, typemap)):
        ir_utils._add_alias(lhs, expr.value.name, alias_map, arg_aliases)
    elif expr.op == "build_tuple":  # (a, b) = (t.a, t.b): the tuple holds the arrays
        for item in expr.items:
            if not ir_utils.is_immutable_type(item.name, typemap):
                ir_utils._add_alias(lhs, item.name, alias_map, arg_aliases)


_previous = ir_utils.alias_analysis_extensions.get(ir.Assign)
if getattr(_previous, "__name__", "") != "_alias_tuple_fields":
    ir_utils.alias_analysis_extensions[ir.Assign] = _alias_tuple_fields

# Constants of the pair loops, in the precision of the rows they read (float64, or float32 with
# model.precision: float32), so that no float64 literal promotes a float32 pair computation.
LoopConstants = namedtuple("LoopConstants", (
    "inv_h",    # 1/h
    "aw",       # Wendland C2 normalisation alpha_W = 21 / (16 pi h^3)
    "af",       # -5 alpha_W / h^2 (F = af t^3 with t = 1 - q/2: grad W = F r)
    "two_h",    # the support radius 2h
    "eps2",     # the r^2 floor 1e-12 h^2 of pi_ij and psi_ij
    "zero", "half", "one", "two",  # literals in the loops' precision
    "tiny",     # the denominator guard of the harmonic means: 1e-300 (float64), 1e-30 (float32)
    "k_visc",   # K = 2 (d + 2) of the viscous term
    "shift_r",  # the anti-clumping coefficient R of the shifting law
    "wall_l2",  # (C_s 2h / kappa)^2 of the near-wall damping of mu^T (0: off)
    "lo_x", "lo_y", "lo_z", "hi_x", "hi_y", "hi_z",  # the tank's walls in the rows' coordinates
))

# The inner neighbour list of the pair loops: the neighbours of fluid i are
# idx[start[i]:end[i]], fluid first, ghosts from gstart[i] on.
PairList = namedtuple("PairList", ("start", "gstart", "end", "idx"))

# The neighbour-list builds (neighbors.py): the candidates of a build, i.e. the rows' positions
# (fluid first), the same positions in cell order (ps[s] = pos[order[s]]), the number nf of fluid
# rows, each row's cell coordinates cc, the grid (ncell cells from lo, inv_cell = 1/edge), the
# start of each cell in the sorted order, the cells per cut-off ``split`` and the squared cut-off.
Candidates = namedtuple("Candidates", ("pos", "ps", "order", "nf", "cc", "ncell", "cell_start",
                                       "lo", "inv_cell", "split", "cut2"))

# The Verlet list in slots (neighbors.build_neighbour_slots): the fluid neighbours of fluid i in
# idx[start[i]:fend[i]], its ghosts in idx[gstart[i]:gend[i]].
Slots = namedtuple("Slots", ("start", "fend", "gstart", "gend", "idx"))

# Loop A's coefficients of the stage (StageModel and Discretisation): w_dx = W(dx) in the loops'
# precision; les_coef = rho0 (C_s 2h)^2; delta_coef = (C_delta l)^2; delta_const > 0 selects the
# constant delta-SPH coefficient delta h c0; nu_delta_cap caps the dynamic one; shift_coef =
# U_max l_s.
Closures = namedtuple("Closures", ("w_dx", "les_coef", "delta_coef", "delta_const",
                                   "nu_delta_cap", "shift_coef"))

# What loop A writes per particle (and the shifting loop reads, and updates ``normal``): the
# smallest eigenvalue lambda of M, L = M^-1 (9 columns, row-major), the normal, the raw shifting
# velocity, <grad rho>^L, ||D||, nu^delta, mu^T and the neighbour count within 2h.
Geometry = namedtuple("Geometry", ("lam", "lmat", "normal", "shift_raw", "grad_rho", "norm_d",
                                   "nu_delta", "mu_t", "n_neigh"))

# The free-surface rule of the shifting loop: the cap U_max/2, the vicinity rule, the lambda
# normal, shifting on.
ShiftRule = namedtuple("ShiftRule", ("u_cap", "vicinity", "lambda_normal", "enabled"))

# What loop B writes per fluid particle: drho/dt, du/dt, its ghost-pair part and the powers of
# docs/model.md §7.2.
Rates = namedtuple("Rates", ("drho_dt", "acc", "wall_acc", "pow_visc", "pow_turb", "pow_diff",
                             "pow_shift_c", "pow_shift_m", "pow_wall"))


# The stage sums (diagnostics.stage_sums) read the fluid's stage state, loop B's Rates, the
# fields below, and these constants: g, c0, rho0, the dynamic viscosity mu (float64), 2h, the
# tank's (L, W, D) and the distance outside the box beyond which a particle counts as outside.
Particles = namedtuple("Particles", ("pos", "vel", "rho", "mass"))
StageFields = namedtuple("StageFields", ("shift", "mu_t", "nu_delta"))
SumConstants = namedtuple("SumConstants", ("g", "c0", "rho0", "mu", "two_h", "bounds",
                                           "outside_tol"))


def loop_constants(h, dtype=np.float64, wall_len2=0.0, lo=(0.0, 0.0, 0.0), hi=(0.0, 0.0, 0.0)):
    """The ``LoopConstants`` of kernel half-width ``h`` in ``dtype``: wall_len2 = (C_s 2h/kappa)^2
    (0: no near-wall damping), lo and hi the tank's walls in the rows' coordinates."""
    inv_h, aw, af = wendland_constants(h)
    tiny = 1e-300 if np.dtype(dtype) == np.float64 else 1e-30
    values = (inv_h, aw, af, 2.0 * h, 1e-12 * h * h, 0.0, 0.5, 1.0, 2.0, tiny, K_VISC, SHIFT_R,
              wall_len2, *lo, *hi)
    return LoopConstants(*(np.dtype(dtype).type(v) for v in values))
