#!/usr/bin/python3
"""Write the parameter-dependent files of the binary-segregation case (called by Allrun).

    /usr/bin/python3 setup_case.py [--u0 U] [--fine-diameter MM] [--voidage centre|diffusion]
                                   [--ci] [--end-time T] [--np N] [--no-dem-contact-force]
                                   [--case DIR] [--relative-lcase]

    --u0 U               inlet (superficial) velocity, m/s (paper: 1.0, 1.5, 2.0; default 1.0)
    --fine-diameter MM   fine particle diameter d_f, mm (paper: 2, 3, 4, 5; default 5); d_c = 10 mm
    --voidage MODEL      diffusion (the paper's diffusion voidage with sizeWeighted interpolation;
                         default) or centre (PCM with cellValue interpolation, the stock method)
    --ci                 CI-sized run: same physics, 1.5 m pipe, 1.2 s (full: 3.6 m, 3.0 s)
    --end-time T         override the end time, s
    --np N               numberOfSubdomains of decomposeParDict (default 2)
    --no-dem-contact-force  diagnostics without the DEM-step contact force (sigmaColDem), which
                         costs about an eighth of the DEM time (demStepContactForce no)
    --relative-lcase     name liggghts-case/ relative to DEM/ (only to regenerate the committed
                         files; every Allrun run writes the absolute path, so a copied run folder
                         still finds it)

Writes, deterministically from the arguments (the committed files are those of the default call
with --relative-lcase):
    case.json                          the parameters (read by postprocess.py and figures.py)
    DEM/parameters.lmp                 LIGGGHTS variables included by both DEM scripts
    CFD/system/blockMeshDict           O-grid of the pipe (../common/pipe_mesh.py)
    CFD/system/runControl              endTime, writeInterval (included by controlDict)
    CFD/system/decomposeParDict        N subdomains, simple split across the pipe (x)
    CFD/constant/couplingProperties    coupling interval, voidage / interpolation models, forces,
                                       diagnostics (size classes, profile times)
    CFD/0/U                            inlet velocity u0 (and the initial field)
"""
import argparse
import functools
import importlib.util
import json
import math
import os
import pathlib
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# The modules the tutorials share are in tutorials/common of the repository: REPO_ROOT's if it is set
# (Allrun exports it, so that a run folder copied out of the repository finds them), else the nearest
# one above this script (Python imports a module from the first folder on sys.path that holds it).
REPO_CANDIDATES = ([os.path.abspath(os.environ["REPO_ROOT"])] if os.environ.get("REPO_ROOT")
                   else [HERE, *map(str, pathlib.Path(HERE).parents)])
sys.path[:0] = [os.path.join(d, "tutorials", "common") for d in REPO_CANDIDATES]
if importlib.util.find_spec("case_setup") is None:
    sys.exit("setup_case.py: cannot find the repository root (a folder holding liggghts-case/ and "
             "tutorials/); set REPO_ROOT")
import case_setup  # noqa: E402
import pipe_mesh  # noqa: E402

# ---------------------------------------------------------------- fixed case data (SI) ----
PIPE_DIAMETER = 0.100
PIPE_LENGTH = {"full": 3.6, "ci": 1.5}
END_TIME = {"full": 3.0, "ci": 1.2}
WRITE_INTERVAL = 0.25          # CFD fields + DEM restart (the solver writes both together)
RHO_P = 2000.0
RHO_F = 1000.0
NU_F = 1.0e-6
G = 9.81
COARSE_DIAMETER = 0.010
FINE_ZONE = (0.1, 0.2)         # m, initial fine group
COARSE_ZONE = (0.2, 0.3)       # m, initial coarse group
SOLID_FRACTION = 0.3           # each group
# Mesh: 6 x 6 cells in the central square, 2 radial cells in each arc block -> 10 across, 24
# around; 10 mm along z. Mean cell size (V_cell^(1/3)) 9.8 mm: d_c/dx = 1.02.
N_SQUARE = 6
N_RADIAL = 2
SQUARE_FRACTION = 0.55
INNER_BULGE = 1.08
DZ = 0.010
# Time steps. CFD: Courant number u dt / dz = 0.15 at u0 = 2 m/s and alpha_f = 0.7.
CFD_DT = 5.0e-4
DEM_DT_CHOICES = (2.5e-5, 2.0e-5, 1.25e-5, 1.0e-5, 5.0e-6)   # divisors of CFD_DT
# sigmaColDem's samples, DEM steps apart: it divides every coupling interval CFD_DT / DEM_DT_CHOICES
# (20-100), and a contact lasts tens of DEM steps, so the averages are those of sampling every step
# (0.2 % in the run mean, 1.3 % in the median step at u0 = 1, d_f = 5 mm) for a third less DEM time.
CONTACT_FORCE_SAMPLE_INTERVAL = 5
RAYLEIGH_FRACTION = 0.15       # DEM dt <= this fraction of the Rayleigh time of the fines
DUMP_INTERVAL = 0.05           # s, DEM dumps (Fig 6 snapshots)
# Contact: Hertz, soft (the suspension is dilute-to-moderate; overlaps stay small)
YOUNGS = 1.0e7
POISSON = 0.45
RESTITUTION = 0.3
FRICTION = 0.5
PROFILE_TIMES = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0)
WRITER = "tutorials/binarySegregation/setup_case.py"   # named in the banner of every dictionary
header = functools.partial(case_setup.foam_header, WRITER)   # header(args_text, cls, obj, location)
write = case_setup.write_case_file                           # write(case, rel, text)
fmt = pipe_mesh.fmt


def rayleigh_time(d, youngs=YOUNGS, poisson=POISSON, rho=RHO_P):
    shear = youngs / (2.0 * (1.0 + poisson))
    return math.pi * 0.5 * d * math.sqrt(rho / shear) / (0.1631 * poisson + 0.8766)


def dem_dt_for(d_fine):
    limit = RAYLEIGH_FRACTION * rayleigh_time(d_fine)
    for dt in DEM_DT_CHOICES:
        if dt <= limit * (1 + 1e-9):
            return dt
    sys.exit("setup_case.py: no DEM time step for d_f = %g m (Rayleigh time %g s)" % (d_fine, rayleigh_time(d_fine)))


def group_count(d):
    """Particles of diameter d that fill one 0.1 m group zone at SOLID_FRACTION."""
    R = 0.5 * PIPE_DIAMETER
    zone = math.pi * R * R * (FINE_ZONE[1] - FINE_ZONE[0])
    return int(round(SOLID_FRACTION * zone / (math.pi * d ** 3 / 6.0)))


def cell_size():
    R = 0.5 * PIPE_DIAMETER
    n_cross = N_SQUARE * N_SQUARE + 4 * N_RADIAL * N_SQUARE
    return (math.pi * R * R / n_cross * DZ) ** (1.0 / 3.0)


def parameters(a):
    size = "ci" if a.ci else "full"
    d_f = a.fine_diameter * 1e-3
    dem_dt = dem_dt_for(d_f)
    interval = int(round(CFD_DT / dem_dt))
    assert abs(interval * dem_dt - CFD_DT) < 1e-12 * CFD_DT
    length = PIPE_LENGTH[size]
    t_end = a.end_time if a.end_time else END_TIME[size]
    dx = cell_size()
    s = RHO_P / RHO_F
    return {
        "case": "binarySegregation",
        "size": size,
        "u0_m_s": a.u0,
        "fine_diameter_m": d_f,
        "coarse_diameter_m": COARSE_DIAMETER,
        "voidage_model": a.voidage,
        "interpolation_model": "sizeWeighted" if a.voidage == "diffusion" else "cellValue",
        "pipe_diameter_m": PIPE_DIAMETER,
        "pipe_length_m": length,
        "end_time_s": t_end,
        "write_interval_s": WRITE_INTERVAL,
        "fine_zone_m": list(FINE_ZONE),
        "coarse_zone_m": list(COARSE_ZONE),
        "solid_fraction_initial": SOLID_FRACTION,
        "fine_count_target": group_count(d_f),
        "coarse_count_target": group_count(COARSE_DIAMETER),
        "particle_density_kg_m3": RHO_P,
        "fluid_density_kg_m3": RHO_F,
        "fluid_kinematic_viscosity_m2_s": NU_F,
        "gravity_m_s2": G,
        "cfd_dt_s": CFD_DT,
        "dem_dt_s": dem_dt,
        "coupling_interval": interval,
        "dump_interval_s": DUMP_INTERVAL,
        "cells": pipe_mesh.cell_count(N_SQUARE, N_RADIAL, int(round(length / DZ))),
        "cell_size_m": dx,
        "coarse_d_over_dx": COARSE_DIAMETER / dx,
        "fine_d_over_dx": d_f / dx,
        "youngs_modulus_Pa": YOUNGS,
        "poisson_ratio": POISSON,
        "restitution": RESTITUTION,
        "friction": FRICTION,
        "rayleigh_time_fine_s": rayleigh_time(d_f),
        "t_p_coarse_s": math.sqrt(2.0 * s * s * COARSE_DIAMETER / ((s - 1.0) * G)),
        "t_p_fine_s": math.sqrt(2.0 * s * s * d_f / ((s - 1.0) * G)),
        "profile_times_s": [t for t in PROFILE_TIMES if t <= t_end + 1e-9],
        "dem_step_contact_force": not a.no_dem_contact_force,
        "contact_force_sample_interval": CONTACT_FORCE_SAMPLE_INTERVAL if not a.no_dem_contact_force else 0,
    }


def args_text_of(a):
    parts = ["--u0 %g" % a.u0, "--fine-diameter %g" % a.fine_diameter, "--voidage %s" % a.voidage]
    if a.ci:
        parts.append("--ci")
    if a.end_time:
        parts.append("--end-time %g" % a.end_time)
    if a.no_dem_contact_force:
        parts.append("--no-dem-contact-force")
    return " ".join(parts)


def parameters_lmp(args_text, p, lcase):
    R = 0.5 * p["pipe_diameter_m"]
    d_f, d_c = p["fine_diameter_m"], p["coarse_diameter_m"]
    skin = max(0.001, 0.4 * d_f)
    return """# DEM/parameters.lmp -- written by ../setup_case.py (%s); edit that script, not this file.
# Included first by in.liggghts_init and in.liggghts_run. SI units. Type 1 = fine, type 2 = coarse.
variable df          equal %s        # fine diameter, m
variable rf          equal %s
variable dc          equal %s        # coarse diameter, m
variable rc          equal %s
variable rhop        equal %s        # particle density, kg/m3
variable R           equal %s        # pipe radius, m
variable Hpipe       equal %s        # pipe length = top of the DEM box (particles above are deleted), m
variable zf0         equal %s        # fine group zone, m
variable zf1         equal %s
variable zc0         equal %s        # coarse group zone, m
variable zc1         equal %s
variable nFine       equal %d        # fine count: solid fraction %g of the zone
variable nCoarse     equal %d        # coarse count: solid fraction %g of the zone
variable youngs      equal %s        # Young's modulus, Pa (soft)
variable poisson     equal %s
variable restitution equal %s
variable friction    equal %s
variable skin        equal %s        # neighbour skin, m
variable dt          equal %s        # DEM time step, s (%.2f x Rayleigh time of the fines; x couplingInterval %d = CFD deltaT %s s)
variable dumpEvery   equal %d        # DEM steps between dumps (%g s)
variable relaxSteps  equal %d        # DEM steps of the gravity-free relaxation after the fill (0.01 s)
variable lcase       string %s   # liggghts-case/ (Allrun writes its absolute path: a copied case still finds it)
""" % (args_text, fmt(d_f), fmt(0.5 * d_f), fmt(d_c), fmt(0.5 * d_c), fmt(RHO_P), fmt(R), fmt(p["pipe_length_m"]),
       fmt(FINE_ZONE[0]), fmt(FINE_ZONE[1]), fmt(COARSE_ZONE[0]), fmt(COARSE_ZONE[1]),
       p["fine_count_target"], SOLID_FRACTION, p["coarse_count_target"], SOLID_FRACTION,
       fmt(YOUNGS), fmt(POISSON), fmt(RESTITUTION), fmt(FRICTION), fmt(skin), fmt(p["dem_dt_s"]),
       p["dem_dt_s"] / p["rayleigh_time_fine_s"], p["coupling_interval"], fmt(CFD_DT),
       int(round(DUMP_INTERVAL / p["dem_dt_s"])), DUMP_INTERVAL, int(round(0.01 / p["dem_dt_s"])), lcase)


def run_control(args_text, p):
    return header(args_text, "dictionary", "runControl", "system") + """
// Included by controlDict. At every write time the solver also writes the DEM restart
// (DEM/restart/liggghts.restart.<time>), so a run can continue from any written time.
deltaT          %s;           // = couplingInterval (%d) x DEM timestep (%s s)
endTime         %s;
writeInterval   %s;

// ************************************************************************* //
""" % (fmt(CFD_DT), p["coupling_interval"], fmt(p["dem_dt_s"]), fmt(p["end_time_s"]), fmt(p["write_interval_s"]))


def u_field(args_text, p):
    u0 = p["u0_m_s"]
    return header(args_text, "volVectorField", "U", "0") + """
// Interstitial fluid velocity. Inlet: constant u0 = %s m/s; the fluid fraction is 1 there,
// so this is also the superficial velocity. The pipe starts filled with water moving at u0
// (a plug flow: what an incompressible column does at once when the inlet opens).

dimensions      [0 1 -1 0 0 0 0];

internalField   uniform (0 0 %s);

boundaryField
{
    inlet
    {
        type            fixedValue;
        value           uniform (0 0 %s);
    }
    outlet
    {
        type            zeroGradient;
    }
    wall
    {
        type            noSlip;
    }
}

// ************************************************************************* //
""" % (fmt(u0), fmt(u0), fmt(u0))


def coupling_properties(args_text, p):
    diffusion = p["voidage_model"] == "diffusion"
    times = " ".join(fmt(t) for t in p["profile_times_s"])
    return header(args_text, "dictionary", "couplingProperties", "constant") + """
// CFD-DEM coupling (model A), read by cfdDemPisoFoam. See docs/models.md.

couplingInterval  %d;                  // DEM steps per CFD step: %d x %s s = deltaT %s s
demScript         "../DEM/in.liggghts_run";   // relative to CFD/ (LIGGGHTS runs with cwd = CFD/)
voidfractionRate  solidFlux;

// d_c / dx = %.2f (cell size %.1f mm): the particle-centroid method (centre) puts a whole coarse
// particle (56 %% of a cell) into one cell. setup_case.py --voidage centre|diffusion selects the
// model (diffusion: the paper's, with sizeWeighted interpolation; centre: PCM with cellValue).
voidFractionModel %s;
centreProps
{
    alphaMin        0.3;               // lower clip of the fluid fraction
}
diffusionProps
{
    alphaMin           0.3;
    bandwidth          1.5;            // kernel bandwidth b / d (the default)
    sizeRatioThreshold 0.2;            // d / dx below this: (almost) no diffusion (PCM)
    diffusionSteps     1;              // minimum sub-steps: the stability limit decides
    form               conservative;
    smoothExchange     no;             // as the paper: only the voidage is diffused
}

interpolationModel %s;

forceModels       (ErgunWenYuDrag pressureGradient Archimedes virtualMass);

ErgunWenYuDragProps
{
    switchFraction         0.8;        // Ergun below, Wen-Yu above this fluid fraction
    newtonDragCoefficient  0.44;       // C_d for Re > 1000
    blendWidth             0;          // 0: sharp switch as in the paper
}
virtualMassProps
{
    coefficient            0.5;
}

diagnostics
{
    classDiameters   (%s %s);   // m; a particle belongs to the class of nearest diameter (0 = fine, 1 = coarse)
    particleDensity  %s;            // kg/m3
    profileTimes     (%s);  // s
    profileBinWidth  0.01;            // m, bins along the flow axis (against gravity)
    axisRadius       0.01;            // m, cells whose centre is this close to the pipe axis make the on-axis profile
%s}

// ************************************************************************* //
""" % (p["coupling_interval"], p["coupling_interval"], fmt(p["dem_dt_s"]), fmt(CFD_DT),
       p["coarse_d_over_dx"], p["cell_size_m"] * 1e3, p["voidage_model"],
       "sizeWeighted" if diffusion else "cellValue",
       fmt(p["fine_diameter_m"]), fmt(p["coarse_diameter_m"]), fmt(RHO_P), times,
       "    contactForceSampleInterval %d;    // sigmaColDem: |f_c| sampled every %d DEM steps (at every step the DEM takes 1.5x as long)\n"
       % (CONTACT_FORCE_SAMPLE_INTERVAL, CONTACT_FORCE_SAMPLE_INTERVAL)
       if p["dem_step_contact_force"] else
       "    demStepContactForce no;          // no sigmaColDem: about an eighth of the DEM time saved\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--u0", type=float, default=1.0, help="inlet velocity, m/s (default 1.0)")
    ap.add_argument("--fine-diameter", type=float, default=5.0, help="fine diameter, mm (default 5)")
    ap.add_argument("--voidage", choices=("centre", "diffusion"), default="diffusion")
    ap.add_argument("--ci", action="store_true", help="CI-sized run (1.5 m pipe, 1.2 s)")
    ap.add_argument("--end-time", type=float, default=None, help="override the end time, s")
    ap.add_argument("--np", type=int, default=2, help="numberOfSubdomains (default 2)")
    ap.add_argument("--no-dem-contact-force", action="store_true",
                    help="diagnostics without the DEM-step contact force (sigmaColDem), about an eighth of the DEM time")
    ap.add_argument("--case", default=HERE, help="case folder to write into (default: this script's folder)")
    ap.add_argument("--relative-lcase", action="store_true",
                    help="write lcase relative to DEM/ (only to regenerate the committed files)")
    a = ap.parse_args()
    # Above 8 m/s the Courant number of the 5e-4 s step in the 10 mm cells passes 0.4 (0.6 in
    # a bed at alpha_f 0.7).
    if not (0.1 <= a.u0 <= 8.0):
        sys.exit("setup_case.py: --u0 %g m/s is outside 0.1..8" % a.u0)
    if not (1.0 <= a.fine_diameter <= 9.0):
        sys.exit("setup_case.py: --fine-diameter %g mm is outside 1..9 (d_c = 10 mm)" % a.fine_diameter)
    if a.np < 1:
        sys.exit("setup_case.py: --np must be >= 1")
    if a.end_time is not None and a.end_time <= 0:
        sys.exit("setup_case.py: --end-time must be > 0")
    case = os.path.abspath(a.case)
    p = parameters(a)
    args_text = args_text_of(a)
    lcase = case_setup.lcase_path(case, a.relative_lcase)
    n_dec = a.np if a.np > 1 else 2
    length = p["pipe_length_m"]
    bm_header = header("pipe length %g m" % length, "dictionary", "blockMeshDict", "system")
    write(case, "case.json", json.dumps(p, indent=2) + "\n")
    write(case, "DEM/parameters.lmp", parameters_lmp(args_text, p, lcase))
    write(case, "CFD/system/blockMeshDict",
          pipe_mesh.block_mesh_dict(0.5 * PIPE_DIAMETER, length, N_SQUARE, N_RADIAL, int(round(length / DZ)),
                                    SQUARE_FRACTION, INNER_BULGE, bm_header))
    write(case, "CFD/system/runControl", run_control(args_text, p))
    write(case, "CFD/system/decomposeParDict",
          case_setup.decompose_par_dict(WRITER, n_dec, "(%d 1 1)" % n_dec,
                                        "split across the pipe: every rank holds part of each group"))
    write(case, "CFD/constant/couplingProperties", coupling_properties(args_text, p))
    write(case, "CFD/0/U", u_field(args_text, p))
    print("setup_case.py: %s run, u0 %g m/s, d_f %g mm, %s voidage; %d + %d particles; %d cells, "
          "d_c/dx %.2f; DEM dt %g s x %d = CFD dt %g s; end %g s"
          % (p["size"], a.u0, a.fine_diameter, a.voidage, p["fine_count_target"], p["coarse_count_target"],
             p["cells"], p["coarse_d_over_dx"], p["dem_dt_s"], p["coupling_interval"], CFD_DT, p["end_time_s"]))


if __name__ == "__main__":
    main()
