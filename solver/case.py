"""Case file: loading, validation, defaults and derived quantities (docs/case-file.md).

A case is read with ``yaml.safe_load``; ``--set key.path=value`` overrides are parsed as YAML
scalars.  Every error is a :class:`CaseError` whose message is one line naming the key, the value
and what is allowed.  :func:`resolve` fills in every default and every "auto" decision (with its
reason) and returns a :class:`Case` holding the derived numbers the solver needs.
"""
from __future__ import annotations

import copy
import math
import os
import re
from dataclasses import dataclass, field

import yaml

from .liquids import LIQUIDS

G = 9.81  # gravity [m/s^2], the value used throughout docs/model.md
# Auto-decision thresholds (README "Scene-adaptive model choice").
# no-slip when the Stokes layers damp mode (1,0) by at least this damping ratio gamma_s / sigma1
# (docs/validation.md): water 0.092 %, sunflower oil 0.64 %, castor oil 0.93 %,
# glycerin 3.2 % in the paper's tank.  0.2 % is about half the numerical damping ratio of the
# finest measured setting (0.45 %, N = 12, 2h = 3.3 dx): below it the wall layers' effect is lost
# in the numerical damping at any affordable N; above it the no-slip ghost walls reproduce the
# layers' damping even unresolved (castor oil, N = 5-10: 0.75-1.6x the Stokes-layer theory).
STOKES_DAMPING_MIN = 0.002
LES_MIN_REYNOLDS = 1500.0  # LES when Re = sqrt(gH) H / nu >= this (glycerin 428, castor oil 4943)


KERNEL_SUPPORT_MIN = 1.5  # model.kernel_support [dx]: below, a particle has almost no neighbours


class CaseError(ValueError):
    """Invalid case input (exit code 2)."""


# ----------------------------------------------------------------------------------------------
# Schema: key -> (kind, constraint, default).  kind: "number", "int", "bool", "str", "choice",
# "number_or_auto", "list", "mapping".  constraint: ">0", ">=0", or the tuple of allowed choices.
REQUIRED = object()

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
PROBE_KEYS = {"elevation": ("name", "type", "x", "y"), "pressure": ("name", "type", "position")}

TOP_KEYS = ("tank", "fill_height", "liquid", "forcing", "resolution", "duration_periods",
            "end_time", "initial_wave", "model", "output", "name", "motion")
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


def _fail(key, value, allowed):
    raise CaseError(f"case key '{key}': got {value!r}; {allowed}")


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+$")


def _check_value(key, value, kind, constraint):
    # PyYAML (YAML 1.1) reads 1e-3 (no dot) as a string; accept it as the number it means.
    if isinstance(value, str) and kind not in ("choice",) and _FLOAT_RE.match(value.strip()):
        value = float(value)
    if kind == "choice":
        if value not in constraint:
            _fail(key, value, "allowed: " + ", ".join(map(str, constraint)))
        return value
    if kind in ("bool", "bool_or_auto"):
        if not isinstance(value, bool) and not (kind == "bool_or_auto" and value == "auto"):
            _fail(key, value, "allowed: true or false" + (" or auto" if kind == "bool_or_auto" else ""))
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
            _fail(key, value, "allowed: a list of probes {name, type: elevation, x, y} or "
                  "{name, type: pressure, position: [x, y, z]}")
        return value
    if kind == "direction":  # forcing.direction: x, y or an angle in degrees from x
        if value in ("x", "y"):
            return value
        if not _is_number(value) or not math.isfinite(value):
            _fail(key, value, "allowed: x, y or an angle in degrees from the x axis "
                  "(horizontal plane)")
        return float(value)
    if kind == "list":
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            _fail(key, value, "allowed: a list of numbers")
        if constraint == ">=0" and any(v < 0 for v in value):
            _fail(key, value, "allowed: a list of numbers >= 0")
        return [float(v) for v in value]
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            _fail(key, value, "allowed: an integer")
    elif not _is_number(value):
        what = {"number_or_auto": "a number or 'auto'", "number_or_none": "a number or null",
                "number_or_auto_or_null": "a number, 'auto' or null"}
        _fail(key, value, "allowed: " + what.get(kind, "a number"))
    if constraint == ">0" and not value > 0:
        _fail(key, value, "allowed: a number > 0")
    if constraint == ">=0" and not value >= 0:
        _fail(key, value, "allowed: a number >= 0")
    return value


def _check_mapping(key, value, allowed):
    if not isinstance(value, dict):
        _fail(key, value, "allowed: a mapping with keys " + ", ".join(allowed))
    for k in value:
        if k not in allowed:
            _fail(f"{key}.{k}" if key else k, value[k],
                  "unknown key; allowed keys: " + ", ".join(allowed))


def _apply_schema(prefix, raw, schema):
    _check_mapping(prefix, raw, tuple(schema))
    out = {}
    for k, (kind, constraint, default) in schema.items():
        if k in raw:
            out[k] = _check_value(f"{prefix}.{k}", raw[k], kind, constraint)
        else:
            out[k] = copy.deepcopy(default)
    return out


# ----------------------------------------------------------------------------------------------
def set_by_path(raw: dict, assignment: str) -> None:
    """Apply one ``key.path=value`` override (value parsed as a YAML scalar, never evaluated)."""
    if "=" not in assignment:
        raise CaseError(f"--set {assignment!r}: expected key.path=value")
    path, text = assignment.split("=", 1)
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError:
        value = text
    parts = path.strip().split(".")
    node = raw
    for p in parts[:-1]:
        if p not in node or node[p] is None:
            node[p] = {}
        if not isinstance(node[p], dict):
            raise CaseError(f"--set {path}: '{p}' is not a mapping in the case file")
        node = node[p]
    node[parts[-1]] = value


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML that refuses a key given twice in one mapping (PyYAML keeps the last silently)."""


def _unique_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue  # (the default constructor reports it)
        if key in seen:
            raise CaseError(f"key '{key}' appears twice in one mapping (lines {seen[key] + 1} and "
                            f"{key_node.start_mark.line + 1}); allowed: each key once")
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]+")


def _case_name(name):
    """A case name is a plain file-name stem: it names files and must not steer where they go."""
    if (not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or set(name) == {"."}
            or len(name) > 200):
        _fail("name", name, "allowed: a plain file-name stem of letters, digits, _ . - (at most "
                            "200 characters, not only dots)")
    return name


def read_text_file(path, what):
    """The UTF-8 text of ``path``; CaseError (one line) for a folder, a missing, unreadable,
    binary or non-UTF-8 file."""
    if os.path.isdir(path):
        raise CaseError(f"{what} '{path}': is a folder, expected a file")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise CaseError(f"{what} '{path}': not found") from None
    except OSError as exc:
        raise CaseError(f"{what} '{path}': cannot be read ({exc.strerror})") from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise CaseError(f"{what} '{path}': not UTF-8 text (a UTF-16 file); save it as UTF-8")
    if b"\x00" in data:
        raise CaseError(f"{what} '{path}': binary content (NUL bytes), expected a UTF-8 text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CaseError(f"{what} '{path}': not UTF-8 text (byte {exc.start}); save it as UTF-8")


def load_raw(path: str, overrides=()) -> dict:
    """Read a case file (safe YAML, each key once) and apply ``--set`` overrides."""
    text = read_text_file(path, "case file")
    try:
        raw = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except CaseError as exc:
        raise CaseError(f"case file '{path}': {exc}") from None
    except yaml.YAMLError as exc:
        line = str(exc).replace("\n", " ")
        raise CaseError(f"case file '{path}': not valid YAML ({line})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise CaseError(f"case file '{path}': top level must be a mapping, got {type(raw).__name__}")
    for a in overrides:
        set_by_path(raw, a)
    motion = raw.get("motion")
    if isinstance(motion, dict) and isinstance(motion.get("file"), str) \
            and not os.path.isabs(motion["file"]):
        # a motion table's path is relative to the case file
        motion["file"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)),
                                                       motion["file"]))
    return raw


# ----------------------------------------------------------------------------------------------
def natural_frequency(length, width, depth, m, n, g=G):
    """Linear natural frequency sigma_mn [rad/s] of a box tank (docs/model.md §9.2)."""
    k = math.pi * math.sqrt((m / length) ** 2 + (n / width) ** 2)
    return math.sqrt(g * k * math.tanh(k * depth)), k


def linear_wall_amplitude(length, depth, amplitude, sigma, n_modes=41, g=G):
    """Steady linear wall elevation |eta(0)| for X = A sin(sigma t) (docs/model.md §10.5), in metres."""
    total = 0.0
    for n in range(1, n_modes + 1, 2):
        kn = n * math.pi / length
        sn2 = g * kn * math.tanh(kn * depth)
        if abs(sn2 - sigma ** 2) < 1e-12:
            return math.inf
        total += sn2 / (n * n * (sn2 - sigma ** 2))
    return abs(4 * length * amplitude * sigma ** 2 / (g * math.pi ** 2) * total)


@dataclass
class Case:
    """A fully resolved case: the inputs with defaults, the derived numbers and the decisions."""

    name: str
    length: float
    width: float
    height: float
    depth: float
    liquid_name: str
    rho0: float
    nu: float
    amplitude: float
    period: float
    ramp_periods: float
    transverse_perturbation: float
    perturbation_periods: float
    resolution: int
    end_time: float
    initial_wave: dict | None
    model: dict
    output: dict
    # derived
    nx: int = 0
    ny: int = 0
    nz: int = 0
    dx_h: float = 0.0
    dy_h: float = 0.0
    dz: float = 0.0
    dx: float = 0.0
    h: float = 0.0
    c0: float = 0.0
    u_max: float = 0.0
    boundary: str = ""
    shifting: bool = True
    nu_delta_cap: float = math.inf
    turbulence: str = ""
    sigma1: float = 0.0
    T1: float = 0.0
    # the expected numerical natural frequency of mode (1,0) from the measured period-error law
    # (solver/support_law.py; nan for a support outside the table) and sigma_forcing / it
    sigma1_numerical: float = math.nan
    period_error_expected: float = math.nan
    decisions: dict = field(default_factory=dict)
    realization: int = 0
    # harmonic forcing: phase [rad] and direction [deg from x] of the tank motion
    forcing_phase: float = 0.0
    forcing_direction: float = 0.0
    # a tabulated rigid motion (solver/motion.py) instead of the harmonic forcing:
    # {file, sha256, columns, interpolation, pivot, t_end}, or None
    motion: dict | None = None

    @property
    def moving(self):
        """Whether the tank moves or the liquid starts disturbed (harmonic forcing, a motion
        table, an initial wave): the run-up estimate and the cost model's slosh factor."""
        return self.amplitude > 0 or bool(self.initial_wave) or self.motion is not None

    @property
    def transverse_seed(self):
        """The transverse perturbation of this realization: eps (1 + REALIZATION_STEP k)."""
        return self.transverse_perturbation * (1.0 + REALIZATION_STEP * self.realization)

    @property
    def n_fluid(self):
        return self.nx * self.ny * self.nz

    @property
    def mass(self):
        return self.rho0 * self.length * self.width * self.depth

    @property
    def reynolds(self):
        """Re = sqrt(g H) H / nu, the seed paper's stated definition (docs/model.md §9.4)."""
        return math.sqrt(G * self.depth) * self.depth / self.nu

    @property
    def stokes_layer(self):
        """Stokes-layer thickness sqrt(2 nu / sigma1) [m] of the first sloshing mode."""
        return math.sqrt(2.0 * self.nu / self.sigma1)

    @property
    def sigma_ratio(self):
        """sigma / sigma1: forcing frequency over the linear theory's first natural frequency."""
        return self.T1 / self.period

    @property
    def sigma_ratio_numerical(self):
        """sigma / sigma1_numerical: the forcing frequency over the expected natural frequency of
        the discretised tank (nan where the period-error law has no entry)."""
        return 2 * math.pi / self.period / self.sigma1_numerical

    def to_dict(self):
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["sigma_ratio"] = self.sigma_ratio
        d["sigma_ratio_numerical"] = self.sigma_ratio_numerical
        d["n_fluid"] = self.n_fluid
        d["reynolds"] = self.reynolds
        d["mass"] = self.mass
        return d

    def to_yaml(self):
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def validate_probes(probes, L, W, D):
    """output.probes: unique names, a known type with its keys, every point inside the tank
    (walls included); returns them normalised (floats).  Raises CaseError naming the entry."""
    out, seen = [], set()
    for k, p in enumerate(probes):
        key = f"output.probes[{k}]"
        if not isinstance(p, dict):
            _fail(key, p, "allowed: a mapping {name, type, ...}")
        kind = p.get("type")
        if kind not in PROBE_KEYS:
            _fail(f"{key}.type", kind, "allowed: elevation, pressure")
        _check_mapping(key, p, PROBE_KEYS[kind])
        name = p.get("name")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            _fail(f"{key}.name", name, "allowed: a name of letters, digits, _ . -")
        if name in seen:
            _fail(f"{key}.name", name, "allowed: a name no other probe has (duplicate)")
        seen.add(name)
        if kind == "elevation":
            for c in ("x", "y"):
                if c not in p:
                    raise CaseError(f"case key '{key}.{c}': missing (required for an elevation probe)")
            xyz = [_check_value(f"{key}.x", p["x"], "number", None),
                   _check_value(f"{key}.y", p["y"], "number", None), 0.0]
        else:
            xyz = p.get("position")
            if not isinstance(xyz, list) or len(xyz) != 3 or not all(_is_number(v) for v in xyz):
                _fail(f"{key}.position", xyz, "allowed: [x, y, z] in metres, tank coordinates")
        xyz = [float(v) for v in xyz]
        for v, lim, c in zip(xyz, (L, W, D), "xyz"):
            if not 0.0 <= v <= lim:
                _fail(f"{key}", f"{c} = {v}", f"allowed: inside the tank, 0 <= {c} <= {lim} m")
        q = {"name": name, "type": kind}
        q.update({"x": xyz[0], "y": xyz[1]} if kind == "elevation" else {"position": xyz})
        out.append(q)
    return out


def resolve(raw: dict) -> Case:
    """Validate a raw case mapping and derive everything the solver needs (raises CaseError)."""
    _check_mapping("", raw, TOP_KEYS)
    for k in ("tank", "fill_height", "liquid", "resolution"):
        if k not in raw:
            raise CaseError(f"case key '{k}': missing (required)")
    tank = raw["tank"]
    _check_mapping("tank", tank, TANK_KEYS)
    for k in TANK_KEYS:
        if k not in tank:
            raise CaseError(f"case key 'tank.{k}': missing (required)")
        _check_value(f"tank.{k}", tank[k], "number", ">0")
    L, W, D = float(tank["length"]), float(tank["width"]), float(tank["height"])
    H = _check_value("fill_height", raw["fill_height"], "number", ">0")
    if H >= D:
        _fail("fill_height", H, f"allowed: 0 < fill_height < tank.height = {D}")

    liquid = raw["liquid"]
    if isinstance(liquid, str):
        if liquid not in LIQUIDS:
            _fail("liquid", liquid, "allowed: " + ", ".join(sorted(LIQUIDS))
                  + " or a mapping {density, kinematic_viscosity}")
        liquid_name, rho0, nu = liquid, LIQUIDS[liquid]["density"], LIQUIDS[liquid]["kinematic_viscosity"]
    elif isinstance(liquid, dict):
        _check_mapping("liquid", liquid, LIQUID_INLINE_KEYS)
        for k in ("density", "kinematic_viscosity"):
            if k not in liquid:
                raise CaseError(f"case key 'liquid.{k}': missing (required for an inline liquid)")
            _check_value(f"liquid.{k}", liquid[k], "number", ">0")
        liquid_name = str(liquid.get("name", "custom"))
        rho0, nu = float(liquid["density"]), float(liquid["kinematic_viscosity"])
    else:
        _fail("liquid", liquid, "allowed: a liquid name or a mapping {density, kinematic_viscosity}")

    forcing = _apply_schema("forcing", raw.get("forcing") or {}, FORCING_SCHEMA)
    if forcing["realization"] > 0 and not (forcing["transverse_perturbation"] > 0
                                           and forcing["perturbation_periods"] > 0
                                           and forcing["amplitude"] > 0):
        _fail("forcing.realization", forcing["realization"],
              "allowed: 0 unless the case has a transverse seed (forcing.amplitude, "
              "forcing.transverse_perturbation and forcing.perturbation_periods > 0): "
              "realizations differ only in it")
    sigma1, k1 = natural_frequency(L, W, H, 1, 0)
    T1 = 2 * math.pi / sigma1
    period = T1 if forcing["period"] == "auto" else float(forcing["period"])

    N = _check_value("resolution", raw["resolution"], "int", ">0")
    dz = H / N
    nx, ny = int(round(L / dz)), int(round(W / dz))
    if N < 2 or nx < 2 or ny < 2:
        _fail("resolution", N, f"allowed: a resolution that gives at least 2 particle layers in "
              f"every direction (this gives {nx} x {ny} x {N})")

    has_p, has_t = "duration_periods" in raw, "end_time" in raw
    if has_p == has_t:
        raise CaseError("case key 'duration_periods' / 'end_time': give exactly one of the two")
    if has_p:
        end_time = _check_value("duration_periods", raw["duration_periods"], "number", ">0") * period
    else:
        end_time = float(_check_value("end_time", raw["end_time"], "number", ">0"))

    wave = raw.get("initial_wave")
    if wave is not None:
        _check_mapping("initial_wave", wave, WAVE_KEYS)
        mode = wave.get("mode", [1, 0])
        if (not isinstance(mode, list) or len(mode) != 2
                or not all(isinstance(m, int) and not isinstance(m, bool) and m >= 0 for m in mode)
                or mode == [0, 0]):
            _fail("initial_wave.mode", mode, "allowed: [m, n] with integers m, n >= 0, not both 0")
        a = _check_value("initial_wave.amplitude", wave.get("amplitude", 0.0), "number", ">=0")
        if a >= 0.5 * H:
            _fail("initial_wave.amplitude", a, f"allowed: 0 <= amplitude < fill_height/2 = {H / 2}")
        wave = {"mode": [int(mode[0]), int(mode[1])], "amplitude": float(a)}

    model = _apply_schema("model", raw.get("model") or {}, MODEL_SCHEMA)
    output = _apply_schema("output", raw.get("output") or {}, OUTPUT_SCHEMA)
    output["probes"] = validate_probes(output["probes"], L, W, D)
    motion = None
    if raw.get("motion") is not None:
        from .motion import MotionError, resolve_motion
        if forcing["amplitude"] > 0:
            _fail("forcing.amplitude", forcing["amplitude"], "allowed: 0 (or absent) with a "
                  "motion table: the table replaces the harmonic forcing")
        try:
            motion = resolve_motion(raw["motion"], (L, W, D), end_time)
        except MotionError as exc:
            raise CaseError(str(exc)) from None

    case = Case(
        name=_case_name(raw.get("name", liquid_name)), length=L, width=W, height=D, depth=float(H),
        liquid_name=liquid_name, rho0=float(rho0), nu=float(nu),
        amplitude=float(forcing["amplitude"]), period=float(period),
        ramp_periods=float(forcing["ramp_periods"]),
        transverse_perturbation=float(forcing["transverse_perturbation"]),
        perturbation_periods=float(forcing["perturbation_periods"]),
        realization=int(forcing["realization"]),
        forcing_phase=float(forcing["phase"]),
        forcing_direction={"x": 0.0, "y": 90.0}.get(forcing["direction"], forcing["direction"]),
        motion=motion, resolution=int(N), end_time=float(end_time), initial_wave=wave, model=model, output=output,
    )
    _derive(case, sigma1, T1)
    return case


def _derive(case: Case, sigma1: float, T1: float) -> None:
    """Lattice, smoothing length, sound speed, U_max and the 'auto' model decisions."""
    m = case.model
    L, W, H = case.length, case.width, case.depth
    case.sigma1, case.T1 = sigma1, T1
    case.nz = case.resolution
    case.dz = H / case.nz
    case.nx, case.ny = int(round(L / case.dz)), int(round(W / case.dz))
    case.dx_h, case.dy_h = L / case.nx, W / case.ny
    case.dx = (case.dx_h * case.dy_h * case.dz) ** (1.0 / 3.0)  # docs/model.md §6.3
    if m["neighbour_inner_skin"] > m["neighbour_skin"]:
        _fail("model.neighbour_inner_skin", m["neighbour_inner_skin"],
              f"allowed: 0 <= neighbour_inner_skin <= neighbour_skin ({m['neighbour_skin']})")
    dec = {}
    # Kernel support: auto = the cheapest support whose measured period error of mode
    # (1,0) meets the target at this N (solver/support_law.py); the resolved number replaces
    # "auto" in the model mapping, so that everything downstream sees 2h/dx.
    from .discretisation import auto_diffusion_cap, neighbour_reach
    from .support_law import FIT_RANGE, auto_kernel_support, expected_period_error
    if m["kernel_support"] == "auto":
        m["kernel_support"], why = auto_kernel_support(case.resolution)
        dec["kernel_support"] = why
    else:
        m["kernel_support"] = float(m["kernel_support"])
        if m["kernel_support"] < KERNEL_SUPPORT_MIN:
            _fail("model.kernel_support", m["kernel_support"],
                  f"allowed: 'auto' or a support 2h >= {KERNEL_SUPPORT_MIN} dx (a smaller kernel "
                  "reaches almost no neighbour: the SPH sums are meaningless)")
        e = expected_period_error(case.resolution, m["kernel_support"])
        dec["kernel_support"] = (f"2h = {m['kernel_support']:g} dx set by the user"
                                 + (f" (expected period error of mode (1,0) at N = {case.resolution}: "
                                    f"{100 * e:+.2f} %"
                                    + ("" if FIT_RANGE[0] <= case.resolution <= FIT_RANGE[1]
                                       else ", the law extrapolated")
                                    + ")" if e == e else
                                    " (no measured period-error law for this support)"))
    case.h = 0.5 * m["kernel_support"] * case.dx
    case.period_error_expected = expected_period_error(case.resolution, m["kernel_support"])
    case.sigma1_numerical = sigma1 / (1.0 + case.period_error_expected)

    # Expected maximum flow speed (docs/model.md §3.1): linear theory, capped at sqrt(2 g H).
    sigma = 2 * math.pi / case.period
    k1 = math.pi / L
    u_lin = 0.0
    if case.amplitude > 0:
        eta_w = linear_wall_amplitude(L, H, case.amplitude, sigma)
        u_lin = max(u_lin, 2 * sigma * max(eta_w / math.tanh(k1 * H), case.amplitude))
    if case.initial_wave:
        mm, nn = case.initial_wave["mode"]
        s_w, k_w = natural_frequency(L, W, H, mm, nn)
        u_lin = max(u_lin, 2 * case.initial_wave["amplitude"] * s_w / math.tanh(k_w * H))
    if case.motion is not None:  # a tabulated motion: no single-harmonic linear estimate
        u_lin = math.inf
    u_cap = math.sqrt(2 * G * H)
    if m["sound_speed"] == "auto":
        case.c0 = 10.0 * max(u_cap, min(u_lin, u_cap))
        dec["sound_speed"] = (f"c0 = 10 sqrt(2 g H) = {case.c0:.3f} m/s: hydrostatics dominate, "
                              "run-up up to 2H allowed (docs/model.md §6.2)")
    else:
        case.c0 = float(m["sound_speed"])
        dec["sound_speed"] = f"c0 = {case.c0} m/s set by the user"
    u_floor = 0.01 * math.sqrt(G * H)
    if m["shifting_u_max"] == "auto":
        if u_lin < u_floor:
            case.u_max = u_floor
            dec["shifting_u_max"] = (f"U_max = 0.01 sqrt(g H) = {u_floor:.4g} m/s: no flow expected "
                                     "(tank at rest); shifting only keeps the particles ordered")
        elif u_lin < case.c0 / 10:
            case.u_max = u_lin
            dec["shifting_u_max"] = (f"U_max = {u_lin:.4g} m/s from linear theory "
                                     "(twice the linear surface speed, docs/model.md §3.1)")
        elif case.motion is not None:
            case.u_max = case.c0 / 10
            dec["shifting_u_max"] = (f"U_max = c0/10 = {case.u_max:.4g} m/s (a tabulated motion: "
                                     "the linear theory of one harmonic does not bound its "
                                     "response, docs/model.md §3.1)")
        else:
            case.u_max = case.c0 / 10
            dec["shifting_u_max"] = (f"U_max = c0/10 = {case.u_max:.4g} m/s (resonant or strongly "
                                     "nonlinear scene, docs/model.md §3.1)")
    else:
        case.u_max = float(m["shifting_u_max"])
        dec["shifting_u_max"] = f"U_max = {case.u_max} m/s set by the user"

    # Wall condition: no-slip where the Stokes layers on the walls and
    # the bottom carry a physically significant part of the damping of mode (1,0): damping ratio
    # zeta_s = gamma_s / sigma1 >= STOKES_DAMPING_MIN (linear theory, docs/model.md §10.3).  The rule
    # does not depend on the resolution: the free-decay table shows the no-slip ghost walls giving
    # the layers' damping even when the layer is far thinner than dx, and the settings comparison
    # (N = 6) that no-slip raises the oils' P_diss by 35 % while its numerical share falls.  It
    # reproduces the seed paper's choices (free-slip for water, no-slip for the oils).
    re_num = math.sqrt(G * H) * H / case.nu
    delta_bl = H / math.sqrt(re_num)
    ratio = delta_bl / case.dx
    kx = math.pi / L
    gamma_s = math.sqrt(case.nu * sigma1 / 2) * (1 / L + 1 / W + kx * (1 - 2 * H / L)
                                                  / math.sinh(2 * kx * H))
    zeta_s = gamma_s / sigma1
    if m["boundary"] == "auto":
        case.boundary = "no-slip" if zeta_s >= STOKES_DAMPING_MIN else "free-slip"
        dec["boundary"] = (
            f"{case.boundary}: the Stokes layers damp mode (1,0) by zeta_s = gamma_s/sigma1 = "
            f"{100 * zeta_s:.3g} % {'>=' if zeta_s >= STOKES_DAMPING_MIN else '<'} "
            f"{100 * STOKES_DAMPING_MIN:g} % "
            + ("(a physical part of the damping: the no-slip walls carry it, even with the layer "
               f"H/sqrt(Re) = {delta_bl * 1e3:.3g} mm = {ratio:.3g} dx unresolved)"
               if zeta_s >= STOKES_DAMPING_MIN else
               "(negligible next to the numerical damping; a no-slip wall would only add eddy "
               "viscosity at the wall; set model.boundary: no-slip to impose it)")
            + "; the rule reproduces the seed paper's choices")
    else:
        case.boundary = m["boundary"]
        dec["boundary"] = (f"{case.boundary} set by the user (Stokes-layer damping ratio "
                           f"{100 * zeta_s:.3g} %, boundary layer H/sqrt(Re) = "
                           f"{delta_bl * 1e3:.3g} mm = {ratio:.3g} dx)")
    # Turbulence: the Smagorinsky term only where the Reynolds number calls for it.
    if m["turbulence"] == "auto":
        case.turbulence = ("les" if re_num >= LES_MIN_REYNOLDS and m["smagorinsky_constant"] > 0
                           else "none")
        dec["turbulence"] = (
            f"{case.turbulence}: Re = sqrt(g H) H / nu = {re_num:.4g} "
            + (f">= {LES_MIN_REYNOLDS:g}: breaking, fragmenting free surface, sub-grid eddies "
               "modelled (the seed paper's delta-LES-SPH closure)" if case.turbulence == "les" else
               f"< {LES_MIN_REYNOLDS:g}: laminar, smooth periodic flow (the paper's glycerin case); "
               "no eddy viscosity" if m["smagorinsky_constant"] > 0 else "smagorinsky_constant = 0"))
    else:
        case.turbulence = m["turbulence"]
        dec["turbulence"] = f"{case.turbulence} set by the user (Re = {re_num:.4g})"
    # Roof: ghosts are made only for particles within 2h + skin of a wall, so the roof
    # costs nothing until the liquid gets there; the run-up estimate says whether it will.
    runup = H + case.u_max ** 2 / (2 * G) if case.moving else H
    reach = neighbour_reach(2 * case.h, m["neighbour_skin"])
    dec["roof"] = (f"roof ghosts only for particles within 2h + skin = "
                   f"{reach * 1e3:.3g} mm of the roof (none until the "
                   f"liquid gets there); run-up estimate H + U_max^2/(2g) = {runup:.3g} m vs roof "
                   f"{case.height} m -> "
                   + ("the liquid may reach the roof: roof ghosts will engage" if runup >= case.height
                      - reach else "not expected to reach it")
                   + "; a particle above the roof is reflected and counted (n_reflections)")
    # Cap of the dynamic diffusion coefficient (an open choice, docs/model.md §2.3): in splashes
    # ||D|| spikes and the diffusion limit 0.031 (2h)^2 / max nu_delta would shrink the global step
    # by 10-20x (measured).  auto: the cap that makes the diffusion limit equal the acoustic one,
    # i.e. delta_i = nu_delta_i / (h c0) <= 0.031 * 2 * kernel_support / (cfl * ...) ~ 0.10.
    if m["delta_max"] == "auto":
        case.nu_delta_cap = auto_diffusion_cap(2 * case.h, case.c0, m["cfl"], m["dt_viscous_factor"])
        dec["delta_max"] = (f"nu_delta <= {case.nu_delta_cap:.4g} m^2/s (delta <= "
                            f"{case.nu_delta_cap / (case.h * case.c0):.3f}): the diffusion time-step "
                            "limit never falls below the acoustic one")
    elif m["delta_max"] == "none":
        case.nu_delta_cap = math.inf
        dec["delta_max"] = "no cap on nu_delta (the diffusion limit may govern the time step)"
    else:
        case.nu_delta_cap = float(m["delta_max"]) * case.h * case.c0
        dec["delta_max"] = f"nu_delta <= delta_max h c0 = {case.nu_delta_cap:.4g} m^2/s (user)"
    if m["shifting"] == "auto":
        moving = (case.amplitude > 0 or case.motion is not None
                  or bool(case.initial_wave and case.initial_wave["amplitude"] > 0))
        case.shifting = moving
        dec["shifting"] = ("on: forced or initially disturbed liquid, the flow disorders the particles"
                           if moving else
                           "off: tank at rest, no flow to disorder the particles (with shifting the "
                           "lattice slowly compacts and releases ~1e-4 m g H/2 as kinetic energy)")
    else:
        case.shifting = bool(m["shifting"])
        dec["shifting"] = f"{'on' if case.shifting else 'off'} set by the user"
    case.decisions = dec
