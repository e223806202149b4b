"""Backends that evaluate the RK stages of a run (issue 15; docs/backends.md).

``cpu``: numba kernels on the host (solver/backends/cpu.py), the reference.  A backend gets the
case's ``Discretisation`` and nothing else, and implements the small interface of ``CpuBackend``
(rates, rk_stage_input, rk_finish, stage_nonfinite, reflect_inside, restore_neighbour_list,
the list references and counters, lam).
"""
BACKENDS = ("cpu",)


class BackendUnavailable(ValueError):
    """The backend cannot run here (exit code 2 with what is missing)."""


def make_backend(name, disc):
    if name == "cpu":
        from .cpu import CpuBackend
        return CpuBackend(disc)
    raise BackendUnavailable(f"backend: '{name}' is not one of {', '.join(BACKENDS)}")
