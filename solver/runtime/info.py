"""What ``sph-slosh info`` prints before a run: the case, its discretisation, the model choices
and decisions, and the estimates of wall time, output size and memory."""
from __future__ import annotations

import math

from solver.physics.linear import natural_frequency


def estimated_output_bytes(case):
    """Rough size of the output file plus two checkpoints [bytes] (counted, nothing listed)."""
    from solver.runtime.schedule import sample_count, snapshot_count
    n = case.n_fluid
    series = 80 * 8 * sample_count(case)
    return int(3 * series + snapshot_count(case) * n * 10 * 8 + 2 * n * 11 * 8 + 1e6)


def info_text(case, threads=1, jobs=1):
    """What ``sph-slosh info`` prints: the case, its discretisation, the choices and decisions,
    and the estimates of wall time and memory."""
    from solver.sph.discretisation import Discretisation
    disc = Discretisation.of(case)
    from solver.runtime.cost import estimate
    est = estimate(case, threads, jobs)
    lines = _info_case_lines(case, disc, _ghost_count(case, disc), est)
    lines += _info_probe_lines(case) + _info_model_lines(case)
    lines += _info_estimate_lines(case, est, threads, jobs)
    return "\n".join(lines)


def _ghost_count(case, disc):
    """The ghosts of the lattice at t = 0 (counted, or estimated for a large lattice)."""
    import numpy as np

    from solver.sph.initial import lattice
    from solver.sph.walls import generate_ghosts
    if case.n_fluid <= INFO_LATTICE_MAX:  # the ghost count of the lattice itself
        pos, _ = lattice(case)
        return f"~{generate_ghosts(pos, np.array(disc.bounds), disc.reach)[0].shape[0]}"
    else:  # too large to build here: the layers' volume
        lay = math.ceil(disc.reach / case.dx)
        return (f"~{case.n_fluid * ((case.nx + 2 * lay) * (case.ny + 2 * lay) * (case.nz + lay) / max(case.n_fluid, 1) - 1):.3g}"
                  " (estimated)")


def _early_stop_lines(case):
    """What the case key early_stop does to this run (no line without it)."""
    es = case.early_stop
    if es is None:
        return []
    from solver.runtime.window_stop import WindowStop
    t0 = WindowStop(case).t_start
    first = t0 + es["min_periods"] * case.period
    return [f"early stop     the window from t = {t0:.4g} s ({t0 / case.period:.4g} T) may end at "
            f"a whole period from {first:.4g} s ({first / case.period:.4g} T) on, once P_diss is "
            f"converged (95 % interval < {100 * es['ci_share']:g} %, lag-1 <= "
            f"{es['max_lag1']:g}, drift <= {100 * es['max_drift']:g} %, regime unchanged); the "
            "estimates below are for the whole run"]


def _info_case_lines(case, disc, ghosts, est):
    from solver.runtime.schedule import sample_count, snapshot_cadence, snapshot_count
    from solver.runtime.settling import settling_time
    two_h = disc.two_h
    m = case.model
    dt_ac = disc.dt_acoustic
    dt_visc = disc.dt_viscous(case.nu)
    dt = min(dt_ac, dt_visc)
    n_snaps = snapshot_count(case)
    cadence = snapshot_cadence(case)
    sf = case.start_from
    start = ([f"start from     {sf['run']} at t = {sf['time']:.6g} s ({sf['time'] / case.period:.4g} T), "
              f"refined to N = {case.resolution} (the parent's liquid on this lattice, about "
              f"{case.n_fluid} particles; no settling; the estimates cover the run from there)"]
             if sf else [])
    return start + [
        f"case           {case.name}: {case.liquid_name} (rho0 = {case.rho0} kg/m^3, nu = {case.nu:.4g} m^2/s)",
        f"tank           L x W x D = {case.length} x {case.width} x {case.height} m, fill H = {case.depth} m",
        f"resolution     N = H/dz = {case.resolution}: lattice {case.nx} x {case.ny} x {case.nz} = "
        f"{case.n_fluid} fluid particles, {ghosts} ghosts at t = 0",
        f"spacing        dx = V0^(1/3) = {case.dx * 1e3:.3f} mm (dx_h = {case.dx_h * 1e3:.3f}, "
        f"dy_h = {case.dy_h * 1e3:.3f}, dz = {case.dz * 1e3:.3f} mm)",
        f"kernel         Wendland C2, 2h = {m['kernel_support']:g} dx = {two_h * 1e3:.3f} mm",
        f"sound speed    c0 = {case.c0:.4g} m/s",
        f"time step      acoustic {dt_ac:.4g} s, viscous {dt_visc:.4g} s -> <= {dt:.4g} s "
        f"({'viscous' if dt_visc < dt_ac else 'acoustic'} governs at start); ~{est['steps']} steps",
        f"settling       {settling_time(case):.4g} s before t = 0, ~{est['settle_steps']} steps "
        "(cached: runs that share its inputs settle once)",
        f"duration       {case.end_time:.4g} s = {case.end_time / case.period:.4g} forcing periods",
        *_early_stop_lines(case),
        (f"forcing        A = {case.amplitude} m, T = {case.period:.5g} s (T/T1 = "
         f"{case.period / case.T1:.4g}), ramp {case.ramp_periods} T") if case.motion is None else
        (f"motion         {case.motion['file']}: {', '.join(case.motion['columns'])}, "
         f"{case.motion['interpolation']} interpolation, up to t = {case.motion['t_end']:.6g} s "
         f"(the time unit T = {case.period:.5g} s)"),
        numerical_mode_line(case),
        f"Reynolds       Re = sqrt(gH) H / nu = {case.reynolds:.4g}",
        f"boundary layer Stokes sqrt(2 nu/sigma1) = {case.stokes_layer * 1e3:.3f} mm "
        f"= {case.stokes_layer / case.dx:.3f} dx",
        f"snapshots      {'<= ' if n_snaps > 1 else ''}{n_snaps} ("
        + (f"every {cadence / case.period:.4g} T, " if cadence else "")
        + f"the final state included), {n_snaps * case.n_fluid * 80 / 1e6:.3g} MB; "
        f"{sample_count(case)} samples; output + checkpoints ~{estimated_output_bytes(case) / 1e6:.3g} MB",
    ]


def _info_probe_lines(case):
    lines = []
    for pr in case.output["probes"]:
        where = (f"x = {pr['x']:.4g}, y = {pr['y']:.4g} m (height of the free surface, column "
                 f"rule: +-{case.dx_h * 1e3:.3g} x {case.dy_h * 1e3:.3g} mm, resolution dz = "
                 f"{case.dz * 1e3:.3g} mm)" if pr["type"] == "elevation" else
                 f"at {pr['position']} m (kernel-interpolated over 2h = {2e3 * case.h:.3g} mm, "
                 "ghosts included on a wall; nan out of the liquid)")
        lines.append(f"probe          {pr['name']}: {pr['type']} {where}")
    return lines


def _info_model_lines(case):
    lines = []
    for mn in ((1, 0), (0, 1), (1, 1), (2, 0)):
        s = natural_frequency(case.length, case.width, case.depth, *mn)
        lines.append(f"mode {mn}       sigma = {s:.5g} rad/s, T = {2 * math.pi / s:.5g} s")
    lines.append("model choices:")
    for k, v in case.model.items():
        lines.append(f"  {k:26s} {v}")
    lines.append("decisions:")
    for k, v in case.decisions.items():
        lines.append(f"  {k:26s} {v}")
    return lines


def _info_estimate_lines(case, est, threads, jobs):
    from solver.runtime.checks import case_warnings
    from solver.runtime.cost import format_seconds
    lines = []
    u = est["uncertainty"]
    lines.append(
        f"wall-time estimate  ~{format_seconds(est['wall_s'])} (-{100 * u:.0f} %/+{100 * u:.0f} %) "
        f"on {threads} thread(s){f', {jobs} runs sharing the machine' if jobs > 1 else ''}: kernels "
        f"{format_seconds(est['compile_s'])} ({'cached' if est['cached'] else 'first compilation'}), "
        f"settling {format_seconds(est['settle_s'])} (none if cached), run "
        f"{format_seconds(est['run_s'])}; "
        + (f"this machine's speed factor {est['speed_factor']:.3g} from {est['speed_source']}"
           if est["speed_source"] else "for the development machine: run 'sph-slosh calibrate' "
           "once to scale it to this one")
        + " (docs/performance.md)")
    if case.model["backend"] == "cuda":
        from solver.runtime.cost import gpu_estimate
        g = gpu_estimate(case)
        lines.append(f"cuda estimate       ~{format_seconds(g['wall_s'])} on one GPU at an assumed "
                     f"{g['fps']:.3g} fluid-particle steps/s (not measured yet: "
                     "benchmarks/gpu_check.sh measures it; docs/backends.md)")
    from solver.runtime.cost import memory_limits_mb
    limits = memory_limits_mb()
    if limits:
        avail, what, hard = min(limits, key=lambda x: x[0])
        refuse = (": 'run' would refuse it" + ("" if hard else ", see --max-memory")
                  if est["memory_mb"] > avail else "")
        lines.append(f"memory estimate     ~{est['memory_mb']:,.0f} MB peak ({avail:,.0f} MB "
                     f"{what}{refuse})")
    else:
        lines.append(f"memory estimate     ~{est['memory_mb']:,.0f} MB peak")
    for w in case_warnings(case):
        lines.append(f"warning: {w}")
    return lines


INFO_LATTICE_MAX = 2_000_000  # info builds the lattice (for the exact ghost count) up to this


def numerical_mode_line(case):
    """What the measured period-error law expects of this discretisation (solver/support_law.py)."""
    if not math.isfinite(case.period_error_expected):
        return ("numerical mode no measured period-error law for 2h = "
                f"{case.model['kernel_support']:g} dx: sigma1 of the discretised tank unknown")
    from solver.case.support_law import FIT_RANGE
    sig = 2 * math.pi / case.period
    extra = ("" if FIT_RANGE[0] <= case.resolution <= FIT_RANGE[1] else
             f", extrapolated: the law is measured at N = {FIT_RANGE[0]}-{FIT_RANGE[1]}")
    return (f"numerical mode expected sigma1 of the discretised tank {case.sigma1_numerical:.5g} rad/s "
            f"(period error {100 * case.period_error_expected:+.2f} % at N = {case.resolution}, "
            f"2h = {case.model['kernel_support']:g} dx{extra}): forcing sigma/sigma1 = {sig / case.sigma1:.4f} "
            f"of the theory, {case.sigma_ratio_numerical:.4f} of the discretised tank")
