"""From a raw case mapping to a complete :class:`~solver.case.record.Case`: validation, the
defaults, the derived numbers and the ``auto`` decisions (docs/case-file.md)."""
from __future__ import annotations

import math
import os
import re

from solver.case import decisions
from solver.case.motion_table import resolve_motion
from solver.case.record import Case, is_disturbed
from solver.case.schema import (EARLY_STOP_SCHEMA, FORCING_SCHEMA, LIQUID_INLINE_KEYS,
                                MODEL_SCHEMA, OUTPUT_SCHEMA, TANK_KEYS, TOP_KEYS, WAVE_KEYS,
                                CaseError, apply_schema, case_name, check_mapping, check_value,
                                fail, validate_probes)
from solver.case.support_law import expected_period_error
from solver.physics.linear import natural_frequency
from solver.physics.liquids import LIQUIDS
from solver.physics.motion import MotionError
from solver.sph.discretisation import lattice, lattice_counts, smoothing_length


def _tank(raw):
    for k in ("tank", "fill_height", "liquid", "resolution"):
        if k not in raw:
            raise CaseError(f"case key '{k}': missing (required)")
    tank = raw["tank"]
    check_mapping("tank", tank, TANK_KEYS)
    for k in TANK_KEYS:
        if k not in tank:
            raise CaseError(f"case key 'tank.{k}': missing (required)")
        check_value(f"tank.{k}", tank[k], "number", ">0")
    L, W, D = float(tank["length"]), float(tank["width"]), float(tank["height"])
    H = check_value("fill_height", raw["fill_height"], "number", ">0")
    if H >= D:
        fail("fill_height", H, f"allowed: 0 < fill_height < tank.height = {D}")
    return L, W, D, float(H)


def _liquid(liquid):
    """(name, rho0, nu) of a liquid name or an inline liquid."""
    if isinstance(liquid, str):
        if liquid not in LIQUIDS:
            fail("liquid", liquid, "allowed: " + ", ".join(sorted(LIQUIDS))
                 + " or a mapping {density, kinematic_viscosity}")
        return liquid, LIQUIDS[liquid]["density"], LIQUIDS[liquid]["kinematic_viscosity"]
    if isinstance(liquid, dict):
        check_mapping("liquid", liquid, LIQUID_INLINE_KEYS)
        for k in ("density", "kinematic_viscosity"):
            if k not in liquid:
                raise CaseError(f"case key 'liquid.{k}': missing (required for an inline liquid)")
            check_value(f"liquid.{k}", liquid[k], "number", ">0")
        return (str(liquid.get("name", "custom")), float(liquid["density"]),
                float(liquid["kinematic_viscosity"]))
    fail("liquid", liquid, "allowed: a liquid name or a mapping {density, kinematic_viscosity}")


def _forcing(raw):
    forcing = apply_schema("forcing", raw.get("forcing") or {}, FORCING_SCHEMA)
    if forcing["realization"] > 0 and not (forcing["transverse_perturbation"] > 0
                                           and forcing["perturbation_periods"] > 0
                                           and forcing["amplitude"] > 0):
        fail("forcing.realization", forcing["realization"],
             "allowed: 0 unless the case has a transverse seed (forcing.amplitude, "
             "forcing.transverse_perturbation and forcing.perturbation_periods > 0): "
             "realizations differ only in it")
    return forcing


def _resolution(raw, L, W, H):
    N = check_value("resolution", raw["resolution"], "int", ">0")
    nx, ny, _, _ = lattice_counts(L, W, H, N)
    if N < 2 or nx < 2 or ny < 2:
        fail("resolution", N, f"allowed: a resolution that gives at least 2 particle layers in "
             f"every direction (this gives {nx} x {ny} x {N})")
    return N


def _end_time(raw, period):
    has_p, has_t = "duration_periods" in raw, "end_time" in raw
    if has_p == has_t:
        raise CaseError("case key 'duration_periods' / 'end_time': give exactly one of the two")
    if has_p:
        return check_value("duration_periods", raw["duration_periods"], "number", ">0") * period
    return float(check_value("end_time", raw["end_time"], "number", ">0"))


def _initial_wave(wave, H):
    if wave is None:
        return None
    check_mapping("initial_wave", wave, WAVE_KEYS)
    mode = wave.get("mode", [1, 0])
    if (not isinstance(mode, list) or len(mode) != 2
            or not all(isinstance(m, int) and not isinstance(m, bool) and m >= 0 for m in mode)
            or mode == [0, 0]):
        fail("initial_wave.mode", mode, "allowed: [m, n] with integers m, n >= 0, not both 0")
    a = check_value("initial_wave.amplitude", wave.get("amplitude", 0.0), "number", ">=0")
    if a >= 0.5 * H:
        fail("initial_wave.amplitude", a, f"allowed: 0 <= amplitude < fill_height/2 = {H / 2}")
    return {"mode": [int(mode[0]), int(mode[1])], "amplitude": float(a)}


REFINE_METHODS = ("lattice", "split", "settled")  # docs/model.md, "Refinement of a running flow"


def _start_from(raw, end_time):
    """``start_from: {run: PATH, time: SECONDS}``: the run starts from that run's state at that
    instant, refined to this case's resolution (solver.runtime.refine checks the run itself)."""
    sf = raw.get("start_from")
    if sf is None:
        return None
    if not isinstance(sf, dict):
        fail("start_from", sf, "allowed: a mapping {run: PATH, time: SECONDS}")
    check_mapping("start_from", sf, ("run", "time", "method", "sha256"))
    for k in ("run", "time"):
        if k not in sf:
            raise CaseError(f"case key 'start_from.{k}': missing (required)")
    if not isinstance(sf["run"], str) or not sf["run"].strip():
        fail("start_from.run", sf["run"], "allowed: the path of a complete run file (.h5)")
    t = check_value("start_from.time", sf["time"], "number", ">=0")
    if t >= end_time:
        fail("start_from.time", t, f"allowed: before the end of the run ({end_time:.6g} s)")
    method = sf.get("method", "lattice")
    if method not in REFINE_METHODS:
        fail("start_from.method", method, "allowed: " + ", ".join(REFINE_METHODS))
    out = {"run": os.path.abspath(sf["run"]), "time": float(t)}
    if method != "lattice":  # (the default is not written: the case hash stays as it was)
        out["method"] = method
    if "sha256" in sf:  # the parent pinned: a changed file is refused
        sha = sf["sha256"].lower() if isinstance(sf["sha256"], str) else sf["sha256"]
        if not (isinstance(sha, str) and re.fullmatch(r"[0-9a-f]{64}", sha)):
            fail("start_from.sha256", sha, "allowed: the parent's SHA-256, 64 hex digits "
                 "(as its refined runs record it: parent_sha256)")
        out["sha256"] = sha
    return out


def _early_stop(raw, forcing, motion, end_time, period):
    """``early_stop``: true (the defaults), a mapping of EARLY_STOP_SCHEMA's keys, or false/null
    (off, the default).  Only a forced run has a quasi-periodic window to converge."""
    es = raw.get("early_stop")
    if es is None or es is False:
        return None
    if es is True:
        es = {}
    if not isinstance(es, dict):
        fail("early_stop", es, "allowed: true, false, or a mapping with keys "
             + ", ".join(EARLY_STOP_SCHEMA))
    out = apply_schema("early_stop", es, EARLY_STOP_SCHEMA)
    out = {k: (v if EARLY_STOP_SCHEMA[k][0] == "int" else float(v)) for k, v in out.items()}
    if not -1.0 <= out["max_lag1"] <= 1.0:
        fail("early_stop.max_lag1", out["max_lag1"], "allowed: a number from -1 to 1")
    if not forcing["amplitude"] > 0 and motion is None:
        fail("early_stop", raw.get("early_stop"), "allowed only for a forced run "
             "(forcing.amplitude > 0 or a motion table): a free decay has no quasi-periodic "
             "window to converge")
    if out["window_periods"] * period > end_time * (1 + 1e-9):
        fail("early_stop.window_periods", out["window_periods"], "allowed: at most the run's "
             f"{end_time / period:.4g} periods (the window is the last periods before the end)")
    if out["min_periods"] > out["window_periods"]:
        fail("early_stop.min_periods", out["min_periods"], "allowed: at most "
             f"early_stop.window_periods ({out['window_periods']:g})")
    return out


def _motion(raw, forcing, tank, end_time):
    if raw.get("motion") is None:
        return None
    if forcing["amplitude"] > 0:
        fail("forcing.amplitude", forcing["amplitude"], "allowed: 0 (or absent) with a "
             "motion table: the table replaces the harmonic forcing")
    try:
        return resolve_motion(raw["motion"], tank, end_time)
    except MotionError as exc:
        raise CaseError(str(exc)) from None


def resolve(raw: dict) -> Case:
    """Validate a raw case mapping and derive everything the solver needs (raises CaseError)."""
    check_mapping("", raw, TOP_KEYS)
    L, W, D, H = _tank(raw)
    liquid_name, rho0, nu = _liquid(raw["liquid"])
    forcing = _forcing(raw)
    sigma1 = natural_frequency(L, W, H, 1, 0)
    T1 = 2 * math.pi / sigma1
    period = T1 if forcing["period"] == "auto" else float(forcing["period"])
    N = _resolution(raw, L, W, H)
    end_time = _end_time(raw, period)
    wave = _initial_wave(raw.get("initial_wave"), H)
    model = apply_schema("model", raw.get("model") or {}, MODEL_SCHEMA)
    output = apply_schema("output", raw.get("output") or {}, OUTPUT_SCHEMA)
    output["probes"] = validate_probes(output["probes"], L, W, D)
    motion = _motion(raw, forcing, (L, W, D), end_time)
    start_from = _start_from(raw, end_time)
    early_stop = _early_stop(raw, forcing, motion, end_time, period)
    amplitude = float(forcing["amplitude"])

    nx, ny, nz, dx_h, dy_h, dz, dx = lattice(L, W, H, N)
    if model["neighbour_inner_skin"] > model["neighbour_skin"]:
        fail("model.neighbour_inner_skin", model["neighbour_inner_skin"],
             f"allowed: 0 <= neighbour_inner_skin <= neighbour_skin ({model['neighbour_skin']})")
    dec = {}
    # the resolved support replaces "auto" in the model mapping: downstream sees 2h/dx
    model["kernel_support"], dec["kernel_support"] = decisions.kernel_support(
        model["kernel_support"], N)
    h = smoothing_length(model["kernel_support"], dx)
    period_error = expected_period_error(N, model["kernel_support"])
    u_lin = decisions.linear_flow_speed(L, W, H, amplitude, period, wave, motion)
    c0, dec["sound_speed"] = decisions.sound_speed(model["sound_speed"], u_lin, H)
    u_max, dec["shifting_u_max"] = decisions.shifting_speed(model["shifting_u_max"], u_lin, c0, H,
                                                            motion)
    boundary, dec["boundary"] = decisions.wall_condition(model["boundary"], L, W, H, nu, sigma1, dx)
    turbulence, dec["turbulence"] = decisions.turbulence(
        model["turbulence"], model["smagorinsky_constant"], H, nu)
    damping = decisions.les_wall_damping(model["les_wall_damping"], turbulence, boundary,
                                         model["smagorinsky_constant"], model["kernel_support"])
    if damping is not None:
        dec["les_wall_damping"] = damping
    disturbed = is_disturbed(amplitude, wave, motion)
    dec["roof"] = decisions.roof_note(H, D, u_max, disturbed, h, model["neighbour_skin"])
    cap, dec["delta_max"] = decisions.diffusion_limit(model["delta_max"], h, c0, model["cfl"],
                                                      model["dt_viscous_factor"])
    shifting, dec["shifting"] = decisions.shifting(model["shifting"], disturbed)

    return Case(
        name=case_name(raw.get("name", liquid_name)), length=L, width=W, height=D, depth=H,
        liquid_name=liquid_name, rho0=float(rho0), nu=float(nu), amplitude=amplitude,
        period=float(period), ramp_periods=float(forcing["ramp_periods"]),
        transverse_perturbation=float(forcing["transverse_perturbation"]),
        perturbation_periods=float(forcing["perturbation_periods"]),
        resolution=int(N), end_time=float(end_time), initial_wave=wave, model=model, output=output,
        realization=int(forcing["realization"]), forcing_phase=float(forcing["phase"]),
        forcing_direction={"x": 0.0, "y": 90.0}.get(forcing["direction"], forcing["direction"]),
        motion=motion, nx=nx, ny=ny, nz=nz, dx_h=dx_h, dy_h=dy_h, dz=dz, dx=dx, h=h,
        sigma1=sigma1, T1=T1, sigma1_numerical=sigma1 / (1.0 + period_error),
        period_error_expected=period_error, c0=c0, u_max=u_max, boundary=boundary,
        shifting=shifting, nu_delta_cap=cap, turbulence=turbulence, decisions=dec,
        start_from=start_from, early_stop=early_stop)
