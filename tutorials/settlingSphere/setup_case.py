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
import importlib.util
import os
import pathlib
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# The modules the tutorials share are in tutorials/common of the repository: REPO_ROOT's if it is set
# (Allrun exports it, so that a run folder copied out of the repository finds them), else the nearest
# one above this script (Python imports a module from the first folder on sys.path that holds it).
REPO_CANDIDATES = ([os.path.abspath(os.environ["REPO_ROOT"])] if os.environ.get("REPO_ROOT")
                   else [HERE, *map(str, pathlib.Path(HERE).parents)])
sys.path[:0] = [os.path.join(d, "tutorials", "common") for d in REPO_CANDIDATES]

WRITER = "tutorials/settlingSphere/setup_case.py"   # named in the banner of decomposeParDict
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
    # Imported only now, so that --help and the argument checks above work without a repository.
    if importlib.util.find_spec("case_setup") is None:
        sys.exit("setup_case.py: cannot find the repository root (a folder holding liggghts-case/ and "
                 "tutorials/); set REPO_ROOT")
    import case_setup

    if not os.path.isfile(os.path.join(case_setup.LIGGGHTS_CASE, "header.lmp")):
        sys.exit("setup_case.py: %s/header.lmp not found" % case_setup.LIGGGHTS_CASE)
    lcase = case_setup.lcase_path(case, a.relative_lcase)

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
        f.write(case_setup.decompose_par_dict(WRITER, n_dec, "(1 1 %d)" % n_dec))
    print("setup_case.py: wrote CFD/system/decomposeParDict (%d subdomains)" % n_dec)


if __name__ == "__main__":
    main()
