"""Backends that evaluate the RK stages of a run (docs/backends.md).

``cpu``: numba kernels on the host (solver/backends/cpu.py), the reference; ``cuda``: one NVIDIA
GPU through numba.cuda (solver/backends/cuda.py), the same per-row functions as kernels.  A backend gets the
case's ``Discretisation`` and nothing else, and implements the small interface of ``CpuBackend``
(rates, rk_stage_input, rk_finish, stage_nonfinite, reflect_inside, restore_neighbour_list,
the list references and counters, lam).
"""
BACKENDS = ("cpu", "cuda")


class BackendUnavailable(ValueError):
    """The backend cannot run here (exit code 2 with what is missing)."""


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
        from solver.sph.backends.cuda import cuda_status
        return cuda_status()
    return False, f"unknown backend '{name}' (allowed: {', '.join(BACKENDS)})"
