#!/usr/bin/python3
"""Write the parameter-dependent files of the fluidised-bed case (called by Allrun).

    /usr/bin/python3 setup_case.py [--diameter MM] [--short] [--np N] [--case DIR] [--relative-lcase]

Writes, deterministically from the arguments (the committed versions are those of the default
call, d = 2 mm, full run, np 2 in decomposeParDict, with --relative-lcase; without it, i.e. in
every Allrun run, DEM/parameters.lmp names liggghts-case/ by its absolute path, so a run folder
copied elsewhere still finds it):
    DEM/parameters.lmp            LIGGGHTS variables included by both DEM scripts
    CFD/system/blockMeshDict      5-block O-grid of the pipe
    CFD/system/runControl         endTime / writeInterval, included by controlDict
    CFD/system/decomposeParDict   numberOfSubdomains N (simple, split along x)
    CFD/0/U                       inlet velocity ramp (uniformFixedValue, table)
"""
import argparse
import functools
import importlib.util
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
import analytic  # noqa: E402
import case_setup  # noqa: E402
import pipe_mesh  # noqa: E402

# ---------------------------------------------------------------- fixed case data (SI) ----
PIPE_DIAMETER = 0.0276
PIPE_HEIGHT = 0.055
BED_HEIGHT = 0.015
RHO_P = 2000.0
N_SQUARE = 4          # cells along each side of the central square (and per arc block, tangential)
N_RADIAL = 2          # cells from the square to the wall  -> 2 + 4 + 2 = 8 cells across
N_Z = 16              # cells along the pipe                -> dz = 3.44 mm
SQUARE_FRACTION = 0.45 # half-side of the central square / R
INNER_BULGE = 1.08     # inner square edges are arcs through (bulge * a) on the axes (1 = straight)
DEM_DT = 1.0e-5
COUPLING_INTERVAL = 10
EPS_GUESS = 0.45       # voidage assumed to size the insertion (random loose packing + wall effect)
OVERFILL = 1.25        # insert 25 % more than needed, then cut the bed at BED_HEIGHT
WRITER = "tutorials/fluidisedBed/setup_case.py"   # named in the banner of every dictionary
header = functools.partial(case_setup.foam_header, WRITER)   # header(args_text, cls, obj, location)
write = case_setup.write_case_file                           # write(case, rel, text)
fmt = pipe_mesh.fmt


def block_mesh_dict(args_text):
    """The shared O-grid (../common/pipe_mesh.py) with this case's sizes. They are read at call time:
    tools/stress_matrix.py sets N_SQUARE, N_RADIAL, N_Z and PIPE_HEIGHT on this module, then calls it.
    The comment block keeps this case's wording (H) and %g numbers."""
    return pipe_mesh.block_mesh_dict(0.5 * PIPE_DIAMETER, PIPE_HEIGHT, N_SQUARE, N_RADIAL, N_Z, SQUARE_FRACTION,
                                     INNER_BULGE, header(args_text, "dictionary", "blockMeshDict", "system"),
                                     length_label="H =", comment_number=lambda x: "%g" % x)


def u_end_for(d):
    """Final inlet (superficial) velocity: well past u_mf by both estimates."""
    return max(2.5 * analytic.u_mf_wen_yu(d, RHO_P), 1.8 * analytic.u_mf_ergun(EPS_GUESS, d, RHO_P))


def u_field(args_text, d, t_ramp):
    u_end = u_end_for(d)
    return header(args_text, "volVectorField", "U", "0") + """
// Interstitial fluid velocity. At the inlet (fluid fraction 1) it equals the superficial velocity.
// Inlet ramp: U_z from 0 to %s m/s over %g s, held constant afterwards:
// the larger of 2.5 x u_mf Wen-Yu (%s m/s) and 1.8 x u_mf Ergun at voidage %g (%s m/s).

dimensions      [0 1 -1 0 0 0 0];

internalField   uniform (0 0 0);

boundaryField
{
    inlet
    {
        type            uniformFixedValue;
        uniformValue    table
        (
            (0      (0 0 0))
            (%-6s (0 0 %s))
        );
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
""" % (fmt(u_end), t_ramp, fmt(2.5 * analytic.u_mf_wen_yu(d, RHO_P)), EPS_GUESS,
       fmt(analytic.u_mf_ergun(EPS_GUESS, d, RHO_P)), fmt(t_ramp), fmt(u_end))


def run_control(args_text, t_end, write_interval):
    return header(args_text, "dictionary", "runControl", "system") + """
// Included by controlDict.
endTime         %s;
writeInterval   %s;

// ************************************************************************* //
""" % (fmt(t_end), fmt(write_interval))


def parameters_lmp(args_text, d, lcase):
    R = 0.5 * PIPE_DIAMETER
    vp = math.pi * d ** 3 / 6.0
    n_insert = int(round(OVERFILL * (1.0 - EPS_GUESS) * math.pi * R * R * BED_HEIGHT / vp))
    dump_every = int(round(0.05 / DEM_DT))
    return """# DEM/parameters.lmp -- written by ../setup_case.py (%s); edit that script, not this file.
# Included first by in.liggghts_init and in.liggghts_run. SI units.
variable d           equal %s        # particle diameter, m
variable r           equal %s        # particle radius, m
variable rhop        equal %s        # particle density, kg/m3
variable R           equal %s        # pipe radius, m
variable Hpipe       equal %s        # pipe height (lid of the DEM domain), m
variable Hbed        equal %s        # bed is cut at this height (particle centres above are deleted), m
variable youngs      equal 5e6           # Young's modulus, Pa (soft, for dt = 1e-5 s)
variable poisson     equal 0.45
variable restitution equal 0.3
variable friction    equal 0.5
variable skin        equal %s        # neighbour skin, m (d/4)
variable dt          equal %s        # DEM time step, s (x couplingInterval %d = CFD deltaT)
variable nInsert     equal %d        # inserted: %g x the count of a %g m bed at voidage %g
variable dumpEvery   equal %d        # DEM steps between dumps (0.05 s)
variable vSettled    equal 1e-3          # settled when the rms particle speed is below this, m/s
variable lcase       string %s   # liggghts-case/ (Allrun writes its absolute path: a copied case still finds it)
""" % (args_text, fmt(d), fmt(0.5 * d), fmt(RHO_P), fmt(R), fmt(PIPE_HEIGHT), fmt(BED_HEIGHT),
       fmt(0.25 * d), fmt(DEM_DT), COUPLING_INTERVAL, n_insert, OVERFILL, BED_HEIGHT, EPS_GUESS,
       dump_every, lcase)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--diameter", type=float, default=2.0, help="particle diameter in mm (default 2)")
    ap.add_argument("--short", action="store_true", help="short run: ramp over 0.6 s instead of 2 s")
    ap.add_argument("--np", type=int, default=2, help="numberOfSubdomains for decomposeParDict (default 2)")
    ap.add_argument("--case", default=HERE, help="case folder to write into (default: this script's folder)")
    ap.add_argument("--relative-lcase", action="store_true",
                    help="write lcase relative to DEM/ (only to regenerate the committed file; runs use the "
                         "absolute path of this repository's liggghts-case/, so a copied case still finds it)")
    a = ap.parse_args()
    if not (0.2 <= a.diameter <= 6.0):
        sys.exit("setup_case.py: --diameter %g mm is outside 0.2..6 mm" % a.diameter)
    if a.np < 1:
        sys.exit("setup_case.py: --np must be >= 1")
    case = os.path.abspath(a.case)
    d = a.diameter * 1e-3
    t_end = 0.6 if a.short else 2.0
    n_dec = a.np if a.np > 1 else 2
    args_text = "--diameter %g%s" % (a.diameter, " --short" if a.short else "")
    lcase = case_setup.lcase_path(case, a.relative_lcase)
    write(case, "DEM/parameters.lmp", parameters_lmp(args_text, d, lcase))
    write(case, "CFD/system/blockMeshDict", block_mesh_dict("no parameters"))
    write(case, "CFD/system/runControl", run_control("--short" if a.short else "no --short", t_end, 0.1))
    write(case, "CFD/system/decomposeParDict", case_setup.decompose_par_dict(WRITER, n_dec, "(%d 1 1)" % n_dec))
    write(case, "CFD/0/U", u_field(args_text, d, t_end))


if __name__ == "__main__":
    main()
