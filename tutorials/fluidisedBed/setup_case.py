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
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def find_repo_root(start):
    env = os.environ.get("REPO_ROOT")
    if env:
        return os.path.abspath(env)
    d = start
    while d != os.path.dirname(d):
        if os.path.isdir(os.path.join(d, "liggghts-case")) and os.path.isdir(os.path.join(d, "tutorials")):
            return d
        d = os.path.dirname(d)
    sys.exit("setup_case.py: cannot find the repository root (a folder holding liggghts-case/ and "
             "tutorials/); set REPO_ROOT")


ROOT = find_repo_root(HERE)
sys.path.insert(0, os.path.join(ROOT, "tutorials", "common"))
import analytic  # noqa: E402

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
HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  Written by tutorials/fluidisedBed/setup_case.py ({args}); edit that script, not this file.
\\*---------------------------------------------------------------------------*/
FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    {loc}object      {obj};
}}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //
"""


def header(args_text, cls, obj, loc=None):
    loc_line = ('location    "%s";\n    ' % loc) if loc else ""
    return HEADER.format(args=args_text, cls=cls, obj=obj, loc=loc_line)


def fmt(x):
    return ("%.9g" % x).replace("e-0", "e-")


def block_mesh_dict(args_text):
    R = 0.5 * PIPE_DIAMETER
    n_theta = 4 * N_SQUARE
    # Area-preserving polygon: the wall is n_theta flat faces; put their vertices on a circle of
    # radius Rv so the mesh cross-section equals pi R^2 (the DEM cylinder's), not 2.5 % less.
    Rv = R * math.sqrt(2.0 * math.pi / (n_theta * math.sin(2.0 * math.pi / n_theta)))
    a = SQUARE_FRACTION * R
    c = Rv / math.sqrt(2.0)
    corners = [(a, a), (-a, a), (-a, -a), (a, -a)]
    outer = [(c, c), (-c, c), (-c, -c), (c, -c)]
    pts = []
    for z in (0.0, PIPE_HEIGHT):
        for (x, y) in corners + outer:
            pts.append((x, y, z))
    nc = "(%d %d %d)" % (N_SQUARE, N_SQUARE, N_Z)
    nr = "(%d %d %d)" % (N_RADIAL, N_SQUARE, N_Z)
    blocks = [
        ((2, 3, 0, 1), nc, "centre"),
        ((3, 7, 4, 0), nr, "east"),
        ((0, 4, 5, 1), nr, "north"),
        ((1, 5, 6, 2), nr, "west"),
        ((2, 6, 7, 3), nr, "south"),
    ]
    lines = [header(args_text, "dictionary", "blockMeshDict", "system")]
    lines.append("// Vertical pipe D = %g m, H = %g m, z up from the inlet at z = 0.\n" % (PIPE_DIAMETER, PIPE_HEIGHT))
    lines.append("// O-grid: central square (half-side %g m) + four arc blocks; %d cells across,\n" % (a, 2 * N_RADIAL + N_SQUARE))
    lines.append("// %d around, %d along z. Wall vertices on radius %s m (area-preserving %d-gon\n" % (n_theta, N_Z, fmt(Rv), n_theta))
    lines.append("// for R = %g m).\n\nscale 1;\n\nvertices\n(\n" % R)
    for i, p in enumerate(pts):
        lines.append("    (%s %s %s)  // %d\n" % (fmt(p[0]), fmt(p[1]), fmt(p[2]), i))
    lines.append(");\n\nblocks\n(\n")
    for (v, n, name) in blocks:
        hexv = list(v) + [i + 8 for i in v]
        lines.append("    hex (%s) %s simpleGrading (1 1 1)  // %s\n" % (" ".join(str(i) for i in hexv), n, name))
    lines.append(");\n\nedges\n(\n")
    # outer arcs (through the point on the axis between two corners), bottom and top layer
    mids_outer = [(0.0, Rv), (-Rv, 0.0), (0.0, -Rv), (Rv, 0.0)]
    pairs = [(4, 5), (5, 6), (6, 7), (7, 4)]
    for layer, z in ((0, 0.0), (8, PIPE_HEIGHT)):
        for (i, j), (mx, my) in zip(pairs, mids_outer):
            lines.append("    arc %d %d (%s %s %s)\n" % (i + layer, j + layer, fmt(mx), fmt(my), fmt(z)))
    if INNER_BULGE != 1.0:
        b = INNER_BULGE * a
        mids_inner = [(0.0, b), (-b, 0.0), (0.0, -b), (b, 0.0)]
        pairs_in = [(0, 1), (1, 2), (2, 3), (3, 0)]
        for layer, z in ((0, 0.0), (8, PIPE_HEIGHT)):
            for (i, j), (mx, my) in zip(pairs_in, mids_inner):
                lines.append("    arc %d %d (%s %s %s)\n" % (i + layer, j + layer, fmt(mx), fmt(my), fmt(z)))
    lines.append(");\n\n")

    def face(v, which):
        h = list(v) + [i + 8 for i in v]
        idx = {"zmin": (0, 3, 2, 1), "zmax": (4, 5, 6, 7), "x1max": (1, 2, 6, 5)}[which]
        return "(%s)" % " ".join(str(h[k]) for k in idx)

    lines.append("boundary\n(\n")
    for name, typ, which, blks in (("inlet", "patch", "zmin", blocks), ("outlet", "patch", "zmax", blocks),
                                   ("wall", "wall", "x1max", blocks[1:])):
        lines.append("    %s\n    {\n        type %s;\n        faces\n        (\n" % (name, typ))
        for (v, _, bname) in blks:
            lines.append("            %s  // %s\n" % (face(v, which), bname))
        lines.append("        );\n    }\n")
    lines.append(");\n\nmergePatchPairs\n(\n);\n\n"
                 "// ************************************************************************* //\n")
    return "".join(lines)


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


def decompose_par_dict(args_text, n):
    return header(args_text, "dictionary", "decomposeParDict", "system") + """
numberOfSubdomains %d;

method          simple;

simpleCoeffs
{
    n           (%d 1 1);
    delta       0.001;
}

// ************************************************************************* //
""" % (n, n)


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


def write(case, rel, text):
    path = os.path.join(case, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)
    print("setup_case.py: wrote %s" % rel)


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
    lcase = os.path.join(ROOT, "liggghts-case")
    if a.relative_lcase:
        lcase = os.path.relpath(lcase, os.path.join(case, "DEM"))
    write(case, "DEM/parameters.lmp", parameters_lmp(args_text, d, lcase))
    write(case, "CFD/system/blockMeshDict", block_mesh_dict("no parameters"))
    write(case, "CFD/system/runControl", run_control("--short" if a.short else "no --short", t_end, 0.1))
    write(case, "CFD/system/decomposeParDict", decompose_par_dict("--np %d" % n_dec, n_dec))
    write(case, "CFD/0/U", u_field(args_text, d, t_end))


if __name__ == "__main__":
    main()
