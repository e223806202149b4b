"""Compile every kernel of the cuda backend for a real device (PTX, compute capability 9.0 = H100)
without a GPU: numba's CUDA target and libnvvm from a CUDA toolkit are enough.

  python tests/data/cuda_compile_check.py record SIGS.json   (NUMBA_ENABLE_CUDASIM=1
        NUMBA_DISABLE_JIT=1: runs the tiny case on the simulated backend and writes the argument
        types of the first launch of every kernel)
  python tests/data/cuda_compile_check.py compile SIGS.json  (no simulator: compiles each kernel
        for those types with cuda.compile_ptx; prints JSON {kernel: PTX size} or the error)

The simulator interprets the kernels as Python, so it cannot catch what the CUDA compiler
refuses; this does (typing of every row function, math functions, float32 constants).
"""
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))


def _describe(a):
    from numba.cuda.simulator.cudadrv.devicearray import FakeCUDAArray
    if isinstance(a, FakeCUDAArray):
        a = a._ary
    if isinstance(a, np.ndarray):
        layout = "C" if a.flags.c_contiguous else ("F" if a.flags.f_contiguous else "A")
        return {"array": a.dtype.str, "ndim": a.ndim, "layout": layout}
    if isinstance(a, (bool, np.bool_)):
        return {"scalar": "boolean"}
    if isinstance(a, (int, np.integer)):
        return {"scalar": "int64"}
    if isinstance(a, np.float32):
        return {"scalar": "float32"}
    if isinstance(a, (float, np.floating)):
        return {"scalar": "float64"}
    raise TypeError(f"argument of type {type(a)}")


def record(path):
    from numba.cuda.simulator import kernel as simk
    sigs = {}
    orig = simk.FakeCUDAKernel.__call__

    def call(self, *args):
        name = self.fn.__name__
        if name not in sigs:
            sigs[name] = [_describe(a) for a in args]
        return orig(self, *args)

    simk.FakeCUDAKernel.__call__ = call
    from cuda_vs_cpu import run
    # float32 pair loops, and a second pass in float64 for the double-precision variants; one
    # step of the tiny case launches every kernel but the rotating frame's, one step of its
    # rotating variant those
    run("cuda", path + ".f32.h5", "float32", 1)
    run("cuda", path + ".f32r.h5", "float32", 1, rotating=True)
    f32 = dict(sigs)
    sigs.clear()
    run("cuda", path + ".f64.h5", "float64", 1)
    run("cuda", path + ".f64r.h5", "float64", 1, rotating=True)
    out = {"float32": f32, "float64": dict(sigs)}
    with open(path, "w") as fh:
        json.dump(out, fh)


def compile_all(path, cc=(9, 0)):
    from numba import cuda, types
    from numba.np.numpy_support import from_dtype

    from solver.sph.backends import cuda_kernels as cb
    K = cb._kernels()
    with open(path) as fh:
        sigs = json.load(fh)
    result = {}
    for prec, table in sigs.items():
        for name, args in table.items():
            tys = []
            for a in args:
                if "array" in a:
                    tys.append(types.Array(from_dtype(np.dtype(a["array"])), a["ndim"], a["layout"]))
                else:
                    tys.append(getattr(types, a["scalar"]))
            kern = K[name]
            fastmath = bool(getattr(kern, "targetoptions", {}).get("fastmath", False))
            try:
                ptx, _ = cuda.compile_ptx(kern.py_func, tuple(tys), cc=cc, fastmath=fastmath)
                result[f"{prec}/{name}"] = len(ptx)
            except Exception as exc:  # report every failure, not only the first
                result[f"{prec}/{name}"] = f"{type(exc).__name__}: {str(exc)[:400]}"
    print(json.dumps(result))


if __name__ == "__main__":
    if sys.argv[1] == "record":
        record(sys.argv[2])
    else:
        compile_all(sys.argv[2])
