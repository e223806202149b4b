"""When a run samples and writes snapshots: the cadences and counts from the case's output keys."""
from __future__ import annotations

from solver.case import Case

SNAPSHOTS_AUTO_COUNT = 20  # output.snapshot_every_periods: auto gives about this many snapshots


def snapshot_cadence(case: Case):
    """Snapshot interval [s] of output.snapshot_every_periods (auto: every max(1, round(D/20))
    forcing periods for a run of D periods), or None."""
    every = case.output["snapshot_every_periods"]
    if every is None:
        return None
    if every == "auto":
        every = max(1, round(case.end_time / case.period / SNAPSHOTS_AUTO_COUNT))
    return every * case.period


MAX_SNAPSHOTS = 100_000  # more snapshots than this is an input error, whatever the disk


def snapshot_count(case: Case):
    """An upper bound of the number of snapshots a run writes, without listing them."""
    o = case.output
    step = snapshot_cadence(case)
    cadence = int(case.end_time / step + 1e-9) + 1 if step else 0
    return cadence + len(o["snapshot_times"]) + len(o["snapshot_periods"]) + 1


def sample_count(case: Case):
    """The number of time-series samples of a run."""
    return int(case.end_time / (case.output["sample_every_periods"] * case.period) + 1e-9) + 2


def snapshot_times(case: Case):
    """(times within [0, end], requested times beyond the end).  The final state is always one.
    Raises CaseError for more than MAX_SNAPSHOTS (an interval far too short)."""
    from solver.case import CaseError
    n = snapshot_count(case)
    if n > MAX_SNAPSHOTS:
        raise CaseError(f"output.snapshot_every_periods = {case.output['snapshot_every_periods']}: "
                        f"gives {n:.3g} snapshots in {case.end_time / case.period:.4g} periods; "
                        f"allowed: at most {MAX_SNAPSHOTS} (a larger interval, or null for none)")
    o = case.output
    times = set(o["snapshot_times"]) | {p * case.period for p in o["snapshot_periods"]}
    step = snapshot_cadence(case)
    if step:
        times |= {k * step for k in range(int(case.end_time / step + 1e-9) + 1)}
    eps = 1e-9 * case.period
    beyond = sorted(t for t in times if t > case.end_time + eps)
    inside = sorted(t for t in times if 0.0 <= t <= case.end_time + eps)
    if not inside or inside[-1] < case.end_time - eps:
        inside.append(case.end_time)
    return inside, beyond
