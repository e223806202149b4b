"""Writing a result file safely: never over a file the command did not create (unless told to),
never over its own input, and atomically (a temporary name in the same folder, then a rename).

Used by every command that writes a user-named file beside ``run`` (``export``, ``animate``,
``calibrate``); ``run`` has its own checks (solver.runtime.preflight.check_output_path) and its own atomic
partial-file scheme (docs/output.md).
"""
from __future__ import annotations

import contextlib
import os
import tempfile

from solver.util.textfile import InputError


def _same_file(a, b):
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_new_output(path, inputs=(), overwrite=False, what="output", flag="--overwrite"):
    """Raise InputError (one line) if ``path`` may not be written: it is (or links to) one of
    ``inputs``, it is a folder, its folder is missing, or it exists and ``overwrite`` is false."""
    path = os.fspath(path)
    for src in inputs:
        if os.path.exists(path) and os.path.exists(src) and _same_file(path, src):
            raise InputError(f"{what} '{path}': is the input file itself; choose another name")
    if os.path.isdir(path):
        raise InputError(f"{what} '{path}': is a folder, expected a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"{what} '{path}': folder '{folder}' does not exist")
    if os.path.lexists(path) and not overwrite:
        raise InputError(f"{what} '{path}': exists already; pass {flag} to replace it, or choose "
                         "another name")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path in the folder of ``path``; on success rename it to ``path`` (an
    atomic replace on POSIX), on any exception remove it and leave ``path`` as it was."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    base, ext = os.path.splitext(os.path.basename(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{base}.", suffix=f".part{ext}")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # what open() would have given, not mkstemp's 0600
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
