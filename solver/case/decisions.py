"""The ``auto`` decisions of a case: each model choice the scene makes, with its reason.

Each function takes the inputs it needs and returns the value and the sentence that goes into
``case.decisions`` (docs/case-file.md, "Scene-adaptive model choice"). The formulas of the
numbers (the lattice, h, c0, the diffusion cap) live in :mod:`solver.sph.discretisation`; the
linear theory in :mod:`solver.physics.linear`; the measured support law in
:mod:`solver.case.support_law`."""
from __future__ import annotations

import math

from solver.case.schema import KERNEL_SUPPORT_MIN, fail
from solver.case.support_law import FIT_RANGE, auto_kernel_support, expected_period_error
from solver.physics.constants import G
from solver.physics.linear import (linear_wall_amplitude, natural_frequency, reynolds,
                                   stokes_damping, surface_horizontal_amplitude, wavenumber)
from solver.sph.discretisation import (RESONANT_SPEED_DIVISOR, auto_diffusion_cap,
                                       auto_sound_speed, diffusion_cap, flow_speed_cap,
                                       mixing_length, neighbour_reach)

# no-slip when the Stokes layers damp mode (1,0) by at least this damping ratio gamma_s / sigma1
# (docs/validation.md): water 0.092 %, sunflower oil 0.64 %, castor oil 0.93 %,
# glycerin 3.2 % in the paper's tank.  0.2 % is about half the numerical damping ratio of the
# finest measured setting (0.45 %, N = 12, 2h = 3.3 dx): below it the wall layers' effect is lost
# in the numerical damping at any affordable N; above it the no-slip ghost walls reproduce the
# layers' damping even unresolved (castor oil, N = 5-10: 0.75-1.6x the Stokes-layer theory).
STOKES_DAMPING_MIN = 0.002
LES_MIN_REYNOLDS = 1500.0  # LES when Re = sqrt(gH) H / nu >= this (glycerin 428, castor oil 4943)


def kernel_support(setting, resolution):
    """2h/dx: auto = the cheapest support whose measured period error of mode (1,0) meets the
    target at this N (solver/case/support_law.py)."""
    if setting == "auto":
        return auto_kernel_support(resolution)
    s = float(setting)
    if s < KERNEL_SUPPORT_MIN:
        fail("model.kernel_support", s,
             f"allowed: 'auto' or a support 2h >= {KERNEL_SUPPORT_MIN} dx (a smaller kernel "
             "reaches almost no neighbour: the SPH sums are meaningless)")
    e = expected_period_error(resolution, s)
    if e != e:
        return s, f"2h = {s:g} dx set by the user (no measured period-error law for this support)"
    where = "" if FIT_RANGE[0] <= resolution <= FIT_RANGE[1] else ", the law extrapolated"
    return s, (f"2h = {s:g} dx set by the user (expected period error of mode (1,0) at "
               f"N = {resolution}: {100 * e:+.2f} %{where})")


def linear_flow_speed(length, width, depth, amplitude, period, initial_wave, motion):
    """Twice the linear theory's surface speed of the scene (docs/model.md §3.1); inf for a
    tabulated motion (no single-harmonic estimate)."""
    sigma = 2 * math.pi / period
    k1 = math.pi / length
    u_lin = 0.0
    if amplitude > 0:
        eta_w = linear_wall_amplitude(length, depth, amplitude, sigma)
        u_lin = max(u_lin, 2 * sigma * max(surface_horizontal_amplitude(eta_w, k1, depth),
                                           amplitude))
    if initial_wave:
        mm, nn = initial_wave["mode"]
        s_w = natural_frequency(length, width, depth, mm, nn)
        k_w = wavenumber(length, width, mm, nn)
        u_lin = max(u_lin, surface_horizontal_amplitude(2 * initial_wave["amplitude"] * s_w, k_w,
                                                        depth))
    if motion is not None:
        u_lin = math.inf
    return u_lin


def sound_speed(setting, u_lin, depth):
    if setting == "auto":
        c0 = auto_sound_speed(u_lin, flow_speed_cap(depth, G))
        return c0, (f"c0 = 10 sqrt(2 g H) = {c0:.3f} m/s: hydrostatics dominate, "
                    "run-up up to 2H allowed (docs/model.md §6.2)")
    c0 = float(setting)
    return c0, f"c0 = {c0} m/s set by the user"


def shifting_speed(setting, u_lin, c0, depth, motion):
    """U_max, the flow speed that sets the shifting strength."""
    if setting != "auto":
        u = float(setting)
        return u, f"U_max = {u} m/s set by the user"
    u_floor = 0.01 * math.sqrt(G * depth)
    if u_lin < u_floor:
        return u_floor, (f"U_max = 0.01 sqrt(g H) = {u_floor:.4g} m/s: no flow expected "
                         "(tank at rest); shifting only keeps the particles ordered")
    u_res = c0 / RESONANT_SPEED_DIVISOR
    if u_lin < u_res:
        return u_lin, (f"U_max = {u_lin:.4g} m/s from linear theory "
                       "(twice the linear surface speed, docs/model.md §3.1)")
    if motion is not None:
        return u_res, (f"U_max = c0/10 = {u_res:.4g} m/s (a tabulated motion: the linear theory "
                       "of one harmonic does not bound its response, docs/model.md §3.1)")
    return u_res, (f"U_max = c0/10 = {u_res:.4g} m/s (resonant or strongly nonlinear scene, "
                   "docs/model.md §3.1)")


def wall_condition(setting, length, width, depth, nu, sigma1, dx):
    """No-slip where the Stokes layers on the walls and the bottom carry a physically significant
    part of the damping of mode (1,0): zeta_s = gamma_s / sigma1 >= STOKES_DAMPING_MIN (linear
    theory, docs/model.md §10.3). The rule does not depend on the resolution: the free-decay
    table shows the no-slip ghost walls giving the layers' damping even when the layer is far
    thinner than dx, and the settings comparison (N = 6) that no-slip raises the oils' P_diss by
    35 % while its numerical share falls. It reproduces the seed paper's choices (free-slip for
    water, no-slip for the oils)."""
    re_num = reynolds(depth, nu)
    delta_bl = depth / math.sqrt(re_num)
    ratio = delta_bl / dx
    zeta_s = stokes_damping(length, width, depth, nu, sigma1) / sigma1
    if setting != "auto":
        return setting, (f"{setting} set by the user (Stokes-layer damping ratio "
                         f"{100 * zeta_s:.3g} %, boundary layer H/sqrt(Re) = "
                         f"{delta_bl * 1e3:.3g} mm = {ratio:.3g} dx)")
    significant = zeta_s >= STOKES_DAMPING_MIN
    wall = "no-slip" if significant else "free-slip"
    return wall, (
        f"{wall}: the Stokes layers damp mode (1,0) by zeta_s = gamma_s/sigma1 = "
        f"{100 * zeta_s:.3g} % {'>=' if significant else '<'} {100 * STOKES_DAMPING_MIN:g} % "
        + ("(a physical part of the damping: the no-slip walls carry it, even with the layer "
           f"H/sqrt(Re) = {delta_bl * 1e3:.3g} mm = {ratio:.3g} dx unresolved)" if significant else
           "(negligible next to the numerical damping; a no-slip wall would only add eddy "
           "viscosity at the wall; set model.boundary: no-slip to impose it)")
        + "; the rule reproduces the seed paper's choices")


def turbulence(setting, smagorinsky_constant, depth, nu):
    """The Smagorinsky term only where the Reynolds number calls for it."""
    re_num = reynolds(depth, nu)
    if setting != "auto":
        return setting, f"{setting} set by the user (Re = {re_num:.4g})"
    les = re_num >= LES_MIN_REYNOLDS and smagorinsky_constant > 0
    model = "les" if les else "none"
    if les:
        why = (f">= {LES_MIN_REYNOLDS:g}: breaking, fragmenting free surface, sub-grid eddies "
               "modelled (the seed paper's delta-LES-SPH closure)")
    elif smagorinsky_constant > 0:
        why = (f"< {LES_MIN_REYNOLDS:g}: laminar, smooth periodic flow (the paper's glycerin "
               "case); no eddy viscosity")
    else:
        why = "smagorinsky_constant = 0"
    return model, f"{model}: Re = sqrt(g H) H / nu = {re_num:.4g} " + why


def les_wall_damping(setting, turbulence, boundary, smagorinsky_constant, kernel_support):
    """The reason of a near-wall damping of the eddy viscosity (None where it does not act: the
    default, or no LES, or free-slip walls)."""
    if setting == "none":
        return None
    if turbulence != "les" or boundary != "no-slip":
        return (f"{setting} set by the user, inactive: it damps the eddy viscosity at no-slip "
                f"walls, and this run has turbulence = {turbulence}, {boundary} walls")
    ell = mixing_length(smagorinsky_constant, kernel_support)  # in dx
    return (f"mixing length 1/l^2 = 1/(C_s 2h)^2 + 1/(kappa y)^2 at the no-slip walls (set by the "
            f"user): nu_t x y^2/(y^2 + (C_s 2h/kappa)^2), C_s 2h/kappa = {ell:.3g} dx; the first "
            f"layer (y = dx/2) keeps {0.25 / (0.25 + ell * ell):.2f} of its eddy viscosity")


def roof_note(depth, height, u_max, moving, h, skin_fraction):
    """Ghosts are made only for particles within 2h + skin of a wall, so the roof costs nothing
    until the liquid gets there; the run-up estimate says whether it will."""
    runup = depth + u_max ** 2 / (2 * G) if moving else depth
    reach = neighbour_reach(2 * h, skin_fraction)
    reaches = runup >= height - reach
    return (f"roof ghosts only for particles within 2h + skin = {reach * 1e3:.3g} mm of the roof "
            f"(none until the liquid gets there); run-up estimate H + U_max^2/(2g) = {runup:.3g} m "
            f"vs roof {height} m -> "
            + ("the liquid may reach the roof: roof ghosts will engage" if reaches
               else "not expected to reach it")
            + "; a particle above the roof is reflected and counted (n_reflections)")


def diffusion_limit(setting, h, c0, cfl, dt_viscous_factor):
    """Cap of the dynamic diffusion coefficient (an open choice, docs/model.md §2.3): in splashes
    ||D|| spikes and the diffusion limit 0.031 (2h)^2 / max nu_delta would shrink the global step
    by 10-20x (measured). auto: the cap that makes the diffusion limit equal the acoustic one."""
    if setting == "auto":
        cap = auto_diffusion_cap(2 * h, c0, cfl, dt_viscous_factor)
        return cap, (f"nu_delta <= {cap:.4g} m^2/s (delta <= {cap / (h * c0):.3f}): the "
                     "diffusion time-step limit never falls below the acoustic one")
    if setting == "none":
        return math.inf, "no cap on nu_delta (the diffusion limit may govern the time step)"
    cap = diffusion_cap(float(setting), h, c0)
    return cap, f"nu_delta <= delta_max h c0 = {cap:.4g} m^2/s (user)"


def shifting(setting, disturbed):
    if setting != "auto":
        on = bool(setting)
        return on, f"{'on' if on else 'off'} set by the user"
    if disturbed:
        return True, "on: forced or initially disturbed liquid, the flow disorders the particles"
    return False, ("off: tank at rest, no flow to disorder the particles (with shifting the "
                   "lattice slowly compacts and releases ~1e-4 m g H/2 as kinetic energy)")
