"""A run that starts from another run's state at a finer resolution (``sph-slosh refine``, the
case key ``start_from``; docs/case-file.md, docs/model.md "Refinement of a running flow").

The parent is a complete run file at one of its snapshots, or a checkpoint at its own instant
(read and checked by solver.runtime.parent).  The
fine state fills the liquid the parent's particles occupy with the fine case's lattice
(solver.sph.refine), its velocity and pressure interpolated by first-order MLS; total mass and momentum are those of the parent exactly.  The
new run continues the parent's series (its samples before the instant are copied, so the output
covers t = 0 to the end), its integrated works (W_NF, E_V, E_V_turb, E_N, ...), its forcing (a
function of the absolute time) and its energy budget: the jump of the mechanical energy that the
refinement makes is recorded (``refine_*`` attributes) and taken out of E_diss_balance, so the
budget still closes from t = 0.
"""
from __future__ import annotations

import numpy as np

from solver.physics.constants import G
from solver.runtime.parent import RefineError
from solver.sph.eos import pressure
from solver.sph.integrate import State


def raw_of_case(d):
    """The raw case (case-file keys) of a resolved case dict (an output's ``case_yaml``): what
    resolve() turns back into the same case.  A kernel support the parent chose automatically
    is ``auto`` again, so that the fine resolution decides its own."""
    from solver.physics.liquids import LIQUIDS
    lq = LIQUIDS.get(d["liquid_name"])
    liquid = (d["liquid_name"] if lq and lq["density"] == d["rho0"]
              and lq["kinematic_viscosity"] == d["nu"] else
              {"name": d["liquid_name"], "density": d["rho0"], "kinematic_viscosity": d["nu"]})
    direction = {0.0: "x", 90.0: "y"}.get(float(d.get("forcing_direction", 0.0)),
                                          d.get("forcing_direction"))
    model = dict(d["model"])
    if "set by the user" not in str(d.get("decisions", {}).get("kernel_support", "set by the user")):
        model["kernel_support"] = "auto"
    raw = {"name": d["name"], "tank": {"length": d["length"], "width": d["width"],
                                       "height": d["height"]},
           "fill_height": d["depth"], "liquid": liquid,
           "forcing": {"amplitude": d["amplitude"], "period": d["period"],
                       "ramp_periods": d["ramp_periods"],
                       "transverse_perturbation": d["transverse_perturbation"],
                       "perturbation_periods": d["perturbation_periods"],
                       "realization": d.get("realization", 0), "phase": d.get("forcing_phase", 0.0),
                       "direction": direction},
           "resolution": d["resolution"], "end_time": d["end_time"], "model": model,
           "output": dict(d["output"])}
    if d.get("initial_wave"):
        raw["initial_wave"] = d["initial_wave"]
    if d.get("early_stop"):  # (a refined run's window may stop early as its parent's)
        raw["early_stop"] = dict(d["early_stop"])
    if d.get("motion"):
        m = d["motion"]
        raw["motion"] = {"file": m["file"], "pivot": m["pivot"],
                         "interpolation": m["interpolation"]}
    return raw


def parent_masses(parent):
    """The parent's particle masses: the snapshot's, or (a snapshot written before masses were
    stored) the hydrostatic lattice's, which a run keeps unchanged (no initial wave)."""
    if parent["mass"] is not None:
        return np.asarray(parent["mass"], dtype=np.float64)
    if parent["case"].get("initial_wave"):
        raise RefineError(f"start_from.run '{parent['path']}': its snapshots carry no masses and "
                          "its initial wave changed them; rerun the parent with this version")
    from solver.case import resolve
    from solver.sph.initial import hydrostatic_state
    pc = resolve(raw_of_case(parent["case"]))
    m = hydrostatic_state(pc)[3]
    if len(m) != len(parent["pos"]):
        raise RefineError(f"start_from.run '{parent['path']}': {len(parent['pos'])} particles in "
                          f"the snapshot, {len(m)} in its lattice")
    return m


def refined_state(case, parent, settled=None, coarse_settled=None):
    """(State at the parent's instant on the fine case's lattice, report dict).  ``settled``,
    ``coarse_settled``: (pos, rho, mass) of the fine and of the parent's case's settled states at
    rest, for the method ``settled``."""
    from solver.sph import refine as rf
    box = (case.length, case.width, case.height)
    X = np.asarray(parent["pos"], dtype=np.float64)
    U = np.asarray(parent["vel"], dtype=np.float64)
    rho_c = np.asarray(parent["density"], dtype=np.float64)
    m_c = parent_masses(parent)
    vol_c = m_c / rho_c
    h_c = float(parent["case"]["h"])
    fine_vol = case.dx_h * case.dy_h * case.dz
    method = case.start_from.get("method", "lattice")
    M = float(m_c.sum())
    extra = {}
    p_c = np.asarray(parent["pressure"], dtype=np.float64)
    if method == "settled":
        pts, p_eq, vol_s, stretch, dep_c, extra = _stretched_settled(
            case, parent, settled, coarse_settled, X, vol_c, h_c, box)
        p_c = p_c - dep_c  # the coarse discretisation's own equilibrium out, the fine one in
        threshold = float("nan")
    elif method == "split":
        k = case.resolution // int(parent["resolution"])
        pc = parent["case"]
        pts, owner = rf.split_children(X, k, (pc["dx_h"], pc["dy_h"], pc["dz"]), box,
                                       (case.dx_h, case.dy_h, case.dz))
        threshold = float("nan")
    else:
        cand = rf.candidate_lattice(case.nx, case.ny, case.dx_h, case.dy_h, case.dz,
                                    case.height)
        try:
            pts, colour, threshold = rf.fill_liquid(X, vol_c, h_c, box, cand, fine_vol)
        except ValueError as exc:
            raise RefineError(str(exc)) from None
    fields = np.column_stack([U, p_c])
    vals, mls_share = rf.interpolate(pts, X, vol_c, fields, h_c, box)
    p = vals[:, 3]
    if method == "settled":  # the settled state's departure from hydrostatics, stretched
        p = p + p_eq
    rho = case.rho0 + p / (case.c0 * case.c0)  # the linear EOS, inverted
    if method == "split":  # each child carries 1/k^3 of its parent's mass
        mass = m_c[owner] / k ** 3
    elif method == "settled":  # m = rho V with the stretched volume (as the initial wave)
        mass = rho * vol_s * stretch
        mass *= M / mass.sum()
    else:
        mass = rho * fine_vol
        mass *= M / mass.sum()
    vel = vals[:, :3].copy()
    P_c = (m_c[:, None] * U).sum(axis=0)
    vel = momentum_corrected(vel, mass, P_c)
    state = State(np.ascontiguousarray(pts), np.ascontiguousarray(vel), rho, mass,
                  parent["t"], parent["step"], dict(parent["works"]), parent["n_reflections"])
    e_k_c, e_p_c = _mechanical_energies(m_c, U, X)
    e_k_f, e_p_f = _mechanical_energies(mass, vel, pts)
    report = {"refine_method": method, "refine_parent_n": len(X), "refine_n": len(pts),
              "refine_colour_threshold": threshold,
              "refine_mls_share": mls_share, "refine_mass_coarse": M,
              "refine_mass_fine": float(mass.sum()),
              "refine_momentum_error": float(np.abs((mass[:, None] * vel).sum(axis=0) - P_c).max()),
              "refine_E_K_coarse": e_k_c, "refine_E_K_fine": e_k_f,
              "refine_E_P_coarse": e_p_c, "refine_E_P_fine": e_p_f,
              "refine_volume_coarse": float(vol_c.sum()),
              "refine_volume_fine": float((mass / rho).sum()), **extra}
    return state, report


SETTLED_MISFIT_WARN = 0.01  # share of the fine particles the stretched settled state puts
# outside the coarse liquid (colour < 1/2) above which the method is a poor fit to the scene


def _departure(settled, c0, rho0, area):
    """(p - rho0 g (H0 - z) of every particle, H0) of a settled state at rest, H0 its mean depth:
    how its discrete equilibrium departs from hydrostatics (mostly in the top and bottom layers,
    where the kernel is cut by the surface and the floor)."""
    pos, rho, m = (np.asarray(a, dtype=np.float64) for a in settled)
    H0 = float((m / rho).sum()) / area
    return pressure(c0 * c0, rho, rho0) - rho0 * G * (H0 - pos[:, 2]), H0


def _departure_profile(settled, c0, rho0, dz, area):
    """(normalised heights z/H0 of the layers, their mean departure, H0) of a settled state."""
    pos = np.asarray(settled[0], dtype=np.float64)
    dep, H0 = _departure(settled, c0, rho0, area)
    k = np.floor(pos[:, 2] / dz).astype(np.int64)
    layers = [i for i in range(int(k.max()) + 1) if np.any(k == i)]
    zl = np.array([pos[k == i, 2].mean() for i in layers]) / H0
    return zl, np.array([dep[k == i].mean() for i in layers]), H0


def _stretched_settled(case, parent, settled, coarse_settled, X, vol_c, h_c, box):
    """The fine case's settled state at rest with each column stretched to the coarse liquid's
    thickness there: (positions, pressure departure from hydrostatics of the settled state
    stretched with its column, settled volumes m/rho, stretch factors, the coarse particles'
    departure of their own settled state (layer profile, stretched with their columns) to take
    out of their pressure before the interpolation, report entries)."""
    from solver.sph import refine as rf
    if settled is None or coarse_settled is None:
        raise RefineError("start_from.method = settled: no settled state of the fine and the "
                          "coarse case given")
    pos_s, rho_s, m_s = (np.asarray(a, dtype=np.float64) for a in settled)
    cand = rf.candidate_lattice(case.nx, case.ny, case.dx_h, case.dy_h, case.dz, case.height)
    thick = rf.column_thickness(rf.colour_at(cand, X, vol_c, h_c, box), case.nx, case.ny,
                                case.dz)
    thick *= float(vol_c.sum()) / (float(thick.sum()) * case.dx_h * case.dy_h)
    vol_s = m_s / rho_s
    dep_s, H0 = _departure(settled, case.c0, case.rho0, case.length * case.width)
    stretch = rf.bilinear(thick, pos_s[:, 0], pos_s[:, 1], case.dx_h, case.dy_h) / H0
    pts = pos_s.copy()
    pts[:, 2] = np.minimum(pos_s[:, 2] * stretch, case.height - 0.5 * case.dz)
    p_eq = stretch * dep_s
    misfit = float(np.mean(rf.colour_at(pts, X, vol_c, h_c, box) < 0.5))
    pc = parent["case"]
    zl, dl, H0c = _departure_profile(coarse_settled, float(pc["c0"]), float(pc["rho0"]),
                                     float(pc["dz"]), case.length * case.width)
    s_c = rf.bilinear(thick, X[:, 0], X[:, 1], case.dx_h, case.dy_h) / H0c
    dep_c = s_c * np.interp(X[:, 2] / (s_c * H0c), zl, dl)
    extra = {"refine_misfit": misfit, "refine_stretch_min": float(stretch.min()),
             "refine_stretch_max": float(stretch.max())}
    return np.ascontiguousarray(pts), p_eq, vol_s, stretch, dep_c, extra


def momentum_corrected(vel, mass, P):
    """The velocities with the momentum ``P`` exactly: each component d moved by
    lambda_d |u_d|, lambda_d = (P_d - sum m u_d) / sum m |u_d|, so the correction follows the
    flow and leaves at rest what is at rest (a wall-normal velocity at a wall stays zero).  A
    uniform shift instead would set the whole liquid moving against the walls: an acoustic mode
    of amplitude rho c0 du, which at 0.5 mm/s is the pressure noise of a refined free decay."""
    vel = np.array(vel, dtype=np.float64)
    dP = np.asarray(P, dtype=np.float64) - (mass[:, None] * vel).sum(axis=0)
    w = np.abs(vel)
    for d in range(3):
        den = float((mass * w[:, d]).sum())
        if den > 0.0:
            vel[:, d] += dP[d] / den * w[:, d]
        else:  # (a liquid at rest in this component: nothing to follow)
            vel[:, d] += dP[d] / float(mass.sum())
    return vel


def _mechanical_energies(mass, vel, pos):
    """(E_K, E_P) [J] of a particle set: 1/2 sum m |u|^2 and sum m g z, as the stage sums."""
    return 0.5 * float((mass * (vel * vel).sum(axis=1)).sum()), G * float((mass * pos[:, 2]).sum())


def parent_attrs(parent):
    return {"parent_path": parent["path"], "parent_sha256": parent["sha256"],
            "parent_time": parent["t"], "parent_resolution": parent["resolution"],
            "parent_samples": parent["index"],
            # (its wall time up to the instant, taken now: a checkpoint is overwritten later)
            "parent_wall_to_switch": float(parent.get("wall_to_switch", float("nan")))}
