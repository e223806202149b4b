"""The checks made before a run starts, shared by the command line and the Python API: the
output path, the memory the run may take, the thread count.  Each raises CaseError (exit 2 on the
command line) with one line naming the cause; none writes anything but a probe file that it
removes."""
from __future__ import annotations

import os

from solver.case import CaseError
from solver.runtime.info import estimated_output_bytes

OUTPUT_SUFFIXES = (".h5", ".hdf5")


def check_output_path(path, case=None, overwrite=False):
    """Fail at once (CaseError -> exit 2) if the result cannot be written: a name that is not an
    HDF5 file name, an existing result (unless ``overwrite``), missing or read-only folder (probed
    by creating a file: permission bits alone say nothing for root), a folder given as the file,
    or less free disk space than the run needs."""
    import shutil
    import tempfile

    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise CaseError(f"output '{path}': is a folder, expected a file name")
    if not path.lower().endswith(OUTPUT_SUFFIXES):
        raise CaseError(f"output '{path}': allowed: a file name ending in "
                        + " or ".join(OUTPUT_SUFFIXES) + " (the result is an HDF5 file)")
    if not os.path.isdir(folder):
        raise CaseError(f"output '{path}': folder '{folder}' does not exist")
    if os.path.exists(path) and not overwrite:
        raise CaseError(f"output '{path}': exists already; pass --overwrite to replace it, or "
                        "choose another name")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".sph-slosh-probe-"):
            pass
    except OSError as exc:
        raise CaseError(f"output '{path}': folder '{folder}' is not writable ({exc.strerror})")
    if case is not None:
        need = estimated_output_bytes(case)
        free = shutil.disk_usage(folder).free
        if free < 2 * need:
            raise CaseError(f"output '{path}': {free / 1e6:.0f} MB free in '{folder}', the run needs "
                            f"about {need / 1e6:.0f} MB (output + checkpoint, twice for safety)")


def check_memory(case, threads, max_memory):
    """Refuse (CaseError -> exit 2) a run whose estimated peak memory exceeds what it may use: the
    smallest of MemAvailable (``max_memory``, as --max-memory, replaces it), a cgroup limit and
    the process limits RLIMIT_AS / RLIMIT_DATA (which no option can raise).  Returns the
    estimate [MB]."""
    from solver.runtime.cost import memory_limits_mb, memory_mb, parse_memory
    need = memory_mb(case)
    limits = memory_limits_mb()
    if max_memory is not None:
        try:
            limits = [(parse_memory(max_memory), "allowed by --max-memory", False)] + \
                [x for x in limits if x[2]]
        except ValueError as exc:
            raise CaseError(str(exc)) from None
    if not limits:
        return need
    limit, what, hard = min(limits, key=lambda x: x[0])
    if need > limit:
        hint = ("lower the resolution (this limit is the operating system's: --max-memory "
                "cannot raise it)" if hard else
                "lower the resolution, or pass --max-memory SIZE if the estimate is wrong here")
        raise CaseError(f"memory: the run needs about {need:,.0f} MB at its peak (N = "
                        f"{case.resolution}, {case.n_fluid:,} fluid particles), {limit:,.0f} MB "
                        f"{'are ' if what.startswith('available') else ''}{what}; {hint}")
    return need


def set_threads(threads):
    """Set numba's thread count (None: all cores); returns the count in use."""
    import numba

    if threads is None:
        return numba.get_num_threads()
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise CaseError(f"--threads: got {threads!r}; allowed: an integer >= 1")
    n = min(threads, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(n)
    return n
