"""Every number the time loop derives from a resolved case, computed once.

``Discretisation.of(case)`` is a frozen object: the smoothing length and kernel support, the neighbour-list
skins, the time-step bases, the precision, the wall mode, and the coefficients of the two kinds of
stage the loop evaluates (``run`` and ``settling``, docs/model.md, "Settling").  The solver, the
settling phase, the instability checks, ``sph-slosh info`` and the cost model read it instead of
re-deriving h, 2h or a time step from the case; a second backend reads the same object, so it
cannot disagree with the CPU one about the physics of a stage.

The model *choices* (kernel support, wall condition, LES, shifting, diffusion cap...) are made
when the case is resolved (solver/case/decisions.py, with their reasons in ``case.decisions``); this module
turns them into the coefficients of the equations.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.physics.constants import KARMAN
SETTLING_DELTA = 0.1  # constant delta-SPH coefficient of the settling phase (docs/model.md 6.3)
RESONANT_SPEED_DIVISOR = 10.0  # U_max = c0/10: the shifting strength of a resonant scene and of
# the settling phase (written as a division: c0 / 10 and 0.1 c0 differ in the last bit)


def mixing_length(smagorinsky_constant, two_h):
    """C_s 2h / kappa: the wall distance at which the near-wall mixing length kappa y reaches the
    Smagorinsky length C_s 2h (the near-wall damping of nu_t, docs/model.md §4.3); in the unit of
    ``two_h`` (metres, or dx for 2h given as the kernel support 2h/dx)."""
    return smagorinsky_constant * two_h / KARMAN


def neighbour_reach(two_h, skin_fraction):
    """Cut-off of the Verlet list and of the ghost layer: 2h plus its skin (a fraction of 2h)."""
    return two_h + skin_fraction * two_h


def auto_diffusion_cap(two_h, c0, cfl, dt_viscous_factor):
    """The nu_delta cap that makes the diffusion time-step limit equal the acoustic one (the
    `auto` of model.delta_max): dt_viscous_factor (2h)^2 / cap = cfl 2h / c0."""
    return dt_viscous_factor * two_h * c0 / cfl


@dataclass(frozen=True)
class StageModel:
    """The coefficients of one kind of RK stage (the run, or the settling phase).

    forcing: the tank acceleration acts; no_slip: viscous ghost velocity of the no-slip wall;
    les_coef = rho0 (C_s 2h)^2; mu: dynamic viscosity [Pa s] (float64, for the stage sums) and
    ``mu_loops`` in the pair loops' precision; delta_const > 0: constant delta-SPH diffusion
    delta h c0, else delta_coef = (C_delta l)^2 for the dynamic one (both 0: no diffusion);
    shift_coef = U_max l, u_cap: the shifting cap U_max/2."""

    name: str
    forcing: bool
    no_slip: bool
    les_coef: float
    mu: float
    mu_loops: float
    delta_const: float
    delta_coef: float
    shift_coef: float
    u_cap: float


@dataclass(frozen=True)
class Discretisation:
    """Derived numbers of one resolved case (see the module docstring)."""

    dx: float
    h: float
    two_h: float
    skin: float  # Verlet skin [m]
    inner_skin: float  # skin of the inner list the pair loops use [m]
    reach: float  # 2h + skin: Verlet list and ghost layer
    inner_cut: float  # 2h + inner skin
    bounds: tuple  # (L, W, D) of the tank [m]
    c0: float
    rho0: float
    nu: float
    mu: float
    cfl: float
    dt_viscous_factor: float
    dt_force_factor: float
    dt_acoustic: float  # cfl 2h / c0
    precision: str  # "float32" or "float64": the pair loops' arithmetic
    boundary: str  # "no-slip" or "free-slip" (the run; the settling phase is free-slip)
    diffusion: str  # model.density_diffusion
    nu_delta_cap: float
    shifting: bool
    vicinity: bool  # shifting_free_surface = vicinity
    lambda_normal: bool  # shifting_normal = lambda
    les_wall_len2: float  # (C_s 2h / kappa)^2 of the near-wall damping of nu_t (0: off)
    run: StageModel
    settling: StageModel

    @property
    def single(self):
        return self.precision == "float32"

    @property
    def ftype(self):
        return np.float32 if self.single else np.float64

    def stage(self, settling):
        return self.settling if settling else self.run

    def dt_viscous(self, nu):
        """Viscous step limit dt_viscous_factor (2h)^2 / nu for a kinematic viscosity nu."""
        return self.dt_viscous_factor * self.two_h ** 2 / nu

    def dt_diffusion(self, nu_delta):
        """Diffusion step limit dt_viscous_factor (2h)^2 / nu_delta (inf without diffusion)."""
        return self.dt_viscous_factor * self.two_h ** 2 / nu_delta if nu_delta > 0 else math.inf

    def list_refresh(self, stale, d_outer2, d_inner2):
        """(rebuild, inner): whether a stage rebuilds the ghosts and the Verlet list, and whether
        it refreshes the inner list, from the largest squared displacements since each was built
        (``stale``: no valid list).  The Verlet list (2h + skin) is rebuilt when a particle has
        moved half the skin; the inner list (2h + inner skin) when one has moved half the inner
        skin, and it is complete only if no particle has moved more than (skin - inner skin)/2
        since the Verlet build, else the Verlet list is rebuilt too."""
        rebuild = stale or d_outer2 > (0.5 * self.skin) ** 2
        inner = rebuild or d_inner2 > (0.5 * self.inner_skin) ** 2
        if inner and d_outer2 > (0.5 * (self.skin - self.inner_skin)) ** 2:
            rebuild = True
        return rebuild, inner

    def dt_force(self, max_acc):
        return self.dt_force_factor * math.sqrt(self.dx / max(max_acc, 1e-12))

    @classmethod
    def of(cls, case):
        """The discretisation of a resolved case (cheap: build it where it is needed, once)."""
        m = case.model
        h = case.h
        two_h = 2.0 * h
        skin = m["neighbour_skin"] * two_h
        inner_skin = m["neighbour_inner_skin"] * two_h
        reach = neighbour_reach(two_h, m["neighbour_skin"])
        inner_cut = neighbour_reach(two_h, m["neighbour_inner_skin"])
        c0, rho0 = case.c0, case.rho0
        mu = rho0 * case.nu
        single = m["precision"] == "float32"
        ftype = np.float32 if single else np.float64
        les_coef = (rho0 * (m["smagorinsky_constant"] * two_h) ** 2
                    if case.turbulence == "les" else 0.0)
        # near-wall damping of the eddy viscosity: only with LES and no-slip walls
        damped = (case.turbulence == "les" and case.boundary == "no-slip"
                  and m["les_wall_damping"] == "mixing-length")
        wall_len2 = mixing_length(m["smagorinsky_constant"], two_h) ** 2 if damped else 0.0
        ell = two_h if m["delta_length"] == "2h" else case.dx
        diffusion = m["density_diffusion"]
        if diffusion == "constant":
            delta_const, delta_coef = m["delta"] * h * c0, 0.0
        elif diffusion == "off":
            delta_const, delta_coef = 0.0, 0.0
        else:
            delta_const, delta_coef = 0.0, (m["delta_constant"] * ell) ** 2
        shift_len = two_h if m["shifting_length"] == "2h" else case.dx
        run = StageModel("run", True, case.boundary == "no-slip", les_coef, mu, ftype(mu),
                         delta_const, delta_coef, case.u_max * shift_len, 0.5 * case.u_max)
        # settling (docs/model.md 6.3): constant delta = 0.1, shifting at the resonant-scene
        # strength U_max = c0/10 whatever the scene, no viscous or eddy-viscosity term, free-slip
        # walls, no tank acceleration: the settled state depends neither on the forcing nor on the
        # viscosity or the wall condition, so runs of one density share it
        u_settle = c0 / RESONANT_SPEED_DIVISOR
        settling = StageModel("settling", False, False, 0.0, 0.0, ftype(mu) * 0,
                              SETTLING_DELTA * h * c0, 0.0, u_settle * shift_len,
                              0.5 * c0 / RESONANT_SPEED_DIVISOR)
        return cls(
            dx=case.dx, h=h, two_h=two_h, skin=skin, inner_skin=inner_skin,
            reach=reach, inner_cut=inner_cut,
            bounds=(case.length, case.width, case.height), c0=c0, rho0=rho0, nu=case.nu, mu=mu,
            cfl=m["cfl"], dt_viscous_factor=m["dt_viscous_factor"],
            dt_force_factor=m["dt_force_factor"], dt_acoustic=m["cfl"] * two_h / c0,
            precision=m["precision"], boundary=case.boundary, diffusion=diffusion,
            nu_delta_cap=case.nu_delta_cap, shifting=case.shifting,
            vicinity=m["shifting_free_surface"] == "vicinity",
            lambda_normal=m["shifting_normal"] == "lambda", les_wall_len2=wall_len2, run=run,
            settling=settling)


def lattice_counts(length, width, depth, resolution):
    """(nx, ny, nz, dz): the particle layers of the lattice along x, y, z and the layer spacing
    dz = H/N (nx or ny may be 0 for a resolution too coarse for the tank)."""
    dz = depth / resolution
    return int(round(length / dz)), int(round(width / dz)), resolution, dz


def lattice(length, width, depth, resolution):
    """The fluid lattice of N = resolution layers over the depth (docs/model.md §6.3):
    (nx, ny, nz, dx_h, dy_h, dz, dx) with dx the cube root of the cell volume."""
    nx, ny, nz, dz = lattice_counts(length, width, depth, resolution)
    dx_h, dy_h = length / nx, width / ny
    dx = (dx_h * dy_h * dz) ** (1.0 / 3.0)
    return nx, ny, nz, dx_h, dy_h, dz, dx


def smoothing_length(kernel_support, dx):
    """h = (2h/dx) dx / 2 from the kernel support 2h/dx."""
    return 0.5 * kernel_support * dx


def flow_speed_cap(depth, g):
    """sqrt(2 g H): the fastest flow the sound speed is sized for (run-up to 2H)."""
    return math.sqrt(2 * g * depth)


def auto_sound_speed(u_lin, u_cap):
    """c0 = 10 max(sqrt(2 g H), min(u_lin, sqrt(2 g H))) (docs/model.md §6.2): a Mach number of
    at most 0.1 for every flow speed up to the cap."""
    return 10.0 * max(u_cap, min(u_lin, u_cap))


def diffusion_cap(delta_max, h, c0):
    """The nu_delta cap delta_max h c0 of a user's model.delta_max."""
    return delta_max * h * c0
