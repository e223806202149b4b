"""Ghost-fluid walls (docs/model.md §5, §5.2)."""
import itertools

import numpy as np
import pytest

from solver.sph.walls import generate_ghosts, update_ghost_fields, update_ghost_state

BOUNDS = np.array([1.0, 0.8, 0.6])


def _ghosts_of(pos, vel, p, rho, vol, reach=0.1, g_eff=(0.3, 0.0, -9.81), no_slip=False,
               c0=20.0, rho0=1000.0):
    parent, code = generate_ghosts(pos, BOUNDS, reach)
    nf, ng = pos.shape[0], parent.shape[0]
    nt = nf + ng
    P, U, UV = np.zeros((nt, 3)), np.zeros((nt, 3)), np.zeros((nt, 3))
    R, Pr, V = np.zeros(nt), np.zeros(nt), np.zeros(nt)
    P[:nf], U[:nf], R[:nf], Pr[:nf], V[:nf] = pos, vel, rho, p, vol
    update_ghost_state(nf, parent, code, BOUNDS, np.array(g_eff), c0, rho0, no_slip, False,
                       P, U, UV, R, Pr, V)
    return parent, code, P[nf:], U[nf:], UV[nf:], R[nf:], Pr[nf:], V[nf:]


def test_corner_particle_makes_seven_mirrored_ghosts():
    pos = np.array([[0.02, 0.03, 0.04], [0.5, 0.4, 0.3]])  # one near a corner, one in the bulk
    vel = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    parent, code, gp, gu, guv, *_ = _ghosts_of(pos, vel, np.zeros(2), np.full(2, 1000.0),
                                             np.full(2, 1e-6))
    assert parent.tolist() == [0] * 7
    expected = set()
    for sx, sy, sz in itertools.product((1, -1), repeat=3):
        if (sx, sy, sz) != (1, 1, 1):
            expected.add((0.02 * sx, 0.03 * sy, 0.04 * sz))
    got = {tuple(np.round(g, 12)) for g in gp}
    assert got == {tuple(np.round(e, 12)) for e in expected}
    # free-slip: mirror (normal components reversed); here the viscous velocity equals it
    for g, u, uv in zip(gp, gu, guv):
        sign = np.where(np.isclose(g, pos[0]), 1.0, -1.0)
        assert np.allclose(u, sign * vel[0]) and np.allclose(uv, u)


def test_high_walls_and_roof_and_no_slip():
    pos = np.array([[0.97, 0.5, 0.58]])  # near x = L and the roof z = D
    vel = np.array([[1.0, -2.0, 0.5]])
    parent, code, gp, gu, guv, *_ = _ghosts_of(pos, vel, np.zeros(1), np.full(1, 1000.0),
                                             np.full(1, 1e-6), no_slip=True)
    assert len(parent) == 3
    got = {tuple(np.round(g, 12)) for g in gp}
    assert got == {(1.03, 0.5, 0.58), (0.97, 0.5, 0.62), (1.03, 0.5, 0.62)}
    for g, u, uv in zip(gp, gu, guv):
        n_ref = int(np.sum(~np.isclose(g, pos[0])))
        assert np.allclose(uv, (-1.0) ** n_ref * vel[0])  # no-slip: (-1)^|s| u
        sign = np.where(np.isclose(g, pos[0]), 1.0, -1.0)
        assert np.allclose(u, sign * vel[0])  # continuity keeps the mirror velocity


def test_ghost_pressure_extrapolation_and_volume():
    g_eff = np.array([0.4, 0.0, -9.81])
    pos = np.array([[0.03, 0.4, 0.05]])
    p, rho, vol = np.array([2500.0]), np.array([1001.0]), np.array([2.0e-6])
    parent, code, gp, _, _, grho, gpr, gvol = _ghosts_of(pos, np.zeros((1, 3)), p, rho, vol,
                                                        g_eff=g_eff)
    for g, pr, rg, v in zip(gp, gpr, grho, gvol):
        assert pr == pytest.approx(p[0] + rho[0] * g_eff @ (g - pos[0]))
        assert rg == pytest.approx(1000.0 + pr / 20.0 ** 2)
        assert v == vol[0]  # V_g = V_i (docs/model.md §5.2)
    bottom = np.argmin(gp[:, 2] - (-0.05) + np.abs(gp[:, 0] - 0.03))
    assert gpr[bottom] == pytest.approx(2500 + 1001 * 9.81 * 0.1)  # deeper ghost, larger p


def test_roof_ghost_pressure_is_clamped():
    pos = np.array([[0.5, 0.4, 0.59]])  # a drop just below the roof, at zero pressure
    _, code, gp, _, _, _, gpr, _ = _ghosts_of(pos, np.zeros((1, 3)), np.zeros(1),
                                             np.full(1, 1000.0), np.full(1, 1e-6))
    assert code[0, 2] == 2 and gpr[0] == 0.0  # extrapolation would give -ρ g 0.02 < 0


def test_ghost_fields_mirror_gradient_around_hydrostatics():
    c0, rho0 = 20.0, 1000.0
    g_eff = np.array([0.0, 0.0, -9.81])
    pos = np.array([[0.5, 0.4, 0.02]])
    parent, code = generate_ghosts(pos, BOUNDS, 0.05)
    assert len(parent) == 1
    nt = 2
    rho = np.array([1002.0, 0.0])
    shift = np.array([[0.1, 0.2, 0.3], [0, 0, 0]], float)
    gh = rho[0] * g_eff / c0 ** 2
    grad = np.array([[1.0, 2.0, 3.0], [0, 0, 0]]) + np.vstack([gh, 0 * gh])
    nu, mut = np.array([1e-3, 0.0]), np.array([2e-3, 0.0])
    update_ghost_fields(1, parent, code, g_eff, c0, False, rho, shift, grad, nu, mut)
    assert np.allclose(shift[1], [0.1, 0.2, -0.3])
    # hydrostatic part kept, dynamic part mirrored
    assert np.allclose(grad[1], np.array([1.0, 2.0, -3.0]) + gh)
    assert nu[1] == 1e-3 and mut[1] == 2e-3
