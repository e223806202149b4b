"""Replay the early stop of the measuring window (case key ``early_stop``) on finished runs: at the
end of every whole period of the window (the last ``--window`` periods before ``--end``), would
the rule have stopped the run, and how far would the stopped estimate have been from the full
window's P_diss (the same per-period blocks over all of the window)?

    python benchmarks/early_stop_replay.py RUN.h5 [RUN.h5 ...] [--end 85] [--window 20]
        [--set KEY=VALUE ...] [--json FILE] [--trace]

``--set ci_share=0.005`` etc. replays another rule (solver.runtime.window_stop.DEFAULTS);
``--trace`` prints the rule's verdict at every period; ``--naive-interval`` takes the interval of
independent blocks (not widened for their lag-1 correlation, as the run does).  A stop is wrong when the full window's
value lies outside the stopped estimate's own 95 % interval, or differs from it by more than the
interval the rule asked for.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from solver.runtime.window_stop import DEFAULTS, assess  # noqa: E402
from solver.util.blocks import period_blocks  # noqa: E402
from window_length import series_of  # noqa: E402


def replay(path, end_T, rule, trace=False, widen=True):
    period, d = series_of(path)
    t = np.asarray(d["t"])
    t0 = (end_T - rule["window_periods"]) * period
    n_full = int(round(rule["window_periods"]))
    if t[0] > t0 + 1e-9 or t[-1] < end_T * period - 1e-6:
        raise SystemExit(f"{path}: the window {t0:.3f}-{end_T * period:.3f} s is not in the run "
                         f"({t[0]:.3f}-{t[-1]:.3f} s)")
    full = float(np.mean(period_blocks(t, d["E_diss"], period, t0, n_full)))
    out = {"run": os.path.basename(path), "full_W": full, "stopped_at_periods": None}
    for n in range(1, n_full + 1):
        m = t <= t0 + n * period + 1e-9 * period
        a = assess(t[m], np.asarray(d["E_diss"])[m], np.asarray(d["F_x"])[m],
                   np.asarray(d["F_y"])[m], period, t0, rule, widen=widen)
        if trace:
            print(f"   {n:2d} T: {'STOP' if a['stop'] else 'go  '} {a['reason']}")
        if a["stop"]:
            out.update(stopped_at_periods=n, stopped_W=a["mean_W"], ci95_share=a["ci95_share"],
                       dev_from_full=a["mean_W"] / full - 1.0, reason=a["reason"],
                       saved_share=1.0 - n / n_full)
            out["wrong"] = bool(abs(out["dev_from_full"]) > max(a["ci95_share"], rule["ci_share"]))
            break
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--end", type=float, default=85.0, help="the window's end [periods]")
    ap.add_argument("--window", type=float, default=DEFAULTS["window_periods"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default=None)
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("--naive-interval", action="store_true",
                    help="the interval of independent blocks, not widened for their lag-1")
    args = ap.parse_args(argv)
    rule = dict(DEFAULTS, window_periods=args.window)
    for kv in args.set:
        k, v = kv.split("=", 1)
        if k not in rule:
            raise SystemExit(f"--set {k}: not a rule key ({', '.join(rule)})")
        rule[k] = type(rule[k])(float(v)) if isinstance(rule[k], (int, float)) else v
    res = {"rule": rule, "widened_interval": not args.naive_interval, "runs": []}
    for p in args.runs:
        print(p)
        r = replay(p, args.end, rule, args.trace, widen=not args.naive_interval)
        res["runs"].append(r)
        if r["stopped_at_periods"] is None:
            print(f"   no early stop: the full {args.window:g} periods, {r['full_W']:.4f} W")
        else:
            print(f"   stops after {r['stopped_at_periods']} periods ({100 * r['saved_share']:.0f} % of "
                  f"the window saved): {r['stopped_W']:.4f} W, {100 * r['dev_from_full']:+.2f} % from "
                  f"the full window's {r['full_W']:.4f} W{' WRONG' if r['wrong'] else ''}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
