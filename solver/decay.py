"""Deprecated location: the free-decay table is :mod:`solver.post.decay` (``python -m
solver.post.decay``; its sweep :mod:`solver.decay_sweep`), the linear theory
:mod:`solver.physics.linear`.

``python -m solver.decay ...`` and ``from solver.decay import fit_damped, viscous_linear`` keep
working (with a DeprecationWarning) until 0.5."""
import sys
import warnings

from solver.decay_sweep import main, sweep
from solver.physics.linear import stokes_damping, viscous_linear
from solver.post.decay import fit_damped, report

__all__ = ["fit_damped", "main", "report", "stokes_damping", "sweep", "viscous_linear"]

if __name__ == "__main__":
    warnings.warn("python -m solver.decay is now python -m solver.post.decay (the old name goes "
                  "in 0.5)", DeprecationWarning, stacklevel=1)
    sys.exit(main())
else:
    warnings.warn("solver.decay moved to solver.post.decay and solver.physics.linear (the old "
                  "path goes in 0.5)", DeprecationWarning, stacklevel=2)
