"""Deprecated location: the output file's readers are in :mod:`solver.runtime.output`.

``from solver.output import read_timeseries`` keeps working (with a DeprecationWarning) until
0.5; import from ``solver.runtime.output`` instead, or use ``solver.load`` (docs/api.md)."""
import warnings

from solver.runtime.output import PROBE_PREFIX, read_probes, read_timeseries

warnings.warn("solver.output moved to solver.runtime.output (the old path goes in 0.5)",
              DeprecationWarning, stacklevel=2)

__all__ = ["PROBE_PREFIX", "read_probes", "read_timeseries"]
