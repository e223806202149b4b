"""Tabulated tank motion (translations): the spline, a table that reproduces the
harmonic forcing, the impulses of a linear table, and the bad inputs."""
import os

import numpy as np
import pytest
from conftest import make_raw as _make_raw

from solver.case import CaseError, load_raw, resolve
from solver.physics.motion import Forcing, TabulatedMotion, read_table, spline_moments
from solver.runtime.simulation import run_case

SQUARE = {"length": 0.4, "width": 0.4, "height": 0.3}
MODEL = {"settling_time": 0, "settling_jitter": 0, "precision": "float64"}


def make_raw(**over):
    """conftest.make_raw, with end_time replacing its duration_periods where given."""
    raw = _make_raw(**over)
    if "end_time" in over:
        raw.pop("duration_periods", None)
    return raw


def _write(path, header, rows):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for r in rows:
            fh.write(",".join(f"{v:.17g}" for v in r) + "\n")
    return str(path)


def test_the_spline_is_exact_for_a_cubic_and_is_c2():
    # not-a-knot: a cubic polynomial is reproduced exactly, position, velocity and acceleration,
    # on unequal intervals, ends included
    t = np.array([0.0, 0.3, 0.5, 1.1, 1.2, 2.0])
    cubic = lambda x: 0.2 * x ** 3 - 0.5 * x ** 2 + 0.1 * x  # noqa: E731
    m = spline_moments(t, cubic(t))
    assert np.allclose(m, 1.2 * t - 1.0, atol=1e-12)  # y'' = 1.2 t - 1
    motion = TabulatedMotion({"t": t, "x": cubic(t)}, "cubic")
    for tc in (0.0, 0.17, 0.8, 1.15, 2.0):
        assert motion.position(tc)[0] == pytest.approx(cubic(tc), abs=1e-13)
        assert motion.velocity(tc)[0] == pytest.approx(0.6 * tc ** 2 - tc + 0.1, abs=1e-12)
        assert motion.acceleration(tc)[0] == pytest.approx(1.2 * tc - 1.0, abs=1e-12)
    # any data: the acceleration and the velocity are continuous at the rows, and they are the
    # derivatives of the position
    t = np.linspace(0.0, 2.0, 9)
    motion = TabulatedMotion({"t": t, "x": np.sin(3 * t), "y": 0.5 * t}, "cubic")
    for tk in t[1:-1]:
        a_l, a_r = motion.acceleration(tk - 1e-12), motion.acceleration(tk + 1e-12)
        v_l, v_r = motion.velocity(tk - 1e-12), motion.velocity(tk + 1e-12)
        assert np.allclose(a_l, a_r, atol=1e-9) and np.allclose(v_l, v_r, atol=1e-9)
    assert np.allclose([motion.position(tk)[0] for tk in t], np.sin(3 * t), atol=1e-15)
    for tc in (0.3, 1.1, 1.77):
        h = 1e-5
        fd1 = (motion.position(tc + h) - motion.position(tc - h)) / (2 * h)
        fd2 = (motion.position(tc + h) - 2 * motion.position(tc) + motion.position(tc - h)) / h ** 2
        assert np.allclose(motion.velocity(tc), fd1, atol=1e-8)
        assert np.allclose(motion.acceleration(tc), fd2, atol=1e-4)
    assert motion.position(1.0)[1] == pytest.approx(0.5)
    assert motion.acceleration(1.0)[1] == pytest.approx(0.0, abs=1e-12)
    # two rows: a straight line; three: one parabola
    assert np.all(spline_moments([0.0, 1.0], [0.0, 2.0]) == 0.0)
    assert np.allclose(spline_moments([0.0, 1.0, 3.0], [0.0, 1.0, 9.0]), 2.0)


def _harmonic_table(path, forcing, t_end, rows_per_period, period):
    t = np.arange(0.0, t_end + 1e-12, period / rows_per_period)
    x = np.array([forcing.position(tk)[0] for tk in t])
    return _write(path, ["t", "x"], np.column_stack([t, x]))


def test_a_table_of_the_harmonic_forcing_gives_the_same_run_to_interpolation_error(tmp_path):
    forcing = {"amplitude": 0.002, "ramp_periods": 0.5, "transverse_perturbation": 0.0}
    base = make_raw(tank=SQUARE, resolution=4, duration_periods=1.5, forcing=forcing,
                    model=MODEL, output={"sample_every_periods": 0.05})
    case = resolve(base)
    f = Forcing(case.amplitude, case.period, case.ramp_periods)
    ref = run_case(case)["series"]
    # 80 rows per period: the spline's acceleration error ~ (sigma h)^2 / 12 = 5e-4 of A sigma^2
    # (the erf ramp starts with a jump of the acceleration at t = 0, which the spline smooths
    # over the first rows)
    table = _harmonic_table(tmp_path / "harmonic.csv", f, case.end_time, 80, case.period)
    # the auto rules that read the forcing amplitude (shifting, its U_max) set as they were
    model = dict(MODEL, shifting=case.shifting, shifting_u_max=case.u_max)
    raw = dict(base, forcing={"period": case.period, "transverse_perturbation": 0.0},
               motion={"file": table}, model=model)
    got = run_case(resolve(raw))["series"]
    assert np.allclose(got["t"], ref["t"])
    scale = np.abs(ref["x_tank"]).max()
    assert np.abs(got["x_tank"] - ref["x_tank"]).max() < 2e-6 * scale
    # the spline's acceleration is second order in the row spacing: 1.2e-3 of the largest one
    # after 0.1 T, 1.6e-2 at t = 0 (the ramp's jump) at 80 rows per period (4.7e-3 and 6e-2 at
    # 40: measured on this forcing)
    scale = np.abs(ref["a_tank"]).max()
    late = ref["t"] > 0.1 * case.period
    assert np.abs(got["a_tank"] - ref["a_tank"])[late].max() < 2e-3 * scale
    assert np.abs(got["a_tank"] - ref["a_tank"]).max() < 2e-2 * scale
    for k in ("F_x", "E_K", "W_NF", "eta_x0"):
        scale = np.abs(ref[k] - ref[k][0]).max()
        err = np.abs(got[k] - ref[k]).max() / scale
        assert err < 5e-3, (k, err)
    # a coarser table is further off: the error is the interpolation's
    coarse = _harmonic_table(tmp_path / "coarse.csv", f, case.end_time, 10, case.period)
    got10 = run_case(resolve(dict(raw, motion={"file": coarse})))["series"]
    e80 = np.abs(got["F_x"] - ref["F_x"]).max()
    e10 = np.abs(got10["F_x"] - ref["F_x"]).max()
    assert e10 > 4 * e80


def test_a_linear_table_kicks_the_liquid_and_the_energy_still_closes(tmp_path):
    # the tank at rest, then at 0.05 m/s from t = 0.2 s on: the liquid's velocity relative to
    # the tank jumps by -0.05 m/s there, its kinetic energy by M V^2 / 2
    v = 0.05
    table = _write(tmp_path / "step.csv", ["t", "x"],
                   [[0.0, 0.0], [0.2, 0.0], [0.6, v * 0.4]])
    raw = make_raw(tank=SQUARE, resolution=4, end_time=0.5, model=MODEL,
                   forcing={"transverse_perturbation": 0.0, "period": 0.5},
                   motion={"file": table, "interpolation": "linear"},
                   output={"sample_every_periods": 0.04})  # every 0.02 s
    case = resolve(raw)
    out = run_case(case)
    s, state = out["series"], out["state"]
    mass = state.mass.sum()
    i = int(np.searchsorted(s["t"], 0.2 - 1e-9))
    assert s["t"][i] == pytest.approx(0.2, abs=1e-9)  # a sample lands on the row (after the kick)
    assert s["E_K"][i] - s["E_K"][i - 1] == pytest.approx(0.5 * mass * v * v, rel=0.05)
    assert s["W_NF"][i] - s["W_NF"][i - 1] == pytest.approx(0.5 * mass * v * v, rel=0.05)
    assert s["x_tank"][-1] == pytest.approx(v * 0.3)
    # the two routes to the dissipated energy agree across the kick: the impulse's work is the
    # change of kinetic energy it causes (after it, the water hammer of a sudden 0.05 m/s at
    # N = 4 with dt = 3.9 ms integrates with a closure gap that grows to 4 % of M V^2 / 2 by
    # t = 0.5 s: the stage-power quadrature of an acoustic shock, not the kick)
    gap = s["E_diss"] - s["E_diss_balance"]
    assert abs(gap[i] - gap[i - 1]) < 1e-3 * 0.5 * mass * v * v


def test_the_motion_path_is_relative_to_the_case_file_and_the_hash_covers_its_content(tmp_path):
    from solver.runtime.checkpoint import case_hash
    sub = tmp_path / "tables"
    sub.mkdir()
    _write(sub / "m.csv", ["t", "x", "y"], [[0, 0, 0], [1, 0.001, 0.0], [2, 0, 0.001]])
    case_file = tmp_path / "case.yaml"
    import yaml
    case_file.write_text(yaml.safe_dump(make_raw(end_time=1.5, motion={"file": "tables/m.csv"})))
    a = resolve(load_raw(str(case_file)))
    assert os.path.samefile(a.motion["file"], sub / "m.csv")
    assert a.motion["columns"] == ["x", "y"] and a.motion["interpolation"] == "cubic"
    assert a.motion["pivot"] == [0.2, 0.15, 0.0]  # the bottom centre
    _write(sub / "m.csv", ["t", "x", "y"], [[0, 0, 0], [1, 0.002, 0.0], [2, 0, 0.001]])
    b = resolve(load_raw(str(case_file)))
    assert case_hash(a) != case_hash(b)
    assert "motion" not in yaml.safe_load(resolve(make_raw()).to_yaml()) or \
        resolve(make_raw()).motion is None


@pytest.mark.parametrize("header,rows,match", [
    (["t", "x"], [[0, 0], [0.5, 0.001], [0.4, 0.0]], "t must increase"),
    (["t", "x"], [[0.1, 0], [1.0, 0.001]], "start at t = 0"),
    (["x", "y"], [[0, 0], [1.0, 0.001]], "column 't' missing"),
    (["t", "surge"], [[0, 0], [1.0, 0.001]], "unknown column 'surge'"),
    (["t"], [[0], [1.0]], "no motion column"),
    (["t", "x"], [[0, 0]], "at least two rows"),
    (["t", "x"], [[0, 0], [1.0, "a"]], "not a number"),
    (["t", "x", "roll"], [[0, 0, 1.0], [1.0, 0.001, 2.0]], "starts at 1 deg"),
    (["t", "x"], [[0, 0], [0.5, 0.001]], "table ends at t = 0.5 s"),
])
def test_bad_motion_tables_are_clear_errors(tmp_path, header, rows, match):
    path = tmp_path / "bad.csv"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows)
                 + "\n")
    with pytest.raises(CaseError, match="motion.file") as exc:
        resolve(make_raw(end_time=0.9, motion={"file": str(path)}))
    assert match in str(exc.value)


@pytest.mark.parametrize("motion,key", [
    ({"file": "missing.csv"}, "motion.file"),
    ({"pivot": [0, 0, 0]}, "motion.file"),
    ({"file": "@", "pivot": [0.2, 0.9, 0.0]}, "motion.pivot"),
    ({"file": "@", "pivot": [0.2, 0.1]}, "motion.pivot"),
    ({"file": "@", "interpolation": "akima"}, "motion.interpolation"),
    ({"file": "@", "speed": 2}, "motion.speed"),
])
def test_bad_motion_sections_are_clear_errors(tmp_path, motion, key):
    good = _write(tmp_path / "ok.csv", ["t", "x"], [[0, 0], [1.0, 0.001]])
    motion = {k: (good if v == "@" else v) for k, v in motion.items()}
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        resolve(make_raw(end_time=0.9, motion=motion))


def test_a_motion_table_replaces_the_harmonic_forcing(tmp_path):
    good = _write(tmp_path / "ok.csv", ["t", "x"], [[0, 0], [1.0, 0.001]])
    with pytest.raises(CaseError, match="forcing.amplitude"):
        resolve(make_raw(end_time=0.9, forcing={"amplitude": 0.01}, motion={"file": good}))


def test_read_table_skips_comments_and_blank_lines(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("# a measured record\nt, x ,z\n\n0,0,0\n0.5,0.001,0\n1.0,0.002,0.0005\n")
    tab = read_table(str(path))
    assert sorted(tab) == ["t", "x", "z"] and len(tab["t"]) == 3


def test_the_cli_reports_a_motion_table_and_refuses_a_bad_one_writing_nothing(tmp_path):
    import subprocess
    import sys

    import yaml
    _write(tmp_path / "m.csv", ["t", "x", "y"], [[0, 0, 0], [0.5, 0.001, 0.0], [1.0, 0, 0.001]])
    case = tmp_path / "case.yaml"
    case.write_text(yaml.safe_dump(make_raw(end_time=0.8, motion={"file": "m.csv"})))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, "-m", "solver", "info", str(case)], capture_output=True,
                       text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "motion" in r.stdout and "m.csv: x, y, cubic" in r.stdout
    # a run keeps the table it followed
    ok = tmp_path / "ok.h5"
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(case), "-o", str(ok),
                        "--quiet", "--set", "end_time=0.05", "--set", "model.settling_time=0"],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    import h5py
    with h5py.File(ok, "r") as f:
        assert list(f["motion/x"]) == [0.0, 0.001, 0.0]
        assert f["motion"].attrs["interpolation"] == "cubic"
        assert f["timeseries/y_tank"][-1] != 0.0
    ok.unlink()
    (tmp_path / "m.csv").write_text("t,x\n0,0\n0.5,0.001\n0.4,0\n")
    out = tmp_path / "out.h5"
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(case), "-o", str(out)],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 2
    assert "motion.file" in r.stderr and "t must increase" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not any(p.name.startswith("out.h5") for p in tmp_path.iterdir())


@pytest.mark.parametrize("name", ["sway_surge", "earthquake", "roll"])
def test_the_motion_examples_resolve_and_their_tables_are_what_make_tables_writes(name, tmp_path):
    import importlib.util
    import shutil
    here = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples",
                        "motion")
    case = resolve(load_raw(os.path.join(here, f"{name}.yaml")))
    assert case.motion is not None and case.output["probes"]
    assert case.motion["t_end"] >= case.end_time
    # the committed table is the generator's output (deterministic, seeded)
    shutil.copy(os.path.join(here, "make_tables.py"), tmp_path / "make_tables.py")
    spec = importlib.util.spec_from_file_location("make_tables", tmp_path / "make_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    getattr(mod, name)()
    assert (tmp_path / f"{name}.csv").read_text() == open(os.path.join(here, f"{name}.csv")).read()
    if name == "earthquake":  # the ground ends at rest, the peak acceleration is 1 m/s^2
        m = TabulatedMotion(read_table(os.path.join(here, "earthquake.csv")))
        assert abs(m.velocity(case.end_time)[0]) < 1e-3
        acc = np.array([m.acceleration(tk)[0] for tk in np.arange(0, 12, 0.005)])
        assert np.abs(acc).max() == pytest.approx(1.0, rel=0.05)


def test_the_moments_about_the_pivot_of_a_liquid_at_rest_and_of_a_forced_one(tmp_path):
    from conftest import SMALL_TANK
    length, width = SMALL_TANK["length"], SMALL_TANK["width"]
    still = _write(tmp_path / "still.csv", ["t", "x"], [[0, 0], [10.0, 0]])
    # at rest, about the bottom of the wall x = 0: the weight m g at the centre of mass, at
    # L/2 from it: M = (L/2, 0, H/2) x (0, 0, -m g) = (0, m g L/2, 0)
    raw = _make_raw(duration_periods=3, model={"shifting": False},
                    motion={"file": still, "pivot": [0.0, width / 2, 0.0]},
                    output={"sample_every_periods": 0.25})
    out = run_case(resolve(raw))
    s, mass = out["series"], out["state"].mass.sum()
    ref = mass * 9.81 * length / 2
    assert np.abs(s["M_y"][-4:] / ref - 1).max() < 5e-3
    assert np.abs(s["M_x"]).max() < 1e-3 * ref and np.abs(s["M_z"]).max() < 1e-3 * ref
    assert np.allclose(s["M_global_y"], s["M_y"], rtol=1e-6)
    # forced castor oil about the bottom centre: the wall moment and the global balance agree
    # (to the moment of the non-central viscous pair forces: 7e-4 of the pitching moment here)
    raw = _make_raw(duration_periods=3, liquid="castor_oil",
                    forcing={"amplitude": 0.004, "ramp_periods": 0.5},
                    output={"sample_every_periods": 0.1})
    s = run_case(resolve(raw))["series"]
    scale = np.abs(s["M_y"]).max()
    assert scale > 0.1 * np.abs(s["F_x"]).max() * 0.15  # a pitching moment of the sloshing
    assert np.abs(s["M_y"] - s["M_global_y"]).max() < 2e-3 * scale
    assert np.abs(s["M_x"]).max() < 0.02 * scale and np.abs(s["M_z"]).max() < 0.02 * scale
