"""A rotating tank: the frame's kinematics, a constant tilt (hydrostatics in
tilted axes), the energy closure of a pitching and a rolling tank, and the limits."""
import math

import numpy as np
import pytest
from conftest import SMALL_TANK, make_raw

from solver.case import CaseError, resolve
from solver.physics.linear import natural_frequency
from solver.physics.motion import TabulatedMotion, rotation_matrix
from solver.runtime.simulation import run_case
from solver.sph.surface import case_height_field

L, W = SMALL_TANK["length"], SMALL_TANK["width"]
H = 0.15
T1 = 2 * math.pi / natural_frequency(L, W, H, 1, 0)


def _smooth(x):
    """0 -> 1 with zero first and second derivatives at both ends (x clipped to [0, 1])."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x * x)


def _table(path, t, **cols):
    names = ["t"] + list(cols)
    np.savetxt(path, np.column_stack([t] + [cols[c] for c in cols]), delimiter=",",
               header=",".join(names), comments="")
    return str(path)


def test_angular_velocity_and_acceleration_are_those_of_the_rotation_matrix():
    t = np.linspace(0, 2, 41)
    m = TabulatedMotion({"t": t, "x": 0.01 * np.sin(2 * t), "roll": 5 * np.sin(3 * t),
                         "pitch": 3 * np.sin(2 * t) ** 2, "yaw": 10 * t ** 2}, "cubic")
    assert m.rotating
    for tc in (0.37, 1.21):
        h = 1e-6
        R = rotation_matrix(*m.angles_at(tc))
        dR = (rotation_matrix(*m.angles_at(tc + h)) - rotation_matrix(*m.angles_at(tc - h))) / (2 * h)
        skew = R.T @ dR  # [omega x] in the tank's axes
        assert np.allclose(skew, -skew.T, atol=1e-8)
        fr = m.frame(tc)
        assert np.allclose([skew[2, 1], skew[0, 2], skew[1, 0]], fr["omega"], atol=1e-9)
        d_om = (m.frame(tc + 1e-5)["omega"] - m.frame(tc - 1e-5)["omega"]) / 2e-5
        assert np.allclose(d_om, fr["alpha"], atol=1e-7)
        assert np.allclose(fr["g_b"], R.T @ [0, 0, -9.81])
        assert np.allclose(fr["a_b"], R.T @ m.acceleration(tc))


def test_a_constant_tilt_gives_the_hydrostatics_of_the_tilted_axes(tmp_path):
    # pitch 0 -> 5 deg over 2 T1 (smooth), held 4 T1; glycerin damps what the tilt excites
    theta = 5.0
    t = np.arange(0.0, 6.5 * T1, T1 / 40)
    table = _table(tmp_path / "tilt.csv", t, pitch=theta * _smooth(t / (2 * T1)))
    raw = make_raw(liquid="glycerin", duration_periods=6,
                   forcing={"period": T1}, motion={"file": table},
                   output={"sample_every_periods": 0.05, "probes": [
                       {"name": "p_low", "type": "pressure", "position": [L / 2, W / 2, 0.03]}]})
    case = resolve(raw)
    out = run_case(case)
    s, state = out["series"], out["state"]
    mass = state.mass.sum()
    th = math.radians(theta)
    last = s["t"] >= s["t"][-1] - T1  # one period of the residual oscillation averaged out
    # the force on the tank is the weight in the tank's axes: m g_b = m g (sin th, 0, -cos th)
    # (measured: +0.02 % and +0.002 %)
    assert s["F_x"][last].mean() == pytest.approx(mass * 9.81 * math.sin(th), rel=0.005)
    assert s["F_z"][last].mean() == pytest.approx(-mass * 9.81 * math.cos(th), rel=1e-3)
    assert abs(s["F_y"][last].mean()) < 1e-3 * mass * 9.81
    # the free surface is horizontal in the lab: z_s(x) = H + (x - L/2) tan th in the tank
    xs, ys, hf = case_height_field(state.pos, case)
    X = np.repeat(xs, len(ys))
    slope, z0 = np.polyfit(X, hf.ravel(), 1)
    assert slope == pytest.approx(math.tan(th), rel=0.05)  # measured -1.6 %
    assert z0 + slope * L / 2 == pytest.approx(H, abs=0.3 * case.dz)
    # hydrostatic pressure: rho0 g times the depth along the gravity, (H - z) cos th at mid-tank
    p = s["probes/p_low"][last].mean()
    # (measured -1.2 %; the same probe in the upright tank at rest: -0.05 %)
    assert p == pytest.approx(case.rho0 * 9.81 * (H - 0.03) * math.cos(th), rel=0.02)


@pytest.mark.parametrize("column", ["pitch", "roll"])
def test_the_energy_of_a_rotating_tank_closes(tmp_path, column):
    # 2 deg at T1 about the bottom centre after a 1.5-period smooth start, castor oil, 3 T
    t = np.arange(0.0, 4 * T1, T1 / 80)
    angle = 2.0 * _smooth(t / (1.5 * T1)) * np.sin(2 * np.pi * t / T1)
    table = _table(tmp_path / f"{column}.csv", t, **{column: angle})
    raw = make_raw(liquid="castor_oil", duration_periods=3, forcing={"period": T1},
                   motion={"file": table}, output={"sample_every_periods": 0.05})
    s = run_case(resolve(raw))["series"]
    assert s["W_NF"][-1] > 0.1  # the tank does work on the liquid
    closure = abs(s["E_diss"][-1] - s["E_diss_balance"][-1]) / s["E_diss"][-1]
    assert closure < 1e-3, closure  # the translational cases: 8e-4 over 10 periods
    # the wall force and the global balance (which takes the frame's terms out) agree to the
    # float32 round-off of the pair loops, relative to the largest component (the weight)
    scale = np.abs(s["F_z"]).max()
    for k in ("x", "y", "z"):
        assert np.abs(s["F_" + k] - s["F_global_" + k]).max() < 1e-7 * scale, k
    assert np.abs(s[column]).max() == pytest.approx(2.0, rel=1e-6)


def test_rotation_limits_are_clear_errors(tmp_path):
    t = np.array([0.0, 0.5, 1.0])
    bad = _table(tmp_path / "start.csv", t, roll=np.array([1.0, 0.0, 0.0]))
    with pytest.raises(CaseError, match="starts at 1 deg"):
        resolve(make_raw(duration_periods=0.5, forcing={"period": 1.0}, motion={"file": bad}))
    ok = _table(tmp_path / "ok.csv", t, roll=np.array([0.0, 1.0, 0.0]))
    with pytest.raises(CaseError, match="motion.interpolation"):
        resolve(make_raw(duration_periods=0.5, forcing={"period": 1.0},
                         motion={"file": ok, "interpolation": "linear"}))


@pytest.mark.slow
def test_a_tank_spun_up_about_z_reaches_the_paraboloid_of_rigid_rotation(tmp_path):
    # yaw rate 0 -> 4 rad/s over 1.5 s (smooth), held to 6 s; glycerin: spin-up time
    # H / sqrt(nu Omega) ~ 2 s. Rigid rotation about the axis through the pivot (the bottom
    # centre): the surface z = z0 + Omega^2 r^2 / (2 g), the liquid at rest relative to the tank.
    import h5py
    omega, t_up, t_end = 4.0, 1.5, 6.0
    t = np.arange(0.0, t_end + 0.02, 0.01)
    # yaw = the integral of omega * smooth(t / t_up), exact, in degrees
    x = np.clip(t / t_up, 0, 1)
    ramp_int = np.where(t < t_up, t_up * (2.5 * x ** 4 - 3 * x ** 5 + x ** 6), t - 0.5 * t_up)
    table = _table(tmp_path / "spin.csv", t, yaw=np.degrees(omega * ramp_int))
    raw = make_raw(liquid="glycerin", resolution=6, end_time=t_end, forcing={"period": 1.0},
                   motion={"file": table},
                   output={"sample_every_periods": 0.25,
                           "snapshot_times": [float(v) for v in np.arange(4.0, 6.01, 0.25)]})
    raw.pop("duration_periods")
    case = resolve(raw)
    out = tmp_path / "spin.h5"
    res = run_case(case, out_path=str(out))
    # the curvature from the highest particle of each lattice column against its own r^2 (the
    # gauges' window would bias a slope upwards by up to |slope| dx: +25 % here), averaged over the
    # 9 snapshots of the last 2 s (the spin-up leaves inertial waves of ~4 % of Omega r)
    curv = []
    with h5py.File(out, "r") as f:
        for g in f["snapshots"].values():
            if float(g.attrs["t"]) < 4.0 - 1e-9:
                continue
            pos = np.asarray(g["position"])
            ix = np.clip((pos[:, 0] / case.dx_h).astype(int), 0, case.nx - 1)
            iy = np.clip((pos[:, 1] / case.dy_h).astype(int), 0, case.ny - 1)
            key = ix * case.ny + iy
            order = np.lexsort((pos[:, 2], key))
            last = np.r_[key[order][1:] != key[order][:-1], True]
            top = order[last]
            r2 = (pos[top, 0] - L / 2) ** 2 + (pos[top, 1] - W / 2) ** 2
            curv.append(np.polyfit(r2, pos[top, 2], 1)[0])
    assert len(curv) == 9
    expected = omega ** 2 / (2 * 9.81)
    print(f"curvature {np.mean(curv):.4f} (+- {np.std(curv):.4f}) vs {expected:.4f}; "
          f"rms relative speed {np.sqrt(np.mean(np.sum(res['state'].vel ** 2, axis=1))):.4f} m/s")
    # (measured +2.5 % +- 2.4 %; +12 % before the ghosts' pressure extrapolation took the
    # centrifugal term)
    assert np.mean(curv) == pytest.approx(expected, rel=0.05), curv
    # the liquid turns with the tank: relative speed small against Omega r at the corner
    u_corner = omega * math.hypot(L / 2, W / 2)
    vel = res["state"].vel
    assert np.sqrt(np.mean(np.sum(vel ** 2, axis=1))) < 0.03 * u_corner  # measured 1.2 %
