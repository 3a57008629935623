#!/usr/bin/python3
"""Coupled comparison of the voidage models on the paper's fluidised bed (issue 3, item 5).

    tools/compare_voidage.py [--diameters 2 3 4] [--out docs/coupled-comparison.md]

For each particle diameter (d/dx = 0.57, 0.86, 1.14 against the tutorial mesh's mean cell size,
3.5 mm, the V^(1/3) the solver's case check reports) and each
model (centre + cellValue, divided + cellValue, diffusion + sizeWeighted + smoothExchange) it
runs tutorials/fluidisedBed (--short) in a temporary folder and tabulates the plateau error
against the bed's buoyant weight, the mean deviation from Ergun below u_mf, the u_mf error
against the Ergun/bed-weight intersection, and the solver's wall time.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import case_profile  # noqa: E402

BEGIN, END = "<!-- bed-comparison:begin -->", "<!-- bed-comparison:end -->"
SOLVER = os.path.join(ROOT, "build", "bin", "cfdDemPisoFoam")
MODELS = {
    "centre": ("centre", "", "cellValue"),
    "divided": ("divided", "dividedProps { alphaMin 0.3; }", "cellValue"),
    "diffusion": ("diffusion",
                  "diffusionProps { alphaMin 0.3; bandwidth 1.5; form conservative; smoothExchange yes; }",
                  "sizeWeighted"),
}


def env():
    e = dict(os.environ, REPO_ROOT=ROOT, WM_PROJECT_DIR=os.environ.get("WM_PROJECT_DIR", "/usr/share/openfoam"))
    e["PATH"] = os.path.dirname(SOLVER) + ":" + e["PATH"]
    return e


def run_case(folder, diameter, model):
    allrun = os.path.join(ROOT, "tutorials", "fluidisedBed", "Allrun")
    subprocess.run(["bash", allrun, "--run-dir", folder, "--diameter", str(diameter), "--short",
                    "--prepare-only"], check=True, env=env(), stdout=subprocess.DEVNULL)
    props = os.path.join(folder, "CFD", "constant", "couplingProperties")
    text = open(props).read()
    name, extra, interpolation = MODELS[model]
    text = re.sub(r"^voidFractionModel\s+\w+;", f"voidFractionModel {name};\n{extra}", text, flags=re.M)
    text = re.sub(r"^interpolationModel\s+\w+;", f"interpolationModel {interpolation};", text, flags=re.M)
    open(props, "w").write(text)
    cfd = os.path.join(folder, "CFD")
    start = time.time()
    with open(os.path.join(cfd, "log.cfdDemPisoFoam"), "w") as log:
        subprocess.run([SOLVER], cwd=cfd, check=True, env=env(), stdout=log, stderr=subprocess.STDOUT)
    wall = time.time() - start
    subprocess.run(["/usr/bin/python3", "postprocess.py"], cwd=folder, check=True, env=env(),
                   stdout=subprocess.DEVNULL)
    summary = json.load(open(os.path.join(folder, "results", "summary.json")))
    return summary, wall


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--diameters", nargs="+", type=float, default=[2, 3, 4])
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "coupled-comparison.md"))
    args = parser.parse_args()
    lines = ["| d mm | d/dx | model | plateau error | Ergun deviation below u_mf | u_mf error | solver wall s | pass |",
             "|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as scratch:
        for d in args.diameters:
            for model in MODELS:
                s, wall = run_case(os.path.join(scratch, f"d{d:g}-{model}"), d, model)
                p = s["pass"]
                dx = 0.0035  # mean V^(1/3) of the tutorial mesh (tutorials/fluidisedBed/README.md)
                row = (f"| {d:g} | {d * 1e-3 / dx:.2f} | {model} | {100 * p['plateau_rel_error']:.1f} % | "
                       f"{100 * p['ergun_rel_error']:.1f} % | {100 * p['umf_rel_error']:.1f} % | {wall:.0f} | "
                       f"{'yes' if p['all'] else 'no'} |")
                print(row, flush=True)
                lines.append(row)
    block = (f"{BEGIN}\nMade by `tools/compare_voidage.py --diameters "
             f"{' '.join(f'{d:g}' for d in args.diameters)}` on {time.strftime('%Y-%m-%d')} (2 cores, "
             "shared with other work: wall times are indicative). The tutorial `fluidisedBed` with "
             "`--short` (inlet ramp 0 -> 40 mm/s over 0.6 s); errors against the bed's buoyant weight "
             "per area, Ergun at the bed's voidage, and the Ergun/bed-weight intersection (acceptance "
             "of the d = 2 mm case: 5 %, 10 %, 15 %).\n\n" + "\n".join(lines) + f"\n{END}")
    # Only the table's block is replaced: the hand-written findings and the settling-sphere
    # section (tools/sphere_comparison.py) of the same file stay.
    if os.path.isfile(args.out):
        case_profile.replace_block(args.out, BEGIN, END, block)
    else:
        with open(args.out, "w") as f:
            f.write("# Voidage models in the coupled fluidised bed\n\n" + block + "\n")


if __name__ == "__main__":
    main()
