"""Writes that fail cleanly: the room check made before every HDF5 write, and OutputError.

HDF5 does not survive a failed write: a full disk, a quota or a file-size limit (``ulimit -f``)
met in the middle of a write leaves its metadata cache half flushed, prints a traceback for every
object it releases and then crashes the process (measured: exit 139 with both a full 2 MB tmpfs and
``ulimit -f 850``).  So no write is started that cannot complete: ``ensure_room`` checks the
file-size limit, the free space, and then reserves the bytes for real with ``posix_fallocate`` on a
scratch file (which is how a quota shows itself), before the HDF5 call.  A write that would not fit
raises ``OutputError`` while the file on disk is still the consistent one of the last flush.

``OutputError`` is an OSError whose message names the file and the operating system's reason; the
CLI turns it into exit code 4 with one line.
"""
from __future__ import annotations

import errno
import os

# Room kept beyond the payload of a write, for HDF5's metadata (object headers, B-tree nodes,
# heaps, the superblock): a series flush or a snapshot adds a few kB of it, closing a file less.
MARGIN_BYTES = 256 * 1024
SERIES_CHUNK = 1024  # samples per chunk of a /timeseries dataset (output.OutputFile uses it)


class OutputError(OSError):
    """A write of ``path`` that cannot be (or was not) completed."""

    def __init__(self, path, reason):
        super().__init__(f"{path}: {reason}")
        self.path = os.fspath(path)
        self.reason = reason


def _size_limit():
    try:
        import resource
    except ImportError:  # not POSIX
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else soft


def ensure_room(path, nbytes, margin=MARGIN_BYTES):
    """Raise OutputError unless about ``nbytes`` (+ ``margin``) can be added to file ``path``."""
    path = os.fspath(path)
    need = int(nbytes) + int(margin)
    folder = os.path.dirname(os.path.abspath(path))
    limit = _size_limit()
    if limit is not None:
        size = os.path.getsize(path) if os.path.exists(path) else 0
        if size + need > limit:
            raise OutputError(path, f"[Errno {errno.EFBIG}] File too large: the file-size limit "
                                    f"(ulimit -f) is {limit} bytes, the file has {size} and the next "
                                    f"write needs about {need}")
    try:
        st = os.statvfs(folder)
    except OSError as exc:
        raise OutputError(path, f"[Errno {exc.errno}] {exc.strerror}") from None
    free = st.f_bavail * st.f_frsize
    if free < need:
        raise OutputError(path, f"[Errno {errno.ENOSPC}] No space left on device: "
                                f"{free / 1e6:.3g} MB free in '{folder}', the next write needs "
                                f"about {need / 1e6:.3g} MB")
    probe = os.path.join(folder, f".sph-slosh-room-{os.getpid()}")
    try:
        fd = os.open(probe, os.O_CREAT | os.O_WRONLY | os.O_TRUNC, 0o600)
    except OSError as exc:
        raise OutputError(path, f"[Errno {exc.errno}] {exc.strerror}") from None
    try:
        os.posix_fallocate(fd, 0, need)
    except OSError as exc:
        if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS):
            raise OutputError(path, f"[Errno {exc.errno}] {os.strerror(exc.errno)} (reserving "
                                    f"{need / 1e6:.3g} MB for the next write)") from None
    except AttributeError:  # no posix_fallocate on this platform
        pass
    finally:
        os.close(fd)
        try:
            os.remove(probe)
        except OSError:
            pass


def series_bytes(lengths, added):
    """Bytes of new chunks when ``added`` samples are appended to series of ``lengths`` samples."""
    total = 0
    for n, k in zip(lengths, added):
        if k <= 0:
            continue
        before = (n + SERIES_CHUNK - 1) // SERIES_CHUNK
        after = (n + k + SERIES_CHUNK - 1) // SERIES_CHUNK
        total += (after - before) * SERIES_CHUNK * 8 + 512
    return total


def arrays_bytes(arrays, per_array=4096):
    return sum(int(getattr(a, "nbytes", 8)) + per_array for a in arrays)
