"""One writer per output: the lock file ``OUT.h5.lock`` that a run holds while it writes ``OUT.h5``.

The lock is an exclusive ``flock`` on ``OUT.h5.lock``, taken atomically before the run opens its
partial file or its checkpoint.  The kernel drops the lock when the holding process ends, however
it ends (kill -9 included), so a lock left by a dead run is stale by construction and the next run
takes it.  The file holds the holder's pid, host and start time, which the refusal names.

Where the filesystem has no ``flock`` (some network filesystems), the file is created with
``O_EXCL`` instead and is stale once the pid it names is gone on this host; a lock held from another
host is never broken: the message says which file to remove once that run is known to be gone.
"""
from __future__ import annotations

import errno
import os
import socket
import time


class LockHeld(ValueError):
    """Another run writes the same output (exit code 2)."""


def lock_path(out_path):
    return os.fspath(out_path) + ".lock"


def _holder(path):
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            text = fh.read().strip()
    except OSError:
        return {}
    d = {}
    for part in text.split():
        k, _, v = part.partition("=")
        d[k] = v
    return d


def _describe(d):
    if not d.get("pid"):
        return "a run that is starting"
    since = ""
    if d.get("since"):
        try:
            since = " since " + time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(float(d["since"])))
        except ValueError:
            pass
    return f"pid {d['pid']} on host {d.get('host', '?')}{since}"


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _stamp():
    return f"pid={os.getpid()} host={socket.gethostname()} since={time.time():.0f}\n"


class OutputLock:
    """``with OutputLock(out_path):`` holds the output's lock, or raises LockHeld at once."""

    def __init__(self, out_path):
        self.out_path = os.fspath(out_path)
        self.path = lock_path(out_path)
        self.fd = None

    def _refuse(self, holder):
        return LockHeld(f"output '{self.out_path}': another run is writing it ({_describe(holder)}, "
                        f"lock file {self.path}); wait for it to end or stop it, then rerun")

    def acquire(self):
        import fcntl
        for _ in range(20):  # (a holder may unlink the file between our open and our lock)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise self._refuse(_holder(self.path)) from None
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                    return self._acquire_exclusive_create()
                raise
            try:  # the file we locked must still be the one at the path
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, _stamp().encode())
            self.fd = fd
            return self
        raise self._refuse(_holder(self.path))

    def _acquire_exclusive_create(self):
        """The fallback without flock: O_EXCL creation, stale when its pid is gone on this host."""
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                d = _holder(self.path)
                stale = (d.get("host") == socket.gethostname() and d.get("pid", "").isdigit()
                         and not _pid_alive(int(d["pid"])))
                if not stale:
                    raise self._refuse(d) from None
                try:
                    os.remove(self.path)
                except FileNotFoundError:
                    pass
                continue
            os.write(fd, _stamp().encode())
            self.fd = fd
            return self
        raise self._refuse(_holder(self.path))

    def release(self):
        if self.fd is None:
            return
        try:
            os.remove(self.path)  # while still holding it: a waiting opener re-checks the inode
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False
