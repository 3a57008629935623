#!/usr/bin/python3
"""Readers of a case's input files, shared by the tutorials' postprocess.py scripts.

    read_lmp_variables(path) -> {name: float}   the 'variable NAME equal NUMBER' lines of a LIGGGHTS
                                                 script (DEM/parameters.lmp)
    read_foam_scalar(path, key) -> float         'key [dims] value;' or 'key value;' of an OpenFOAM
                                                 dictionary (CFD/constant/transportProperties)
"""
import re


def read_lmp_variables(path):
    out = {}
    with open(path) as f:
        for line in f:
            m = re.match(r"\s*variable\s+(\w+)\s+equal\s+([-+0-9.eE]+)", line)
            if m:
                out[m.group(1)] = float(m.group(2))
    return out


def read_foam_scalar(path, key):
    """Value of 'key [dims] value;' or 'key value;' in an OpenFOAM dictionary."""
    with open(path) as f:
        text = re.sub(r"//.*", "", f.read())
    m = re.search(r"^\s*%s\s+(?:\w+\s+)?(?:\[[^\]]*\]\s*)?([-+0-9.eE]+)\s*;" % re.escape(key), text, re.M)
    if not m:
        raise ValueError("no '%s' in %s" % (key, path))
    return float(m.group(1))
