#!/usr/bin/python3
"""Whole-case wall-time profiles per coupling step (issue 5, item 2): the settling sphere, the
fluidised bed (--short) and the CI-sized binary pipe (--ci, shortened), each with `centre`
(+ cellValue) and `diffusion` (+ sizeWeighted, the model reference's recommended settings),
serial and on 2 ranks.

    /usr/bin/python3 tools/profile_cases.py [--only sphere,bed,binary] [--np 1 2]
                                            [--binary-end-time 0.3] [--keep DIR]
                                            [--update docs/performance.md]

Each case runs its tutorial's Allrun in a scratch folder (--prepare-only, then the voidage
model set in CFD/constant/couplingProperties, then the copy's Allrun; the binary tutorial
takes --voidage itself). The rows are tools/case_profile.py's, one per run, plus the share of
the coupling layer; --update replaces the block between the profile markers of the given file.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import case_profile  # noqa: E402

DIFFUSION = ("voidFractionModel diffusion;\n"
             "diffusionProps { alphaMin 0.3; bandwidth 1.5; sizeRatioThreshold 0.2; "
             "form conservative; smoothExchange yes; }")
BEGIN, END = "<!-- case-profiles:begin -->", "<!-- case-profiles:end -->"


def env():
    e = dict(os.environ, REPO_ROOT=ROOT)
    e.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    e.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return e


def sh(args, log, check=True):
    with open(log, "w") as out:
        return subprocess.run(args, check=check, env=env(), stdout=out, stderr=subprocess.STDOUT)


def set_voidage(folder, model, diffusion=DIFFUSION, interpolation="sizeWeighted"):
    """`model`'s voidage in the prepared case `folder` (`centre`: the tutorial's own settings);
    `diffusion` the voidage entries and `interpolation` the interpolation model of `diffusion`."""
    if model == "centre":
        return
    props = os.path.join(folder, "CFD", "constant", "couplingProperties")
    text = open(props).read()
    text = re.sub(r"^voidFractionModel\s+\w+;", diffusion, text, flags=re.M)
    text = re.sub(r"^interpolationModel\s+\w+;", f"interpolationModel {interpolation};", text,
                  flags=re.M)
    open(props, "w").write(text)


def run(case, model, np, folder, binary_end, **voidage):
    """Runs tutorial `case` with `model` on `np` ranks in `folder`; `voidage` goes to
    `set_voidage` (the bed and the sphere)."""
    extra = ["--np", str(np)]
    if case == "binary":
        allrun = os.path.join(ROOT, "tutorials", "binarySegregation", "Allrun")
        # --ci asserts its qualitative findings, which a shortened run cannot meet: only the
        # solver's completion matters here.
        sh(["bash", allrun, "--ci", "--end-time", str(binary_end), "--voidage", model,
            "--run-dir", folder] + extra, folder + ".log", check=False)
        solver_log = open(os.path.join(folder, "CFD", "log.cfdDemPisoFoam")).read()
        if "\nEnd" not in solver_log:
            sys.exit(f"profile_cases.py: the solver did not finish in {folder} (see {folder}.log)")
        return
    tutorial = {"sphere": "settlingSphere", "bed": "fluidisedBed"}[case]
    flags = ["--short"] if case == "bed" else []
    sh(["bash", os.path.join(ROOT, "tutorials", tutorial, "Allrun"), "--run-dir", folder,
        "--prepare-only"] + flags + extra, folder + ".prepare.log")
    set_voidage(folder, model, **voidage)
    sh(["bash", os.path.join(folder, "Allrun")] + flags + extra, folder + ".log")


def profile_row(cfd, label):
    data = case_profile.rows(cfd)[10:]
    mean = case_profile.stage_means(data)
    if mean["models"] is None:
        sys.exit(f"profile_cases.py: {cfd}: the coupling log has no wallInterpolate/wallExchange/"
                 "wallDiagnostics columns (a solver build older than the profile split)")
    cells = [mean[k] for k in ("wallDEM", "wallLocate", "wallVoidage", "wallInterpolate", "models",
                               "wallExchange", "wallDiagnostics", "wallFluid", "total")]
    return (f"| {label} | {int(data[-1]['nParticles'])} | {len(data)} | "
            + " | ".join(f"{c:.3f}" for c in cells) + f" | {100 * mean['layer'] / mean['total']:.1f} % |")

HEADER = ("| case | particles | steps | DEM | locate | voidage | interpolation | force models | "
          "exchange | diagnostics + push | fluid | total | coupling layer |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def case_arguments(description, cases, block, extra=None):
    """The options of the case-running tools (`--only`, `--binary-end-time`, `--keep`, `--update`,
    plus `extra(parser)`'s) and the scratch folder: `--keep`'s, else a new temporary one."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--only", default=cases)
    parser.add_argument("--binary-end-time", type=float, default=0.3)
    parser.add_argument("--keep", help="keep the run folders here")
    parser.add_argument("--update", help=f"Markdown file whose {block} block to replace")
    if extra:
        extra(parser)
    args = parser.parse_args()
    scratch = args.keep or tempfile.mkdtemp(prefix=block.replace(" ", "_") + "_")
    os.makedirs(scratch, exist_ok=True)
    return args, scratch


def main():
    args, scratch = case_arguments(
        __doc__.split("\n")[0], "sphere,bed,binary", "profile",
        lambda p: p.add_argument("--np", nargs="+", type=int, default=[1, 2]))
    names = {"sphere": "settlingSphere", "bed": "fluidisedBed --short",
             "binary": f"binarySegregation --ci, {args.binary_end_time:g} s"}
    rows = []
    start = time.time()
    for case in args.only.split(","):
        for model in ("centre", "diffusion"):
            for np in args.np:
                folder = os.path.join(scratch, f"{case}-{model}-np{np}")
                run(case, model, np, folder, args.binary_end_time)
                label = f"{names[case]}, {model}, {'serial' if np == 1 else f'{np} ranks'}"
                rows.append(profile_row(os.path.join(folder, "CFD"), label))
                print(rows[-1], flush=True)
    command = "tools/profile_cases.py " + " ".join(sys.argv[1:])
    block = (f"{BEGIN}\nMade by `{command.strip()}` on {time.strftime('%Y-%m-%d %H:%M')} "
             f"({time.time() - start:.0f} s, 2 cores; every time is the mean over the steps after "
             f"the first 10, in ms per coupling step).\n\n{HEADER}\n" + "\n".join(rows) + f"\n{END}")
    print("\n" + block)
    if args.update:
        case_profile.replace_block(args.update, BEGIN, END, block)


if __name__ == "__main__":
    main()
