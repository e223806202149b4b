"""Reading the particle rows in the pair loops two columns at a time.

A pair loop reads its neighbour's columns with vector gathers, and those gathers are most of its
cost (measured at N = 10: a loop that only gathers loop B's 17 columns takes 78 % of loop B's
time).  In float32 two adjacent columns fit in one 64-bit word, so the cpu backend hands the
loops its float32 rows viewed as uint64 and ``pair_at`` splits each word into its two floats:
one 64-bit gather per two columns (the gather-only loop: 1.23 -> 0.78 ms).

``pair_at(jd, e)`` returns columns (2e, 2e + 1) of the flat rows ``jd``:

* ``jd`` float (float64 rows, or the float32 rows of the cuda backend): ``jd[2e], jd[2e + 1]``;
* ``jd`` uint64 (the float32 rows viewed as 64-bit words): the low and the high half of
  ``jd[e]`` as float32 (little-endian: the low half is the even column).

Both give the same two numbers; only the loads differ.  ``e`` is unsigned (numba tests signed
indices for wrap-around, which turns contiguous loads into gathers).
"""
from __future__ import annotations

import sys

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

assert sys.byteorder == "little", "rowread.pair_at assumes a little-endian machine"

ONE = np.uint64(1)
TWO = np.uint64(2)


@intrinsic
def _low_f32(typingctx, word):
    """The low 32 bits of a uint64 as the float32 they encode."""
    sig = types.float32(types.uint64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(builder.trunc(args[0], ir.IntType(32)), ir.FloatType())

    return sig, codegen


@intrinsic
def _high_f32(typingctx, word):
    """The high 32 bits of a uint64 as the float32 they encode."""
    sig = types.float32(types.uint64)

    def codegen(context, builder, signature, args):
        high = builder.lshr(args[0], ir.Constant(ir.IntType(64), 32))
        return builder.bitcast(builder.trunc(high, ir.IntType(32)), ir.FloatType())

    return sig, codegen


def pair_at(jd, e):
    """Columns (2e, 2e + 1) of the flat float rows jd (the plain-Python version, which the cuda
    simulator runs; compiled code uses the overload below)."""
    t = TWO * e
    return jd[t], jd[t + ONE]


@overload(pair_at, inline="always")
def _pair_at(jd, e):
    if isinstance(jd.dtype, types.Integer):
        def impl(jd, e):
            word = jd[e]
            return _low_f32(word), _high_f32(word)
    else:
        def impl(jd, e):
            t = TWO * e
            return jd[t], jd[t + ONE]
    return impl


def loop_rows(jd_loops):
    """The flat rows the cpu pair loops read: float32 rows as uint64 words (two columns each),
    float64 rows as they are."""
    flat = jd_loops.reshape(-1)
    return flat.view(np.uint64) if flat.dtype == np.float32 else flat

