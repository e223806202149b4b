"""How long a measuring window does a run need?  Per-period blocks of P_diss (the dissipated
energy's increment over each whole forcing period, E_diss interpolated at the period edges) over
the paper's window (the last ``--window`` periods before ``--end``), and for the last W of
them: the mean, the naive 95 % interval of the mean over the blocks (t quantile, independent
blocks assumed), its deviation from the full window's mean, the blocks' lag-1 autocorrelation
and their linear trend (%/T).

    python benchmarks/window_length.py RUN.h5 [RUN.h5 ...] [--end 85] [--window 20]
                                       [--lengths 5 8 10 12 15 20] [--json FILE]

Whether a window could be shorter: a run could stop once the
interval is small, if the blocks were independent and the flow stationary; the lag-1
autocorrelation and the deviation of the short windows from the full one say whether they are.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from solver.post.ensembles import t975  # noqa: E402
from solver.runtime.output import read_timeseries  # noqa: E402
from solver.util.blocks import period_blocks  # noqa: E402


def series_of(path):
    """(forcing period [s], time series) of a run file: the period from its case."""
    import h5py
    import yaml
    with h5py.File(path, "r") as f:
        period = float(yaml.safe_load(f.attrs["case_yaml"])["period"])
    return period, read_timeseries(path)


def blocks_of(path, end_T, window_T):
    period, d = series_of(path)
    t = np.asarray(d["t"])
    t0, t1 = (end_T - window_T) * period, end_T * period
    if t0 < t[0] or t1 > t[-1] + 1e-9:
        raise SystemExit(f"{path}: the window {t0:.3f}-{t1:.3f} s is not in the "
                         f"run ({t[0]:.3f}-{t[-1]:.3f} s)")
    return period_blocks(t, d["E_diss"], period, t0, int(round(window_T)))


def analyse(blocks, lengths):
    full = blocks.mean()
    x = np.arange(blocks.size)
    trend = np.polyfit(x, blocks, 1)[0] / full * 100.0
    out = {"full_W": float(full), "lag1": float(np.corrcoef(blocks[:-1], blocks[1:])[0, 1]),
           "trend_pct_per_T": float(trend), "windows": []}
    for w in lengths:
        b = blocks[-w:]
        m = b.mean()
        ci = t975(w - 1) * b.std(ddof=1) / math.sqrt(w)
        out["windows"].append({"periods": w, "mean_W": float(m), "ci95_W": float(ci),
                               "ci95_pct": float(100 * ci / m),
                               "dev_from_full_pct": float(100 * (m / full - 1))})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--end", type=float, default=85.0, help="the window's end [periods]")
    ap.add_argument("--window", type=int, default=20, help="the full window [periods]")
    ap.add_argument("--lengths", type=int, nargs="+", default=[5, 8, 10, 12, 15, 20])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    res = {}
    for p in args.runs:
        r = analyse(blocks_of(p, args.end, args.window), args.lengths)
        res[os.path.basename(p)] = r
        print(f"{p}: {args.window}-period P_diss {r['full_W']:.3f} W, blocks' lag-1 "
              f"autocorrelation {r['lag1']:+.2f}, trend {r['trend_pct_per_T']:+.2f} %/T")
        for w in r["windows"]:
            print(f"   last {w['periods']:2d} T: {w['mean_W']:.3f} W +- {w['ci95_W']:.3f} "
                  f"({w['ci95_pct']:.1f} %), {w['dev_from_full_pct']:+.1f} % from the full window")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
