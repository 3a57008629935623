#!/usr/bin/python3
"""Write the run-time parameter files of the settling-sphere case (called by Allrun).

    /usr/bin/python3 setup_case.py [--np N] [--case DIR] [--relative-lcase]

Rewrites, deterministically from the arguments:
    DEM/parameters.lmp            only its 'variable lcase' line: the absolute path of this
                                  repository's liggghts-case/ (so a run folder copied anywhere,
                                  at any depth, still finds the shared LIGGGHTS snippets);
                                  --relative-lcase writes the committed relative form instead
    CFD/system/decomposeParDict   numberOfSubdomains N, simple split along z (1 1 N)
The committed files are those of `setup_case.py --np 2 --relative-lcase`.
"""
import argparse
import os
import re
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


DECOMPOSE = """/*--------------------------------*- C++ -*----------------------------------*\\
  Written by tutorials/settlingSphere/setup_case.py (--np %d); edit that script, not this file.
\\*---------------------------------------------------------------------------*/
FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    location    "system";
    object      decomposeParDict;
}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

numberOfSubdomains %d;

method          simple;

simpleCoeffs
{
    n           (1 1 %d);
    delta       0.001;
}

// ************************************************************************* //
"""

LCASE_COMMENT = "# liggghts-case/ (Allrun writes its absolute path: a copied case still finds it)"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--np", type=int, default=2, help="numberOfSubdomains for decomposeParDict (default 2)")
    ap.add_argument("--case", default=HERE, help="case folder to write into (default: this script's folder)")
    ap.add_argument("--relative-lcase", action="store_true",
                    help="write lcase relative to DEM/ (only to regenerate the committed file)")
    a = ap.parse_args()
    if a.np < 1:
        sys.exit("setup_case.py: --np must be >= 1")
    case = os.path.abspath(a.case)
    root = find_repo_root(HERE)
    lcase = os.path.join(root, "liggghts-case")
    if not os.path.isfile(os.path.join(lcase, "header.lmp")):
        sys.exit("setup_case.py: %s/header.lmp not found" % lcase)
    if a.relative_lcase:
        lcase = os.path.relpath(lcase, os.path.join(case, "DEM"))

    params = os.path.join(case, "DEM", "parameters.lmp")
    with open(params) as f:
        text = f.read()
    line = "variable lcase       string %s   %s" % (lcase, LCASE_COMMENT)
    new, n = re.subn(r"^variable\s+lcase\s.*$", lambda _m: line, text, flags=re.M)
    if n != 1:
        sys.exit("setup_case.py: expected one 'variable lcase' line in %s, found %d" % (params, n))
    with open(params, "w") as f:
        f.write(new)
    print("setup_case.py: wrote DEM/parameters.lmp (lcase %s)" % lcase)

    n_dec = a.np if a.np > 1 else 2
    with open(os.path.join(case, "CFD", "system", "decomposeParDict"), "w") as f:
        f.write(DECOMPOSE % (n_dec, n_dec, n_dec))
    print("setup_case.py: wrote CFD/system/decomposeParDict (%d subdomains)" % n_dec)


if __name__ == "__main__":
    main()
