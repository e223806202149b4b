"""sph-slosh: delta-LES-SPH solver for 3-D resonant viscous sloshing in box tanks.

The stable Python interface (docs/api.md): ``run``, ``load``, ``RunResult``, ``CaseError``,
``SolverError``, ``RunFileError``, ``PartialRunWarning`` and ``__version__``.  They are loaded on first use, so that ``import solver``
stays light (no numba compilation, no HDF5).
"""
from solver.util.version import __version__

__all__ = ["run", "load", "RunResult", "CaseError", "SolverError", "RunFileError",
           "PartialRunWarning", "__version__"]


def __getattr__(name):
    if name in ("run", "load", "RunResult", "RunFileError", "PartialRunWarning"):
        from solver import api
        return getattr(api, name)
    if name == "CaseError":
        from solver.case import CaseError
        return CaseError
    if name == "SolverError":
        from solver.sph.integrate import SolverError
        return SolverError
    raise AttributeError(f"module 'solver' has no attribute '{name}'")
