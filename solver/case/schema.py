"""The case-file schema (docs/case-file.md): the keys of every section, their kinds, constraints
and defaults, and the checks that turn a raw value into a valid one. Every error is a
:class:`CaseError` whose message is one line naming the key, the value and what is allowed."""
from __future__ import annotations

import copy
import math
import re

from solver.util.textfile import InputError, excerpt

KERNEL_SUPPORT_MIN = 1.5  # model.kernel_support [dx]: below, a particle has almost no neighbours


class CaseError(InputError):
    """Invalid case input (exit code 2)."""

# ----------------------------------------------------------------------------------------------
# Schema: key -> (kind, constraint, default).  kind: "number", "int", "bool", "str", "choice",
# "number_or_auto", "list", "mapping".  constraint: ">0", ">=0", or the tuple of allowed choices.

MODEL_SCHEMA = {
    "boundary": ("choice", ("auto", "free-slip", "no-slip"), "auto"),
    "turbulence": ("choice", ("auto", "les", "none"), "auto"),
    "density_diffusion": ("choice", ("dynamic", "constant", "off"), "dynamic"),
    "shifting": ("bool_or_auto", None, "auto"),
    "shifting_free_surface": ("choice", ("vicinity", "band"), "vicinity"),
    "shifting_u_max": ("number_or_auto", ">0", "auto"),
    "shifting_length": ("choice", ("2h", "dx"), "2h"),
    "shifting_normal": ("choice", ("lambda", "kernel"), "lambda"),
    "sound_speed": ("number_or_auto", ">0", "auto"),
    "kernel_support": ("number_or_auto", ">0", "auto"),
    "cfl": ("number", ">0", 0.6),
    "dt_force_factor": ("number", ">0", 0.3),
    "dt_viscous_factor": ("number", ">0", 0.031),
    "smagorinsky_constant": ("number", ">=0", 0.18),
    "les_wall_damping": ("choice", ("none", "mixing-length"), "none"),
    "delta_constant": ("number", ">=0", 6.0 / 2.7),
    "delta_length": ("choice", ("2h", "dx"), "2h"),
    "delta": ("number", ">=0", 0.1),
    "delta_max": ("number_or_auto_or_none", ">0", "auto"),
    "settling_time": ("number_or_auto", ">=0", "auto"),
    "settling_jitter": ("number", ">=0", 0.1),
    "neighbour_skin": ("number", ">=0", 0.1),
    "neighbour_inner_skin": ("number", ">=0", 0.03),
    "precision": ("choice", ("float32", "float64"), "float32"),
    "backend": ("choice", ("cpu", "cuda"), "cpu"),
}

OUTPUT_SCHEMA = {
    "sample_every_periods": ("number", ">0", 0.025),
    "snapshot_every_periods": ("number_auto_or_null", ">0", "auto"),
    "snapshot_periods": ("list", ">=0", []),
    "snapshot_times": ("list", ">=0", []),
    "progress_every_seconds": ("number", ">0", 5.0),
    "checkpoint_every_seconds": ("number", ">0", 300.0),
    "checkpoint_every_periods": ("number_or_none", ">0", None),
    # wave gauges and pressure probes, sampled with the time series (validate_probes)
    "probes": ("probes", None, []),
}
# early_stop: the measuring window may end once P_diss over its whole periods is converged
# (solver/runtime/window_stop.py holds the rule and the same defaults; docs/case-file.md)
EARLY_STOP_SCHEMA = {
    "window_periods": ("number", ">0", 20.0),
    "min_periods": ("int", ">=3", 5),
    "ci_share": ("number", ">0", 0.01),
    "max_lag1": ("number", None, 0.5),
    "max_drift": ("number", ">=0", 0.02),
    "max_growth": ("number", ">=0", 0.03),
    "swirl_ratio": ("number", ">0", 0.3),
}
PROBE_KEYS = {"elevation": ("name", "type", "x", "y"), "pressure": ("name", "type", "position")}

TOP_KEYS = ("tank", "fill_height", "liquid", "forcing", "resolution", "duration_periods",
            "end_time", "initial_wave", "model", "output", "name", "motion", "start_from", "early_stop")
TANK_KEYS = ("length", "width", "height")
FORCING_SCHEMA = {
    "amplitude": ("number", ">=0", 0.0),
    "period": ("number_or_auto", ">0", "auto"),
    "ramp_periods": ("number", ">=0", 0.0),
    "transverse_perturbation": ("number", ">=0", 1.0e-3),
    "perturbation_periods": ("number", ">=0", 2.0),
    "realization": ("int", ">=0", 0),
    # x = A erf(2t/tau) sin(2 pi t / T + phase) along `direction` (x, y or degrees from x)
    "phase": ("number", None, 0.0),
    "direction": ("direction", None, "x"),
}
# Realization k of a case (campaign key `realizations`) differs from realization 0 in one thing
# only: the transverse seed perturbation is eps (1 + REALIZATION_STEP k) instead of eps.
REALIZATION_STEP = 1.0e-3
LIQUID_INLINE_KEYS = ("density", "kinematic_viscosity", "name")
WAVE_KEYS = ("mode", "amplitude")


def fail(key, value, allowed):
    raise CaseError(f"case key '{key}': got {excerpt(value)}; {allowed}")


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+$")


def check_value(key, value, kind, constraint):
    # PyYAML (YAML 1.1) reads 1e-3 (no dot) as a string; accept it as the number it means.
    if isinstance(value, str) and kind not in ("choice",) and _FLOAT_RE.match(value.strip()):
        value = float(value)
    if kind == "choice":
        if value not in constraint:
            fail(key, value, "allowed: " + ", ".join(map(str, constraint)))
        return value
    if kind in ("bool", "bool_or_auto"):
        if not isinstance(value, bool) and not (kind == "bool_or_auto" and value == "auto"):
            fail(key, value, "allowed: true or false" + (" or auto" if kind == "bool_or_auto" else ""))
        return value
    if kind == "number_or_auto" and value == "auto":
        return value
    if kind == "number_or_none" and value is None:
        return value
    if kind == "number_auto_or_null":
        if value is None or value == "auto":
            return value
        if value == "none":
            return None
        kind = "number_or_auto_or_null"
    if kind == "number_or_auto_or_none":
        if value is None or value == "none" or value == "auto":
            return "none" if value is None else value
        kind = "number"
    if kind == "probes":  # output.probes: checked against the tank in validate_probes
        if not isinstance(value, list):
            fail(key, value, "allowed: a list of probes {name, type: elevation, x, y} or "
                  "{name, type: pressure, position: [x, y, z]}")
        return value
    if kind == "direction":  # forcing.direction: x, y or an angle in degrees from x
        if value in ("x", "y"):
            return value
        if not _is_number(value) or not math.isfinite(value):
            fail(key, value, "allowed: x, y or an angle in degrees from the x axis "
                  "(horizontal plane)")
        return float(value)
    if kind == "list":
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            fail(key, value, "allowed: a list of numbers")
        if constraint == ">=0" and any(v < 0 for v in value):
            fail(key, value, "allowed: a list of numbers >= 0")
        return [float(v) for v in value]
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            fail(key, value, "allowed: an integer")
    elif not _is_number(value):
        what = {"number_or_auto": "a number or 'auto'", "number_or_none": "a number or null",
                "number_or_auto_or_null": "a number, 'auto' or null"}
        fail(key, value, "allowed: " + what.get(kind, "a number"))
    if constraint == ">0" and not value > 0:
        fail(key, value, "allowed: a number > 0")
    if constraint == ">=0" and not value >= 0:
        fail(key, value, "allowed: a number >= 0")
    if constraint == ">=3" and not value >= 3:
        fail(key, value, "allowed: an integer >= 3")
    return value


def check_mapping(key, value, allowed):
    if not isinstance(value, dict):
        fail(key, value, "allowed: a mapping with keys " + ", ".join(allowed))
    for k in value:
        if k not in allowed:
            fail(f"{key}.{k}" if key else k, value[k],
                  "unknown key; allowed keys: " + ", ".join(allowed))


def apply_schema(prefix, raw, schema):
    check_mapping(prefix, raw, tuple(schema))
    out = {}
    for k, (kind, constraint, default) in schema.items():
        if k in raw:
            out[k] = check_value(f"{prefix}.{k}", raw[k], kind, constraint)
        else:
            out[k] = copy.deepcopy(default)
    return out


# ----------------------------------------------------------------------------------------------

NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]+")


def case_name(name):
    """A case name is a plain file-name stem: it names files and must not steer where they go."""
    if (not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or set(name) == {"."}
            or len(name) > 200):
        fail("name", name, "allowed: a plain file-name stem of letters, digits, _ . - (at most "
                            "200 characters, not only dots)")
    return name



def validate_probes(probes, L, W, D):
    """output.probes: unique names, a known type with its keys, every point inside the tank
    (walls included); returns them normalised (floats).  Raises CaseError naming the entry."""
    out, seen = [], set()
    for k, p in enumerate(probes):
        key = f"output.probes[{k}]"
        if not isinstance(p, dict):
            fail(key, p, "allowed: a mapping {name, type, ...}")
        kind = p.get("type")
        if kind not in PROBE_KEYS:
            fail(f"{key}.type", kind, "allowed: elevation, pressure")
        check_mapping(key, p, PROBE_KEYS[kind])
        name = p.get("name")
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            fail(f"{key}.name", name, "allowed: a name of letters, digits, _ . -")
        if name in seen:
            fail(f"{key}.name", name, "allowed: a name no other probe has (duplicate)")
        seen.add(name)
        if kind == "elevation":
            for c in ("x", "y"):
                if c not in p:
                    raise CaseError(f"case key '{key}.{c}': missing (required for an elevation probe)")
            xyz = [check_value(f"{key}.x", p["x"], "number", None),
                   check_value(f"{key}.y", p["y"], "number", None), 0.0]
        else:
            xyz = p.get("position")
            if not isinstance(xyz, list) or len(xyz) != 3 or not all(_is_number(v) for v in xyz):
                fail(f"{key}.position", xyz, "allowed: [x, y, z] in metres, tank coordinates")
        xyz = [float(v) for v in xyz]
        for v, lim, c in zip(xyz, (L, W, D), "xyz"):
            if not 0.0 <= v <= lim:
                fail(f"{key}", f"{c} = {v}", f"allowed: inside the tank, 0 <= {c} <= {lim} m")
        q = {"name": name, "type": kind}
        q.update({"x": xyz[0], "y": xyz[1]} if kind == "elevation" else {"position": xyz})
        out.append(q)
    return out

