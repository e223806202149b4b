"""A small run file to refine from: a copy of a complete run that keeps its attributes, its time
series and only the snapshots at the given instants (what `sph-slosh refine` needs), so that the
coarse state of a refinement can be committed and the fine run started again at once.

    python benchmarks/trim_state.py RUN.h5 --keep SECONDS [SECONDS ...] -o STATE.h5

The copy is a complete run file in its own right (status complete, the same case); its
snapshots are renumbered in time order and its attribute ``trimmed_from`` names the original.
"""
from __future__ import annotations

import argparse
import os
import sys

import h5py


def trim(src, keep, out, tol=1e-6):
    if os.path.exists(out):
        raise SystemExit(f"{out}: exists already")
    with h5py.File(src, "r") as f:
        if f.attrs.get("status") != "complete":
            raise SystemExit(f"{src}: status {f.attrs.get('status')}, not a complete run")
        snaps = sorted(f["snapshots"], key=lambda k: float(f["snapshots"][k].attrs["t"]))
        chosen = [k for k in snaps if any(abs(float(f["snapshots"][k].attrs["t"]) - t) <= tol
                                          for t in keep)]
        if len(chosen) != len(keep):
            held = ", ".join(f"{float(f['snapshots'][k].attrs['t']):.6g}" for k in snaps)
            raise SystemExit(f"{src}: not every instant of {keep} is a snapshot (held: {held})")
        tmp = out + ".part"
        with h5py.File(tmp, "w") as g:
            for k, v in f.attrs.items():
                g.attrs[k] = v
            g.attrs["trimmed_from"] = os.path.abspath(src)
            for name in f:
                if name != "snapshots":
                    f.copy(name, g)
            s = g.create_group("snapshots")
            for i, k in enumerate(chosen):
                f.copy(f["snapshots"][k], s, name=f"{i:05d}")
        os.replace(tmp, out)
    return chosen


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--keep", type=float, nargs="+", required=True)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args(argv)
    chosen = trim(a.run, a.keep, a.output)
    print(f"{a.output}: {len(chosen)} snapshot(s), {os.path.getsize(a.output) / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
