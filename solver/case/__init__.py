"""The case layer: the case-file schema, loading, the motion table, the ``auto`` decisions with
the measured support law, and :func:`resolve`, which turns a raw mapping into a complete
:class:`Case`. ``from solver.case import load_raw, resolve, Case, CaseError`` is the entry."""
from solver.case.loading import load_raw, set_by_path
from solver.case.record import Case
from solver.case.resolver import resolve
from solver.case.schema import CaseError

__all__ = ["Case", "CaseError", "load_raw", "resolve", "set_by_path"]
