"""Stopping a run on request (a signal): the request and the exception that ends the loop."""
from __future__ import annotations

import os


class StopRequest:
    """Set by the CLI's signal handlers; the time loop checks it after every step.

    The first signal is acknowledged at once on ``stream`` (the loop stops after the current step,
    or after the numba compilation when the kernels are still compiling: ``compiling`` is set by
    the loop meanwhile).  A second signal exits at once (``os._exit(128 + signum)``), without a new
    checkpoint: the last one written is kept."""

    def __init__(self, stream=None):
        self.signum = 0
        self.stream = stream
        self.compiling = False

    def __call__(self, signum, frame=None):
        if self.signum and self.stream is not None:
            self._say(f"second signal ({signum}): exiting now without a checkpoint (the last one "
                      "written, if any, is kept)")
            os._exit(128 + signum)
        self.signum = signum
        if self.stream is not None:
            when = ("after the compilation of the kernels" if self.compiling else
                    "at the end of the current step")
            self._say(f"signal {signum} received: stopping {when} (send it again to exit at once)")

    def _say(self, text):
        try:
            self.stream.write(f"[sph-slosh] {text}\n")
            self.stream.flush()
        except (OSError, ValueError):
            pass


class Interrupted(RuntimeError):
    """The run was stopped by a signal (after writing a checkpoint, where it had an output)."""

    def __init__(self, signum, t, step, checkpoint=True):
        then = ("checkpoint written, rerun the same command to resume" if checkpoint else
                "no checkpoint written (nothing to save yet); rerun the same command to start")
        super().__init__(f"stopped by signal {signum} at t = {t:.6g} s (step {step}); {then}")
        self.signum = signum
