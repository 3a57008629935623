#!/usr/bin/python3
"""A-priori voidage accuracy on OpenFOAM meshes, through the bridge (issue 3).

    tools/voidage_accuracy_openfoam.py [--full] [--work DIR] [--out DIR] [--no-parallel] [--reuse]

1. `cargo run --release -p accuracy -- --quick --sweeps 30 --write-packing WORK/packings` makes
   the Rust tool's packings (and its own results for them, WORK/rust/voidage-accuracy.csv).
2. For each packing of solid fraction 0.1/0.3/0.5 and d/h 0.5/1/2/3 it makes three OpenFOAM
   cases with blockMesh: `uniform` (the Rust box mesh, n^3 cubes), `graded` (the same box and
   cell count with simpleGrading: non-cubic cells of varying size) and `pipe` (an O-grid pipe
   section inscribed in the cube, with the spheres whose centres are inside it: non-orthogonal
   cells, curved wall), and runs build/bin/voidageAccuracyFoam on each (the solver's
   voidFractionModel classes through the cxx bridge).
3. Cross-check: the uniform-box numbers against the Rust tool's for the same packing.
4. The reference's own precision: one case with 16, 32 and 64 quadrature points per diameter.
5. One pipe case again on 2 ranks (decomposePar, mpirun -np 2 -parallel) against serial.
6. Writes OUT/voidage-accuracy-openfoam.{md,csv} (default OUT = docs).

About 11 minutes on the shared 2-core machine with the --quick packing sizes (at most 20^3 cells); --full uses the Rust tool's
full-size packings (30^3 cells, 60 000 particles: slower). --reuse keeps WORK and only redoes
what is missing (the report from finished runs in seconds).
"""
import argparse
import csv
import datetime
import importlib.util
import math
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The stress matrix's run environment (build/bin on PATH, WM_PROJECT_DIR, MPI as root).
_spec = importlib.util.spec_from_file_location("stress_matrix", ROOT / "tools" / "stress_matrix.py")
sm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sm)
UTILITY = ROOT / "build" / "bin" / "voidageAccuracyFoam"
PHIS = (0.1, 0.3, 0.5)
RATIOS = (0.5, 1.0, 2.0, 3.0)
# Graded mesh: cell size ratio last/first along x, y, z (blockMesh simpleGrading). Cells then
# span about 0.45 h ... 1.8 h (h = L/n) with aspect ratios up to about 4.
GRADING = (4.0, 0.25, 2.0)
PARALLEL_CASE = ("pipe", 0.3, 2.0)
# Reference precision: this case again with finer quadrature grids (points per diameter).
CONVERGENCE_CASE = ("uniform", 0.3, 2.0)
CONVERGENCE_POINTS = (16, 32, 64)
# Bandwidth sensitivity (default diffusion otherwise) where the default peaks highest.
BANDWIDTH_CASE = (0.5, 1.0)
BANDWIDTHS = (1.5, 2.0, 2.5)
MESHES = ("uniform", "graded", "pipe")

# The utility's configurations: default settings (alphaMin 0.01 as in the Rust tool, so that
# hardly anything clips). diffusion is the OpenFOAM default (form conservative), as is the Rust
# tool's default row; diffusionPaper matches the Rust tool's "diffusion paper b=1.5 N=1" rows,
# made for solid fraction >= 0.3 and d/h >= 1 (the cross-check leaves out packings without one).
CONFIGURATIONS = """\
    centre         { voidFractionModel centre;    centreProps    { alphaMin 0.01; } }
    divided        { voidFractionModel divided;   dividedProps   { alphaMin 0.01; } }
    diffusion      { voidFractionModel diffusion; diffusionProps { alphaMin 0.01; } }
    diffusionPaper { voidFractionModel diffusion; diffusionProps { alphaMin 0.01; form paper; } }
"""
RUST_NAMES = {
    "centre": "centre",
    "divided": "divided",
    "diffusionPaper": "diffusion paper b=1.5 N=1",
    "diffusion": "diffusion conservative b=1.5 N=1",
}
METRICS = ("max_solid", "max_solid_interior", "rms_exact", "rms_filtered", "rms_nominal",
           "rms_exact_nominal")

HEADER = """\
FoamFile
{{
    version 2.0;
    format ascii;
    class dictionary;
    object {name};
}}
"""


class Agreement:
    """Largest absolute difference per metric between two paths, and where."""

    def __init__(self):
        self.pairs = 0
        self.worst = {m: (0.0, "") for m in METRICS}

    def add(self, row, ref, where):
        self.pairs += 1
        for m in METRICS:
            d = difference(row[m], ref[m])
            if d >= self.worst[m][0]:
                self.worst[m] = (d, where)


def run(cmd, cwd, log=None):
    """Runs a command (niced: the machine is shared), raising with the output's tail on failure."""
    proc = subprocess.run(["nice", *map(str, cmd)], cwd=cwd, env=sm.environment(),
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          errors="replace")
    if log:
        Path(log).write_text(proc.stdout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed in {cwd}:\n{proc.stdout[-3000:]}")
    return proc.stdout


def packing_header(path):
    """The `# key value` lines of a packing file (written by the accuracy crate)."""
    head = {}
    with open(path) as f:
        for line in f:
            if not line.startswith("#"):
                break
            key, _, value = line[1:].strip().partition(" ")
            if key in ("phi_target", "ratio", "phi", "cells_per_side", "cell_edge", "seed",
                       "acceptance"):
                head[key] = float(value)
    return head


def centres_on_faces(path, h):
    """Particles whose centre lies on a cell face of the uniform box (to 1e-9 h): the Rust box
    formula puts them in the upper cell, the OpenFOAM search in either."""
    count = 0
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            xyz = [float(v) / h for v in line.split()[:3]]
            count += any(abs(v - round(v)) < 1e-9 for v in xyz)
    return count


def lattice_order(path, length):
    """Largest S(k)/N = |sum_j exp(i k x_j)|^2 / N^2 over the axis-aligned wave vectors
    k = 2 pi m / L (m = 1 ... 60): 1 for a perfect set of lattice planes, about 1/N for a random
    (liquid-like) packing. Tells whether a "random" packing is still its FCC start."""
    x = np.loadtxt(path, comments="#", ndmin=2)[:, :3]
    k = 2 * np.pi * np.arange(1, 61) / length
    phase = np.exp(1j * x[:, :, None] * k[None, None, :])
    return float(np.max(np.abs(phase.sum(axis=0)) ** 2) / len(x) ** 2)


def substep_tie(ratio, bandwidth=1.5):
    """True if the diffusion's explicit sub-step count sits exactly on an integer on cubic cells:
    tau / dt = (b d)^2/4 / (0.9 h^2/6), so the round-off of the OpenFOAM geometry (V, |S_f|,
    |d_PN| a few ulps off h^3, h^2, h) decides between two counts."""
    steps = (bandwidth * ratio) ** 2 / 4 / (0.9 / 6)
    return abs(steps - round(steps)) < 1e-9


def box_mesh(n, h, grading):
    """blockMeshDict body: the cube [0, n h]^3 in n^3 hexahedra (simpleGrading as given)."""
    length = n * h
    return (
        "scale 1;\nvertices\n(\n"
        + "".join(f"    ({x} {y} {z})\n" for z in (0, length) for y in (0, length)
                  for x in ((0, length) if y == 0 else (length, 0)))
        + f");\nblocks\n(\n    hex (0 1 2 3 4 5 6 7) ({n} {n} {n}) simpleGrading "
        f"({grading[0]} {grading[1]} {grading[2]})\n);\n"
        "boundary\n(\n    walls\n    {\n        type wall;\n        faces\n        (\n"
        "            (0 4 7 3) (1 2 6 5) (0 1 5 4) (3 7 6 2) (0 3 2 1) (4 5 6 7)\n"
        "        );\n    }\n);\n")


def pipe_mesh(n, h):
    """blockMeshDict body: the pipe of diameter and length L = n h inscribed in the packing's
    cube (axis z), as an O-grid: a central block of about 0.6 n x 0.6 n cells whose sides bulge
    slightly, four blocks out to the wall, n cells along z. Cells are non-orthogonal and skewed
    near the block corners, and the wall is curved."""
    length, radius = n * h, 0.5 * n * h
    c, a, w = 0.5 * length, 0.55 * radius, radius / math.sqrt(2)
    k = max(2, round(0.6 * n))
    m = max(1, round(0.5 * (n - k)))
    corners = [(a, a), (-a, a), (-a, -a), (a, -a), (w, w), (-w, w), (-w, -w), (w, -w)]
    vertices = [(c + x, c + y, z) for z in (0, length) for x, y in corners]
    blocks = [((2, 3, 0, 1), (k, k)), ((3, 7, 4, 0), (m, k)), ((0, 4, 5, 1), (m, k)),
              ((1, 5, 6, 2), (m, k)), ((2, 6, 7, 3), (m, k))]
    # Arc midpoints: the wall on the radius, the inner square's sides bulging to 1.08 a.
    arcs = [(4, 5, (0, radius)), (5, 6, (-radius, 0)), (6, 7, (0, -radius)), (7, 4, (radius, 0)),
            (0, 1, (0, 1.08 * a)), (1, 2, (-1.08 * a, 0)), (2, 3, (0, -1.08 * a)),
            (3, 0, (1.08 * a, 0))]
    text = "scale 1;\nvertices\n(\n" + "".join(f"    ({x!r} {y!r} {z!r})\n" for x, y, z in vertices)
    text += ");\nblocks\n(\n"
    for (p0, p1, p2, p3), (nx, ny) in blocks:
        text += (f"    hex ({p0} {p1} {p2} {p3} {p0 + 8} {p1 + 8} {p2 + 8} {p3 + 8}) "
                 f"({nx} {ny} {n}) simpleGrading (1 1 1)\n")
    text += ");\nedges\n(\n"
    for z, off in ((0, 0), (length, 8)):
        for p0, p1, (x, y) in arcs:
            text += f"    arc {p0 + off} {p1 + off} ({c + x!r} {c + y!r} {z!r})\n"
    text += ");\nboundary\n(\n"
    ends = [(2, 1, 0, 3), (3, 0, 4, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6)]
    text += "    bottom\n    {\n        type patch;\n        faces\n        (\n"
    text += "".join(f"            ({' '.join(map(str, f))})\n" for f in ends)
    text += "        );\n    }\n    top\n    {\n        type patch;\n        faces\n        (\n"
    text += "".join(f"            ({' '.join(str(v + 8) for v in reversed(f))})\n" for f in ends)
    text += "        );\n    }\n    wall\n    {\n        type wall;\n        faces\n        (\n"
    text += "".join(f"            ({p0} {p1} {p1 + 8} {p0 + 8})\n" for p0, p1 in
                    ((7, 4), (4, 5), (5, 6), (6, 7)))
    text += "        );\n    }\n);\n"
    return text


def pipe_packing(packing, out, n, h):
    """The spheres of the cube packing whose centres lie inside the pipe (pipe_mesh)."""
    c, radius = 0.5 * n * h, 0.5 * n * h
    kept = []
    with open(packing) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            x, y = map(float, line.split()[:2])
            if (x - c) ** 2 + (y - c) ** 2 < radius ** 2:
                kept.append(line)
    Path(out).write_text(f"# spheres of {Path(packing).name} inside the pipe of diameter {2 * radius}"
                         " m, axis z\n" + "".join(kept))
    return len(kept)


def write_case(case, packing, n, h, mesh="uniform", configurations=CONFIGURATIONS,
               extra="", reference_cell_size=None, repeats=5):
    """An OpenFOAM case on the packing's cube (mesh: uniform | graded | pipe) and the
    utility's dictionary."""
    system = Path(case) / "system"
    system.mkdir(parents=True, exist_ok=True)
    (Path(case) / "constant").mkdir(exist_ok=True)
    if mesh == "pipe":
        inside = Path(case) / "constant" / "packing.dat"
        pipe_packing(packing, inside, n, h)
        # The interior of the pipe is packed at the cube's fraction; the default (particle
        # volume / mesh volume) would count the spheres cut by the wall in full.
        extra += f"nominalSolidFraction {packing_header(packing)['phi']!r};\n"
        packing = inside
    blocks = pipe_mesh(n, h) if mesh == "pipe" else box_mesh(
        n, h, GRADING if mesh == "graded" else (1.0, 1.0, 1.0))
    files = {
        "controlDict": "application voidageAccuracyFoam;\nstartFrom startTime;\nstartTime 0;\n"
                       "stopAt endTime;\nendTime 1;\ndeltaT 1;\nwriteControl timeStep;\n"
                       "writeInterval 1;\nwriteFormat ascii;\nwritePrecision 17;\n",
        "fvSchemes": "ddtSchemes { default Euler; }\ngradSchemes { default Gauss linear; }\n"
                     "divSchemes { default none; }\nlaplacianSchemes { default Gauss linear corrected; }\n"
                     "interpolationSchemes { default linear; }\nsnGradSchemes { default corrected; }\n",
        "fvSolution": "",
        "decomposeParDict": "numberOfSubdomains 2;\nmethod simple;\n"
                            "simpleCoeffs { n (2 1 1); delta 0.001; }\n",
        "blockMeshDict": blocks,
        "voidageAccuracyDict": (
            f"packingFile \"{Path(packing).resolve()}\";\nrepeats {repeats};\n"
            + (f"referenceCellSize {reference_cell_size!r};\n" if reference_cell_size else "")
            + extra + f"configurations\n{{\n{configurations}}}\n"),
    }
    for name, body in files.items():
        (system / name).write_text(HEADER.format(name=name) + body)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def run_utility(case, parallel=False, reuse=False):
    """blockMesh (+ decomposePar) and the utility; returns the utility's rows by configuration."""
    results = Path(case) / "postProcessing" / "voidageAccuracy" / "results.csv"
    if reuse and results.is_file():
        return {r["configuration"]: r for r in read_csv(results)}
    run(["blockMesh"], case, Path(case) / "log.blockMesh")
    if parallel:
        run(["decomposePar", "-force"], case, Path(case) / "log.decomposePar")
        run(["mpirun", "-np", "2", UTILITY, "-parallel"], case, Path(case) / "log.parallel")
    else:
        run([UTILITY], case, Path(case) / "log.voidageAccuracyFoam")
    return {r["configuration"]: r for r in read_csv(results)}


def number(x):
    """A CSV value as a float: an interior peak may be "clipped" (reached 1 - alphaMin: inf)."""
    return math.inf if x == "clipped" else float(x)


def difference(a, b):
    """|a - b| of two CSV values; two clipped peaks agree, a clipped and a finite one do not."""
    return 0.0 if a == b == "clipped" else abs(number(a) - number(b))


def rel(a, b):
    return 0.0 if a == b == "clipped" else difference(a, b) / max(abs(number(b)), 1e-300)


def fmt_peak(x):
    """An interior peak as the utility's Markdown writes it ("> 0.990": clipped at alphaMin 0.01)."""
    return "> 0.990" if x == "clipped" else fmt(x)


def fmt(x):
    x = float(x)
    if x == 0:
        return "0"
    if abs(x) < 1e-3 or abs(x) >= 1e4:
        return f"{x:.1e}"
    return f"{x:.3f}"


def machine():
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.node()}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--full", action="store_true", help="the Rust tool's full-size packings")
    ap.add_argument("--work", default=str(ROOT / "runs" / "voidage-accuracy-openfoam"))
    ap.add_argument("--out", default=str(ROOT / "docs"))
    ap.add_argument("--no-parallel", action="store_true")
    ap.add_argument("--reuse", action="store_true",
                    help="keep WORK and redo only what is missing (e.g. the report)")
    args = ap.parse_args()
    if not UTILITY.is_file():
        sys.exit(f"{UTILITY} not found: build with make -C openfoam-models")
    started = time.time()
    work = Path(args.work)
    if not args.reuse:
        shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True, exist_ok=True)

    print("Rust tool: packings and its own results ...", flush=True)
    # 30 final Monte Carlo sweeps (the full run's) also for the quick sizes: the packings are
    # then made as in the full run, only smaller.
    rust_args = ["--no-plot", *([] if args.full else ["--quick", "--sweeps", "30"]),
                 "--out", work / "rust", "--write-packing", work / "packings"]
    if not (args.reuse and (work / "rust" / "voidage-accuracy.csv").is_file()):
        run(["cargo", "run", "--release", "-q", "-p", "accuracy", "--", *rust_args], ROOT,
            work / "log.accuracy")
    rust = {(float(r["phi"]), float(r["ratio"]), r["model"]): r
            for r in read_csv(work / "rust" / "voidage-accuracy.csv")}

    rows, packings = [], {}
    for phi in PHIS:
        for ratio in RATIOS:
            packing = work / "packings" / f"packing-phi{phi}-ratio{ratio:g}.dat"
            head = packing_header(packing)
            n, h = int(head["cells_per_side"]), head["cell_edge"]
            packings[(phi, ratio)] = {"faces": centres_on_faces(packing, h),
                                      "order": lattice_order(packing, n * h), **head}
            for mesh in MESHES:
                case = work / "cases" / f"{mesh}-phi{phi}-ratio{ratio:g}"
                # On the box the reference uses the Rust tool's h, so both sample the same points.
                if not (args.reuse and case.is_dir()):
                    write_case(case, packing, n, h, mesh,
                               reference_cell_size=h if mesh == "uniform" else None)
                t0 = time.time()
                result = run_utility(case, reuse=args.reuse)
                print(f"{mesh} phi {phi} d/h {ratio:g}: {result['centre']['cells']} cells, "
                      f"{result['centre']['particles']} particles, {time.time() - t0:.1f} s",
                      flush=True)
                for r in result.values():
                    rows.append({"mesh": mesh, "phi": phi, "ratio": ratio, "h": h, **r})

    cross = cross_check(rows, rust, packings)
    convergence = reference_convergence(work, packings, args.reuse)
    bandwidths = bandwidth_sensitivity(work, packings, args.reuse)
    parallel = None if args.no_parallel else two_ranks(work, rows, args.reuse)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fields = ["mesh", "phi", "ratio", "h"] + [k for k in rows[0] if k not in ("mesh", "phi", "ratio", "h")]
    with open(out / "voidage-accuracy-openfoam.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    command = "tools/voidage_accuracy_openfoam.py" + (" --full" if args.full else "")
    # The time of the runs themselves, kept for a report redone with --reuse.
    seconds_file = work / "seconds"
    if args.reuse and seconds_file.is_file():
        seconds = float(seconds_file.read_text())
    else:
        seconds = time.time() - started
        seconds_file.write_text(f"{seconds:.1f}\n")
    rust_command = "cargo run --release -p accuracy -- " + " ".join(
        "DIR" if str(a).startswith(str(work)) else str(a) for a in rust_args)
    write_report(out / "voidage-accuracy-openfoam.md", rows, packings, cross, convergence,
                 bandwidths, parallel, command, rust_command, seconds)
    print(f"wrote {out / 'voidage-accuracy-openfoam.md'} and .csv ({time.time() - started:.0f} s)")


def cross_check(rows, rust, packings):
    """The uniform-box rows against the Rust tool's, apart for the pairs with a tie."""
    cross = {"all": Agreement(), "untied": Agreement(), "ties": []}
    for r in rows:
        ref = rust.get((r["phi"], r["ratio"], RUST_NAMES[r["configuration"]]))
        if r["mesh"] != "uniform" or ref is None:
            continue
        on_faces = packings[(r["phi"], r["ratio"])]["faces"]
        where = f"{r['configuration']}, phi {r['phi']}, d/h {r['ratio']:g}"
        cross["all"].add(r, ref, where)
        if on_faces > 0 or (r["model"] == "diffusion" and substep_tie(r["ratio"])):
            cross["ties"].append((where, on_faces))
        else:
            cross["untied"].add(r, ref, where)
    return cross


def reference_convergence(work, packings, reuse):
    """The convergence case with finer reference grids: {points per diameter: rows}."""
    mesh, phi, ratio = CONVERGENCE_CASE
    packing = work / "packings" / f"packing-phi{phi}-ratio{ratio:g}.dat"
    n, h = int(packings[(phi, ratio)]["cells_per_side"]), packings[(phi, ratio)]["cell_edge"]
    results = {}
    for points in CONVERGENCE_POINTS:
        case = work / "cases" / f"{mesh}-phi{phi}-ratio{ratio:g}-reference{points}"
        if not (reuse and case.is_dir()):
            write_case(case, packing, n, h, mesh, reference_cell_size=h, repeats=1,
                       extra=f"referencePointsPerDiameter {points};\n")
        results[points] = run_utility(case, reuse=reuse)
        print(f"reference with {points} points per diameter: done", flush=True)
    return results


def bandwidth_sensitivity(work, packings, reuse):
    """BANDWIDTH_CASE on every mesh with the default diffusion at BANDWIDTHS: {mesh: rows}."""
    phi, ratio = BANDWIDTH_CASE
    packing = work / "packings" / f"packing-phi{phi}-ratio{ratio:g}.dat"
    n, h = int(packings[(phi, ratio)]["cells_per_side"]), packings[(phi, ratio)]["cell_edge"]
    configurations = "".join(
        f"    b{b:g} {{ voidFractionModel diffusion; diffusionProps {{ alphaMin 0.01; "
        f"bandwidth {b}; }} }}\n" for b in BANDWIDTHS)
    results = {}
    for mesh in MESHES:
        case = work / "cases" / f"{mesh}-phi{phi}-ratio{ratio:g}-bandwidth"
        if not (reuse and case.is_dir()):
            write_case(case, packing, n, h, mesh, configurations=configurations, repeats=3,
                       reference_cell_size=h if mesh == "uniform" else None)
        results[mesh] = run_utility(case, reuse=reuse)
    print("bandwidths: done", flush=True)
    return results


def two_ranks(work, rows, reuse):
    """The parallel case on 2 ranks against its serial rows."""
    mesh, phi, ratio = PARALLEL_CASE
    serial_case = work / "cases" / f"{mesh}-phi{phi}-ratio{ratio:g}"
    case = work / "cases" / f"{mesh}-phi{phi}-ratio{ratio:g}-np2"
    if not (reuse and case.is_dir()):
        shutil.rmtree(case, ignore_errors=True)
        shutil.copytree(serial_case, case, ignore=shutil.ignore_patterns("postProcessing"))
    par = run_utility(case, parallel=True, reuse=reuse)
    serial = {r["configuration"]: r for r in rows if (r["mesh"], r["phi"], r["ratio"]) == PARALLEL_CASE}
    result = []
    for name, p in par.items():
        s = serial[name]
        result.append({
            "configuration": name,
            "conservation": float(p["conservation"]),
            "worst": max(rel(p[m], s[m]) for m in METRICS),
            "same_counts": all(p[k] == s[k] for k in ("particles", "interior_cells", "clipped_cells")),
            "time_us": float(p["time_us"]), "serial_us": float(s["time_us"]),
        })
    print("2 ranks:", result, flush=True)
    return result


def find(rows, mesh, phi, ratio, name):
    for r in rows:
        if (r["mesh"], r["phi"], r["ratio"], r["configuration"]) == (mesh, phi, ratio, name):
            return r
    return None


def value(rows, mesh, phi, ratio, name, metric):
    r = find(rows, mesh, phi, ratio, name)
    return number(r[metric]) if r else float("nan")


MESH_TEXT = {
    "uniform": "the blockMesh box identical to the Rust box mesh (n^3 cubes of edge h)",
    "graded": "the same box and cell count with simpleGrading ({} {} {}): non-cubic cells "
              "(aspect ratio up to about 4) from about 0.45 h to 1.8 h, so the Rust tool's box "
              "formulas do not apply",
    "pipe": "an O-grid pipe section of diameter and length L = n h inscribed in the cube "
            "(central block of 0.6 n x 0.6 n cells, four blocks to the curved wall, n cells "
            "along the axis; non-orthogonality up to 21 degrees, skewness 0.9), with the "
            "spheres whose centres lie in the pipe; the ends are patches, the wall a wall; "
            "nominal = the cube packing's fraction",
}


def write_report(path, rows, packings, cross, convergence, bandwidths, parallel, command,
                 rust_command, seconds):
    meshes_text = "; ".join(f"`{m}`, {MESH_TEXT[m].format(*GRADING)}" for m in MESHES)
    lines = [
        "# Voidage accuracy on OpenFOAM meshes, through the bridge",
        "",
        f"Made by `{command}` on {machine()}, "
        f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, {seconds:.0f} s "
        f"(packings and the Rust tool's numbers for them: `{rust_command}`). Do not edit: rerun "
        "the command (`--reuse` redoes only the report).",
        "",
        "## Method",
        "",
        "`build/bin/voidageAccuracyFoam` (source `openfoam-models/utilities/voidageAccuracyFoam`) "
        "reads the case's polyMesh, a packing file and `system/voidageAccuracyDict`, whose "
        "`configurations` are entries like `constant/couplingProperties` (`voidFractionModel` and "
        "its `<model>Props`). Each is selected with `voidFractionModel::New`, exactly as the "
        "solver does: the C++ model classes, calling the Rust library through cxx, fed the "
        "particles as the solver's `particleSlots` with host cells from the mesh octree. It "
        "times `compute` (best of 5 calls after one untimed first call; divided then reuses "
        "last call's satellite cells, as in a run). The reference is computed in the utility "
        "itself, independently of the models: a regular grid over each sphere's bounding cube "
        "(m^3 points, m = max(16, ceil(8 d/h_min)), the rule of `accuracy/src/reference.rs`), "
        "the points inside the sphere located in the mesh (cell-octree candidates, face-plane "
        "test), counted per cell and scaled so that each sphere deposits its volume exactly; "
        "points outside the mesh are dropped before that scaling, so the reference conserves "
        "what the models conserve. *Filtered exact* is that reference passed through the model's "
        "own `smoothExchange` hook: for diffusion its Gamma, tau and operator of that step (the "
        "utility switches smoothExchange on for this; it does not change the voidage); centre "
        "and divided do not smooth, so for them it is the reference. RMS values are over the "
        "interior cells, whose vertices are all at least max(d, V^(1/3)) from the boundary "
        "(the Rust tool's test on a box). *max alpha_p* is the largest cell solid fraction "
        "before bounding (alphaMin 0.01); *max alpha_p interior* the same over the interior "
        "cells, for centre and divided summed in the utility from the models' definitions (the "
        "volume in the host cell; V_p/29 in the cell of each satellite point), so not clipped, "
        "and for diffusion read from the bounded field (> 0.990: clipped; the Rust tool's "
        "column); *conservation* |sum V_c alpha_p,c + clipped - "
        "particle volume| / particle volume. *diffusion* is the OpenFOAM default (form "
        "conservative, bandwidth 1.5, diffusionSteps 1), *diffusionPaper* form paper (the Rust "
        "tool's `paper` rows). d/h is against the mean cell size h = L/n.",
        "",
        f"Meshes: {meshes_text}.",
        "",
        "Packings (the Rust tool's, `--write-packing`), as solid fraction / d/h: Monte Carlo "
        "acceptance, centres exactly on a face of the uniform mesh, lattice order S (largest "
        "|sum exp(i k x)|^2 / N^2 over axis-aligned k = 2 pi m / L: 1 for perfect lattice "
        "planes, about 5/N for a random packing of N spheres): "
        + "; ".join(f"{phi} / {ratio:g}: {p.get('acceptance', float('nan')):.2f}, {p['faces']}, "
                    f"S {p['order']:.2g}" for (phi, ratio), p in packings.items()) + ".",
        "",
        "## Cross-check: uniform box, OpenFOAM path against the Rust tool",
        "",
        f"Same packings, {cross['all'].pairs} (packing, model) pairs. Largest absolute "
        f"difference, over the {cross['untied'].pairs} pairs without a tie (below) and over all:",
        "",
        "| metric | pairs without a tie | where | all pairs | where |",
        "|---|---|---|---|---|",
    ]
    for m in METRICS:
        (du, wu), (da, wa) = cross["untied"].worst[m], cross["all"].worst[m]
        lines.append(f"| {m} | {du:.1e} | {wu} | {da:.1e} | {wa} |")
    tied = sorted({w.split(", ", 1)[1] + f" ({n} centres on faces)" for w, n in cross["ties"] if n})
    lines += [
        "",
        "Without a tie the two paths agree to round-off: the reference, the interior cells "
        "and the models (the reference differs only for spheres cut by a wall, which the Rust "
        "tool wraps periodically, and those touch no interior cell). Two kinds of tie make the "
        "rest differ, both legitimate: (1) particle centres (or divided's satellite points) "
        "exactly on a cell face, which the Rust box formula puts in the upper cell and the "
        "OpenFOAM search in either (in these packings: " + ("; ".join(tied) or "none") + "). (2) At d/h = 2 the diffusion's explicit "
        "sub-step count tau/dt_stable = (1.5 d)^2/4 / (0.9 h^2/6) is exactly 15 on cubic "
        "cells; the OpenFOAM geometry (V, |S_f|, |d_PN| a few ulps off) makes it 16 "
        "(`diffusionSteps 15` and `16` give the same field there), and one sub-step more moves "
        "max alpha_p by up to 1e-3. *RMS vs filtered exact* of diffusion also differs more "
        "than round-off at large d/h: the kernel (standard deviation 1.06 d) carries the "
        "reference of the wall cells, where the two definitions differ, into the interior.",
        "",
    ]
    lines += convergence_section(convergence)
    if parallel:
        mesh, phi, ratio = PARALLEL_CASE
        lines += [
            f"## Two ranks ({mesh}, solid fraction {phi}, d/h {ratio:g}; decomposePar simple "
            "2 x 1 x 1, `mpirun -np 2 voidageAccuracyFoam -parallel`)",
            "",
            "| configuration | conservation | largest relative difference to serial (all metrics) "
            "| same particle, interior and clipped counts | wall us/call, 2 ranks | serial |",
            "|---|---|---|---|---|---|",
        ]
        for p in parallel:
            lines.append(f"| {p['configuration']} | {p['conservation']:.1e} | {p['worst']:.1e} "
                         f"| {'yes' if p['same_counts'] else 'NO'} | {p['time_us']:.0f} "
                         f"| {p['serial_us']:.0f} |")
        lines.append("")
    lines += ["## Findings", "", *findings(rows, packings, bandwidths), ""]
    phi, ratio = BANDWIDTH_CASE
    lines += [
        f"## Bandwidth of the default diffusion (solid fraction {phi}, d/h {ratio:g})",
        "",
        "| mesh | bandwidth | max alpha_p | RMS vs filtered exact | RMS vs nominal | wall us/call |",
        "|---|---|---|---|---|---|",
    ]
    for mesh, result in bandwidths.items():
        for name, r in result.items():
            lines.append(f"| {mesh} | {name[1:]} | {fmt(r['max_solid'])} | {fmt(r['rms_filtered'])} "
                         f"| {fmt(r['rms_nominal'])} | {float(r['time_us']):.0f} |")
    lines.append("")
    for mesh in MESHES:
        lines += [
            f"## {mesh.capitalize()} mesh: all packings",
            "",
            "| solid fraction | d/h | cells | particles | model | max alpha_p "
            "| max alpha_p interior | conservation "
            "| RMS vs exact | RMS vs filtered exact | RMS vs nominal | RMS exact vs nominal "
            "| wall us/call | first call us |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if r["mesh"] == mesh:
                lines.append(
                    f"| {r['phi']} | {r['ratio']:g} | {r['cells']} | {r['particles']} "
                    f"| {r['configuration']} | {fmt(r['max_solid'])} "
                    f"| {fmt_peak(r['max_solid_interior'])} | {fmt(r['conservation'])} "
                    f"| {fmt(r['rms_exact'])} | {fmt(r['rms_filtered'])} | {fmt(r['rms_nominal'])} "
                    f"| {fmt(r['rms_exact_nominal'])} | {float(r['time_us']):.0f} "
                    f"| {float(r['first_call_us']):.0f} |")
        lines.append("")
    Path(path).write_text("\n".join(lines))


def convergence_section(convergence):
    mesh, phi, ratio = CONVERGENCE_CASE
    points = sorted(convergence)
    lines = [
        f"## Precision of the reference ({mesh}, solid fraction {phi}, d/h {ratio:g})",
        "",
        "The same case with finer quadrature grids (points per diameter; 16 is the rule used "
        "everywhere else at this d/h). The reference's own error shows as the change of the "
        "RMS values:",
        "",
        "| configuration | " + " | ".join(f"RMS vs exact, {p}" for p in points)
        + " | " + " | ".join(f"RMS vs filtered exact, {p}" for p in points) + " |",
        "|---|" + "---|" * (2 * len(points)),
    ]
    for name in convergence[points[0]]:
        lines.append(f"| {name} | "
                     + " | ".join(fmt(convergence[p][name]["rms_exact"]) for p in points) + " | "
                     + " | ".join(fmt(convergence[p][name]["rms_filtered"]) for p in points) + " |")
    first = convergence[points[0]]["centre"]
    lines += [
        f"| (exact vs nominal) | "
        + " | ".join(fmt(convergence[p]["centre"]["rms_exact_nominal"]) for p in points)
        + " |" + " |" * len(points),
        "",
        f"The nominal solid fraction is {float(first['nominal']):.4f}.",
        "",
    ]
    return lines


def findings(rows, packings, bandwidths):
    out = []
    worst = max(packings.items(), key=lambda kv: kv[1]["order"])
    (wphi, wratio), wp = worst

    def count(p):
        return p["phi"] * p["cells_per_side"] ** 3 / (math.pi / 6 * p["ratio"] ** 3)

    ns = max(p["order"] * count(p) for p in packings.values())
    # A crystal keeps S of order 1 (a set of lattice planes); a random packing about 5/N.
    if wp["order"] < 0.3:
        out.append(
            f"- the packings are amorphous: lattice order S at most {wp['order']:.3f} "
            f"(solid fraction {wphi}, d/h {wratio:g}, {count(wp):.0f} spheres), N S at most "
            f"{ns:.0f} (a random packing: about 5; a crystal: N)")
    else:
        out.append(
            f"- NOT all packings are amorphous: lattice order S up to {wp['order']:.2f} "
            f"(solid fraction {wphi}, d/h {wratio:g}); those numbers are for crystals")
    phi, ratio = BANDWIDTH_CASE
    for mesh, result in bandwidths.items():
        peaks = ", ".join(f"{name[1:]}: {float(r['max_solid']):.3f}" for name, r in result.items())
        out.append(f"- {mesh}, solid fraction {phi}, d/h {ratio:g}, max alpha_p of the default "
                   f"diffusion by bandwidth: {peaks}")
    for mesh in MESHES:
        worst = max((value(rows, mesh, 0.5, q, "diffusion", "max_solid"), q) for q in (1.0, 2.0, 3.0))
        centre = min(value(rows, mesh, 0.5, q, "centre", "max_solid") for q in (1.0, 2.0, 3.0))
        divided = max(value(rows, mesh, 0.5, q, "divided", "max_solid") for q in (1.0, 2.0, 3.0))
        inner = [value(rows, mesh, 0.5, q, "divided", "max_solid_interior") for q in (1.0, 2.0, 3.0)]
        out.append(
            f"- {mesh}, solid fraction 0.5, d/h 1-3: diffusion (default) max alpha_p at most "
            f"{worst[0]:.3f} (d/h {worst[1]:g}; <= 0.74: {'yes' if worst[0] <= 0.74 else 'NO'}); "
            f"centre at least {centre:.2f}, divided up to {divided:.2f} over all cells and "
            f"{' / '.join(f'{x:.2f}' for x in inner)} over the interior cells at d/h 1 / 2 / 3 "
            "(the all-cell peak comes from particles cut by the boundary, whose satellite points "
            "outside go to the host cell)")
        ratios = []
        for phi in PHIS:
            d = value(rows, mesh, phi, 2.0, "diffusion", "rms_nominal")
            c = value(rows, mesh, phi, 2.0, "centre", "rms_nominal")
            ratios.append(f"{phi}: {d:.3f} vs {c:.3f}")
        out.append(f"- {mesh}, d/h 2, RMS deviation from nominal, diffusion vs centre, by solid "
                   f"fraction: " + "; ".join(ratios))
        filt = max(value(rows, mesh, phi, q, "diffusion", "rms_filtered") for phi in PHIS
                   for q in (1.0, 2.0, 3.0))
        out.append(f"- {mesh}, d/h 1-3: diffusion's RMS deviation from its own filtered "
                   f"reference at most {filt:.3f} (what remains is the PCM start's aliasing, "
                   "not the smoothing)")
    worst = max(float(r["conservation"]) for r in rows)
    out.append(f"- volume conservation, every row: worst relative error {worst:.1e} "
               f"(<= 1e-12: {'yes' if worst <= 1e-12 else 'NO'})")
    return out


if __name__ == "__main__":
    main()
