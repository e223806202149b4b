"""Backends that evaluate the RK stages of a run (docs/backends.md).

``cpu``: numba kernels on the host (cpu.py), the reference; ``cuda``: one NVIDIA GPU through
numba.cuda (cuda.py), with the same per-row functions (rows.py) as kernels. A backend gets the
case's ``Discretisation`` and nothing else; the stage sequence is written once
(base.StageBackend.rates) and each backend fills in its steps.
"""
from solver.sph.backends.base import BACKENDS, BackendUnavailable

__all__ = ["BACKENDS", "BackendUnavailable", "backend_status", "make_backend"]


def make_backend(name, disc):
    if name == "cpu":
        from solver.sph.backends.cpu import CpuBackend
        return CpuBackend(disc)
    if name == "cuda":
        from solver.sph.backends.cuda import CudaBackend
        return CudaBackend(disc)
    raise BackendUnavailable(f"backend: '{name}' is not one of {', '.join(BACKENDS)}")


def backend_status(name):
    """(True, "") if backend ``name`` can run here, else (False, what is missing)."""
    if name == "cpu":
        return True, ""
    if name == "cuda":
        from solver.sph.backends.cuda_kernels import cuda_status
        return cuda_status()
    return False, f"unknown backend '{name}' (allowed: {', '.join(BACKENDS)})"
