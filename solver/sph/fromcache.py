"""Fast-math kernels always run as numba's cache holds them, never as compiled in this process.

Why (measured with numba 0.68 / llvmlite 0.50): numba compiles the body of a ``prange`` loop (the
parfor gufunc) into a library of its own and finalises it, then links a copy of it into the
kernel's library and runs LLVM's optimisation pipeline over that copy a second time.  The cache
stores (and every later process runs) the kernel's library with the re-optimised copy.  The
compiling process does not run that copy: its symbols are weak (``linkonce_odr``), and the JIT
resolves them to the strong symbols of the gufunc library finalised first.  Without fast-math flags
both copies compute the same bits (LLVM keeps IEEE results).  With ``fastmath=True`` the second
pass may reassociate again: in ``rates.loop_a_gradients`` it hoisted ``aw / w_dx`` out of the
shifting weight ``aw t^4 (2q + 1) * (1 / w_dx)``, so ``shift_raw`` differed in its last float32
bits between a run that compiled the kernels and one that loaded them, and 56 of the 65 series
differed from the settled state on.

The pair loops need ``fastmath`` (without reassociation LLVM does not vectorise their neighbour
sums: 4-6x slower at N = 10), so each such kernel is marked ``run_from_cache``: when this process
meets a signature that numba's cache lacks, a child process compiles it into the cache and this
process loads it from there (one child per kernel and signature, ~1 s each, only on a cold cache).
A run with an empty cache then executes the same machine code as every later run.  Where the
cache cannot take the kernel it is compiled here, with a warning.
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
import warnings

_CHILD_ENV = "SPH_SLOSH_KERNEL_CHILD"  # set in the compiling child: compile there, no new child


def run_from_cache(dispatcher):
    """Decorator for a ``numba.njit(cache=True, ...)`` kernel called from Python: a signature the
    cache lacks is compiled into it by a child process, then loaded here (see the module doc).
    Returns the same dispatcher; calls of known signatures are not touched."""
    if getattr(dispatcher, "_cache", None) is None or not hasattr(dispatcher, "_compile_for_args"):
        return dispatcher  # NUMBA_DISABLE_JIT, or not a numba dispatcher
    compile_here = dispatcher._compile_for_args

    def _compile_for_args(*args, **kws):
        if not kws and os.environ.get(_CHILD_ENV) != "1":
            sig = tuple(dispatcher.typeof_pyval(a) for a in args)
            if not _in_cache(dispatcher, sig):
                _compile_in_child(dispatcher, sig)
                if not _in_cache(dispatcher, sig):
                    warnings.warn(f"{_name(dispatcher)}: numba's cache could not take the kernel; "
                                  "compiled in this process, its results may differ in the last "
                                  "bits from a run that loads it from the cache",
                                  RuntimeWarning, stacklevel=2)
        return compile_here(*args, **kws)  # loads it from the cache (or compiles it here)

    dispatcher._compile_for_args = _compile_for_args  # numba calls it for a new signature only
    return dispatcher


def _name(dispatcher):
    f = dispatcher.py_func
    return f"{f.__module__}.{f.__qualname__}"


def _in_cache(dispatcher, sig):
    """Whether numba's cache index holds ``sig`` for the current source of the kernel."""
    cache = dispatcher._cache
    try:
        if not cache._enabled:
            return True  # no cache (cache=False): nothing to match
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # numba internals changed: assume it is not there (the child loads it)
        return False


def _compile_in_child(dispatcher, sig):
    """Compile ``dispatcher`` for ``sig`` in a new Python process (it writes numba's cache)."""
    f = dispatcher.py_func
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, **{_CHILD_ENV: "1"})
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    payload = pickle.dumps((f.__module__, f.__qualname__, sig, os.getpid()))
    # a session of its own: a Ctrl-C or a signal to the run's process group does not stop the
    # compilation (the run stops after it, as before); the child dies with this process
    r = subprocess.run([sys.executable, "-c", "from solver.sph.fromcache import _child; _child()"],
                       input=payload, capture_output=True, env=env, start_new_session=True)
    if r.returncode != 0:
        tail = r.stderr.decode(errors="replace").strip().splitlines()[-3:]
        warnings.warn(f"{_name(dispatcher)}: compiling in a child process failed "
                      f"(exit {r.returncode}): {' / '.join(tail)}", RuntimeWarning, stacklevel=3)


def _child():
    """The child's side: compile one signature of one kernel (numba saves it to the cache)."""
    import importlib
    module, qualname, sig, parent = pickle.loads(sys.stdin.buffer.read())
    _die_with(parent)
    obj = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    obj.compile(sig)


def _die_with(parent):
    """Linux: exit when the parent does (PR_SET_PDEATHSIG), so a killed run leaves no compiler."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        import signal
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:
        os._exit(1)
