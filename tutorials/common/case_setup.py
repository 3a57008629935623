#!/usr/bin/python3
"""What the tutorials' setup_case.py scripts share: the banner of the OpenFOAM dictionaries they
write, decomposeParDict, writing a case file, and the path of liggghts-case/.

    foam_header(writer, args_text, cls, obj, location=None) -> str
    decompose_par_dict(writer, n, split, split_comment="") -> str
    write_case_file(case, rel, text)
    lcase_path(case, relative) -> str
    REPO_ROOT, LIGGGHTS_CASE      the repository this module is in, and its liggghts-case/

writer is the script named in the banner ("tutorials/<case>/setup_case.py"), args_text the
arguments the dictionary depends on; both go into its first comment line.
"""
import os

# This file is <repository>/tutorials/common/case_setup.py. A setup_case.py imports it from the
# repository it works for (REPO_ROOT, else the nearest one above the script), so this is that one.
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LIGGGHTS_CASE = os.path.join(REPO_ROOT, "liggghts-case")

FOAM_HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  Written by {writer} ({args}); edit that script, not this file.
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


def foam_header(writer, args_text, cls, obj, location=None):
    loc_line = ('location    "%s";\n    ' % location) if location else ""
    return FOAM_HEADER.format(writer=writer, args=args_text, cls=cls, obj=obj, loc=loc_line)


def decompose_par_dict(writer, n, split, split_comment=""):
    """system/decomposeParDict: n subdomains, method simple; split is simpleCoeffs' n, e.g. "(2 1 1)"."""
    comment = "       // " + split_comment if split_comment else ""
    return foam_header(writer, "--np %d" % n, "dictionary", "decomposeParDict", "system") + """
numberOfSubdomains %d;

method          simple;

simpleCoeffs
{
    n           %s;%s
    delta       0.001;
}

// ************************************************************************* //
""" % (n, split, comment)


def write_case_file(case, rel, text):
    """Writes text to case/rel (making its folder) and says so, as setup_case.py."""
    path = os.path.join(case, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)
    print("setup_case.py: wrote %s" % rel)


def lcase_path(case, relative):
    """liggghts-case/ as DEM/parameters.lmp names it: by its absolute path (every Allrun run, so a
    run folder copied elsewhere still finds it) or, for the committed files (--relative-lcase),
    relative to the case's DEM/ folder, where LIGGGHTS runs."""
    if relative:
        return os.path.relpath(LIGGGHTS_CASE, os.path.join(case, "DEM"))
    return LIGGGHTS_CASE
