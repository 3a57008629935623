#!/usr/bin/python3
"""Analytic reference values for the tutorials (SI units throughout).

Formulas (see /work/shared/PAPER.md and the tutorial READMEs):

* Archimedes number       Ar = d^3 rho_f (rho_p - rho_f) g / mu^2
* Wen-Yu (1966)           Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7,  u_mf = Re_mf mu / (rho_f d)
* Ergun (paper eq 18)     dp/L = 150 (1-e)^2 mu U / (e^3 d^2) + 1.75 (1-e) rho_f U^2 / (e^3 d)
* bed buoyant weight      dp_bed / L = (1-e) (rho_p - rho_f) g
* Ergun u_mf              Ergun dp/L = buoyant weight, solved as a quadratic in U
* Schiller-Naumann        C_d = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, C_d = 0.44 above
* terminal velocity       (3/4) C_d(Re) rho_f v^2 / d * alpha_f^-n = (rho_p - rho_f) g,
                          Re = alpha_f v d / nu.  n = 1.65 is the Wen-Yu (Gidaspow 1994) voidage
                          correction in its per-particle form (f = beta V_p / alpha_s (u - v) with
                          beta = 3/4 C_d alpha_s alpha_f rho_f |u-v| / d alpha_f^-2.65); alpha_f = 1
                          gives the single sphere in an unbounded fluid.

Run this file to print the reference table of PAPER.md and check it (exit code 1 on a mismatch).
"""
import math

G = 9.81
RHO_F = 1000.0
MU_F = 1.0e-3
RHO_P = 2000.0
CD_NEWTON = 0.44          # constant C_d above Re = 1000 (Gidaspow 1994; the paper prints 0.424)
WEN_YU_EXPONENT = 1.65    # per-particle Wen-Yu voidage exponent (Eulerian beta uses 2.65)


def archimedes(d, rho_p=RHO_P, rho_f=RHO_F, mu=MU_F, g=G):
    return d ** 3 * rho_f * (rho_p - rho_f) * g / mu ** 2


def u_mf_wen_yu(d, rho_p=RHO_P, rho_f=RHO_F, mu=MU_F, g=G):
    """Minimum fluidisation velocity (superficial, m/s) from the Wen-Yu correlation."""
    re_mf = math.sqrt(33.7 ** 2 + 0.0408 * archimedes(d, rho_p, rho_f, mu, g)) - 33.7
    return re_mf * mu / (rho_f * d)


def ergun_gradient(u, eps, d, rho_f=RHO_F, mu=MU_F):
    """Ergun pressure gradient (Pa/m) for superficial velocity u (scalar or numpy array)."""
    a = 150.0 * (1.0 - eps) ** 2 * mu / (eps ** 3 * d ** 2)
    b = 1.75 * (1.0 - eps) * rho_f / (eps ** 3 * d)
    return a * u + b * u * abs(u)


def ergun_pressure_drop(u, eps, d, height, rho_f=RHO_F, mu=MU_F):
    return ergun_gradient(u, eps, d, rho_f, mu) * height


def buoyant_weight_gradient(eps, rho_p=RHO_P, rho_f=RHO_F, g=G):
    """Bed buoyant weight per unit area and unit height (Pa/m): (1-e)(rho_p-rho_f) g."""
    return (1.0 - eps) * (rho_p - rho_f) * g


def u_mf_ergun(eps, d, rho_p=RHO_P, rho_f=RHO_F, mu=MU_F, g=G):
    """Superficial velocity where the Ergun pressure drop equals the bed's buoyant weight."""
    a = 150.0 * (1.0 - eps) ** 2 * mu / (eps ** 3 * d ** 2)
    b = 1.75 * (1.0 - eps) * rho_f / (eps ** 3 * d)
    c = buoyant_weight_gradient(eps, rho_p, rho_f, g)
    return (-a + math.sqrt(a * a + 4.0 * b * c)) / (2.0 * b)


def cd_schiller_naumann(re, cd_newton=CD_NEWTON):
    if re <= 0.0:
        return float("inf")
    if re < 1000.0:
        return 24.0 / re * (1.0 + 0.15 * re ** 0.687)
    return cd_newton


def drag_force_single(v, d, alpha_f=1.0, rho_f=RHO_F, mu=MU_F, exponent=WEN_YU_EXPONENT):
    """Drag (N) on one sphere at relative (interstitial) speed v with the Wen-Yu correction."""
    if v <= 0.0:
        return 0.0
    re = alpha_f * v * d * rho_f / mu
    vp = math.pi * d ** 3 / 6.0
    return 0.75 * cd_schiller_naumann(re) * rho_f * v * v / d * vp * alpha_f ** (-exponent)


def terminal_velocity(d, rho_p=RHO_P, rho_f=RHO_F, mu=MU_F, g=G, alpha_f=1.0,
                      exponent=WEN_YU_EXPONENT, tol=1e-12):
    """Terminal settling speed (m/s, positive) by bisection on the force balance
    drag = (rho_p - rho_f) V_p g (buoyancy included, added mass irrelevant at steady state)."""
    vp = math.pi * d ** 3 / 6.0
    weight = (rho_p - rho_f) * vp * g
    lo, hi = 0.0, 1.0
    while drag_force_single(hi, d, alpha_f, rho_f, mu, exponent) < weight:
        hi *= 2.0
    while hi - lo > tol * max(hi, 1e-30):
        mid = 0.5 * (lo + hi)
        if drag_force_single(mid, d, alpha_f, rho_f, mu, exponent) < weight:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def relaxation_time_paper(d, rho_p=RHO_P, rho_f=RHO_F, g=G):
    """Paper's particle time scale t_p = sqrt(2 s^2 d / ((s - 1) g)), s = rho_p / rho_f."""
    s = rho_p / rho_f
    return math.sqrt(2.0 * s * s * d / ((s - 1.0) * g))


def relaxation_time_settling(d, rho_p=RHO_P, rho_f=RHO_F, mu=MU_F, g=G):
    """Settling time scale v_t / g' with g' = (1 - rho_f/rho_p) g (no added mass)."""
    return terminal_velocity(d, rho_p, rho_f, mu, g) / ((1.0 - rho_f / rho_p) * g)


def pcm_fluid_fraction(d, cell_volume):
    """Particle-centroid-method fluid fraction of a cell holding one sphere."""
    return 1.0 - math.pi * d ** 3 / 6.0 / cell_volume


REFERENCE = {  # PAPER.md table: d mm -> (Ar, u_mf WY mm/s, Ergun 0.40, Ergun 0.45, U_t mm/s)
    1: (9810, 5.49, 6.22, 9.09, 112),
    2: (7.85e4, 16.1, 16.9, 22.3, 208),
    3: (2.65e5, 25.2, 25.3, 32.1, 292),
    4: (6.28e5, 32.5, 32.0, 39.7, 345),
}


def _self_check():
    print("water rho_f %g kg/m3, mu %g Pa s, rho_p %g kg/m3, g %g m/s2" % (RHO_F, MU_F, RHO_P, G))
    print("| d mm | Ar | u_mf Wen-Yu mm/s | u_mf Ergun eps 0.40 / 0.45 mm/s | U_t mm/s (Schiller-Naumann) |")
    print("|---|---|---|---|---|")
    ok = True
    for dmm, ref in REFERENCE.items():
        d = dmm * 1e-3
        vals = (archimedes(d), 1e3 * u_mf_wen_yu(d), 1e3 * u_mf_ergun(0.40, d),
                1e3 * u_mf_ergun(0.45, d), 1e3 * terminal_velocity(d))
        print("| %d | %.4g | %.2f | %.2f / %.2f | %.1f |" % ((dmm,) + vals))
        for got, want in zip(vals, ref):
            # the table is rounded to 3 significant digits
            if abs(got - want) > 0.006 * abs(want):
                print("  MISMATCH for d = %d mm: got %.4g, table %.4g" % (dmm, got, want))
                ok = False
    print("reference table reproduced" if ok else "REFERENCE TABLE NOT REPRODUCED")
    return ok


if __name__ == "__main__":
    import sys
    sys.exit(0 if _self_check() else 1)
