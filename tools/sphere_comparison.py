#!/usr/bin/python3
"""Settling sphere at d/dx = 0.5 .. 3: terminal velocity of the voidage models against
Schiller-Naumann, and the solver's wall time (issue 3, item 5).

    tools/sphere_comparison.py [--ddx 0.5 1 2 3] [--models centre divided diffusion]
                               [--markdown docs/coupled-comparison.md] [--json FILE]
                               [--keep DIR] [--prepare DIR --ddx X --models M]

Every case starts from tutorials/settlingSphere (`Allrun --prepare-only`, built once) and is
edited in a scratch folder with the helpers of tools/stress_matrix.py (set_foam_entry,
set_lmp_var, mesh, dem_init, sh):

  sphere       d = 2 mm, rho_p = 1500 kg/m3, released from rest 3 d below the outlet;
  fluid        rho_f = 1000 kg/m3, nu = 2e-6 m2/s (a water-glycerol mix): Schiller-Naumann
               v_t = 112.4 mm/s, Re = 112, relaxation time v_t / g' = 34 ms;
  box          20 d x 20 d x 24 d (40 x 40 x 48 mm), walls on the sides and the bottom, outlet on
               top. d/L = 0.05: the box is wide enough that no wall correction is applied (the
               reference is the unbounded Schiller-Naumann value); `--width 10` halves it to
               measure the solver's own wall sensitivity;
  mesh         cubic cells dx = d / (d/dx) in a core column of >= 8 d around the fall line
               (odd cell count, the sphere starts at the centre of the central cell) over the
               full height; outside the core, when the core is narrower than the box, the cells
               grow geometrically (1 <= ratio <= 1.2 per cell) towards the side walls; when no such
               far field fits, the whole width is uniform (an odd cell count, >= the asked width);
  time         deltaT 1e-3 s (Courant number v_t deltaT / dx <= 0.17 at d/dx = 3), DEM step
               1e-4 s (couplingInterval 10), end 0.28 s = 8.1 relaxation times, fall about 28 mm;
  measurement  terminal velocity = mean settling speed over t >= 0.14 s (4 relaxation times;
               95 % of v_t is reached after about 2), by tutorials/settlingSphere/postprocess.py
               (--plateau-from), which also gives the Schiller-Naumann value; the drift column is
               the change of the speed over that window (linear fit) relative to v_t.

Models: `centre` + `cellValue`, `divided` + `cellValue`, `diffusion` + `sizeWeighted` with the
diffusionProps recommended in docs/models.md for d/dx > 1 (bandwidth 1.5, conservative form,
smoothExchange yes, sizeRatioThreshold 0.2, alphaMin 0.3). `run_case()` takes any other
voidage/interpolation settings (tools/pareto.py uses it).

--prepare DIR writes one ready-to-run case (one --ddx, one --models) into DIR and stops:
then `cd DIR/CFD && cfdDemPisoFoam`, and `REPO_ROOT=<repo> /usr/bin/python3 DIR/postprocess.py
--case DIR --plateau-from 0.14` for the terminal velocity.
--markdown FILE replaces (or appends) the section between the markers
`<!-- sphere-comparison:begin -->` and `<!-- sphere-comparison:end -->` of FILE.
"""
import argparse
import importlib.util
import json
import math
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("stress_matrix", ROOT / "tools" / "stress_matrix.py")
sm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sm)
analytic = sm.analytic

PYTHON = "/usr/bin/python3"
D = 2e-3              # sphere diameter, m
RHO_P = 1500.0        # kg/m3
RHO_F = 1000.0
NU = 2e-6             # m2/s
WIDTH_D = 20.0        # box width in diameters
CORE_D = 8.0          # minimum width of the uniform core in diameters
HEIGHT_D = 24.0       # box height in diameters
RELEASE_D = 3.0       # release depth below the outlet, diameters
DT = 1e-3             # CFD step, s
END = 0.28            # s
PLATEAU_FROM = 0.14   # s
MAX_RATIO = 1.2       # largest cell-to-cell growth in the far field

DIFFUSION = {"alphaMin": 0.3, "bandwidth": 1.5, "sizeRatioThreshold": 0.2, "form": "conservative",
             "smoothExchange": "yes"}
# label -> (voidFractionModel, props dict, interpolationModel)
MODELS = {
    "centre": ("centre", {"alphaMin": 0.3}, "cellValue"),
    "divided": ("divided", {"alphaMin": 0.3}, "cellValue"),
    "diffusion": ("diffusion", DIFFUSION, "sizeWeighted"),
}
BEGIN, END_MARK = "<!-- sphere-comparison:begin -->", "<!-- sphere-comparison:end -->"


def reference():
    """Schiller-Naumann terminal velocity (m/s), its Reynolds number and relaxation time (s)."""
    mu = NU * RHO_F
    v = analytic.terminal_velocity(D, RHO_P, RHO_F, mu)
    return v, v * D / NU, analytic.relaxation_time_settling(D, RHO_P, RHO_F, mu)


def far_field(length, dx):
    """Fewest cells n (>= 1) whose sizes grow from about dx by a constant ratio r <= MAX_RATIO and
    add up to length: returns (n, r), or None when that needs r < 1 (a far field too short)."""
    n = 1
    while True:
        if n * dx > length:
            return None
        # sum_{k=1..n} dx r^k = length, solved for r by bisection (cells start one step above dx)
        lo, hi = 1.0, MAX_RATIO
        if sum(dx * hi ** k for k in range(1, n + 1)) >= length:
            for _ in range(100):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if sum(dx * mid ** k for k in range(1, n + 1)) < length else (lo, mid)
            return n, 0.5 * (lo + hi)
        n += 1


def odd_at_least(x):
    n = int(math.ceil(x - 1e-9))
    return n if n % 2 else n + 1


def geometry(ddx, width_d=WIDTH_D, core_d=CORE_D):
    """Cell counts and grading of the box for d/dx = ddx (see the module docstring)."""
    dx = D / ddx
    width = width_d * D
    n_core = odd_at_least(core_d * ddx)
    g = {"ddx": ddx, "dx": dx, "height": HEIGHT_D * D, "nz": int(round(HEIGHT_D * ddx))}
    far = None
    if n_core * dx < width - 1e-12 and odd_at_least(width_d * ddx) > n_core + 2:
        far = far_field(0.5 * (width - n_core * dx), dx)
    if far is None:
        n = odd_at_least(width_d * ddx)
        g.update(width=n * dx, n_core=n, n_far=0, ratio=1.0, nx=n)
    else:
        n_far, ratio = far
        g.update(width=width, n_core=n_core, n_far=n_far, ratio=ratio, nx=n_core + 2 * n_far)
    assert abs(g["nz"] * dx - g["height"]) < 1e-12, "height is not a whole number of cells"
    g["cells"] = g["nx"] ** 2 * g["nz"]
    g["x0"] = 0.5 * g["width"]   # the centre of the central core cell
    g["z0"] = (math.floor((g["height"] - RELEASE_D * D) / dx) + 0.5) * dx
    return g


def grading(g):
    """blockMesh grading of x (= y): uniform, or three sections (far field, core, far field)."""
    if not g["n_far"]:
        return "1"
    far_len = 0.5 * (g["width"] - g["n_core"] * g["dx"])
    expansion = g["ratio"] ** (g["n_far"] - 1)    # last cell / first cell within a section
    sec = lambda length, cells, e: f"({sm.fmt(length / g['width'])} {cells} {sm.fmt(e)})"  # noqa: E731
    return "(" + " ".join([sec(far_len, g["n_far"], 1 / expansion), sec(g["n_core"] * g["dx"], g["n_core"], 1),
                           sec(far_len, g["n_far"], expansion)]) + ")"


def build_case(case, base, ddx, width_d=WIDTH_D, dt=DT, end=END):
    """A scratch settling-sphere case at d/dx = ddx in folder case (copied from base)."""
    sm.copy_base(base, case)
    g = geometry(ddx, width_d)
    cfd = case / "CFD"
    bmd = cfd / "system" / "blockMeshDict"
    text = bmd.read_text().replace("0.024", sm.fmt(g["width"])).replace("0.304", sm.fmt(g["height"]))
    gx = grading(g)
    text, n = re.subn(r"hex \(0 1 2 3 4 5 6 7\) \(\d+ \d+ \d+\) simpleGrading \(1 1 1\)",
                      f"hex (0 1 2 3 4 5 6 7) ({g['nx']} {g['nx']} {g['nz']}) simpleGrading ({gx} {gx} 1)", text)
    assert n == 1, "unexpected blockMeshDict in the settling-sphere base"
    bmd.write_text(text)
    params = case / "DEM" / "parameters.lmp"
    for name, value in (("d", D), ("r", D / 2), ("rhop", RHO_P), ("Lx", g["width"]), ("Ly", g["width"]),
                        ("Lz", g["height"]), ("dx", g["dx"]), ("x0", g["x0"]), ("y0", g["x0"]),
                        ("z0", g["z0"]), ("dt", dt / 10), ("printEvery", 10), ("dumpEvery", 100000)):
        sm.set_lmp_var(params, name, sm.fmt(value) if isinstance(value, float) else value)
    sm.set_foam_entry(cfd / "constant" / "transportProperties", "nu", sm.fmt(NU))
    ctrl = cfd / "system" / "controlDict"
    for key, value in (("endTime", end), ("deltaT", dt), ("writeInterval", end)):
        sm.set_foam_entry(ctrl, key, sm.fmt(value))
    sm.mesh(case)
    check_core(cfd, g)
    sm.dem_init(case)
    return g


def check_core(cfd, g):
    """The mesh's smallest x spacing is dx and the release point is a cell centre (to the 8 digits
    of the points file)."""
    xs = sorted({round(float(p[0]), 12) for p in sm.read_points(cfd)})
    widths = [b - a for a, b in zip(xs, xs[1:])]
    assert len(xs) == g["nx"] + 1 and abs(min(widths) - g["dx"]) < 1e-5 * g["dx"], (len(xs), min(widths))
    below = max(x for x in xs if x < g["x0"])
    assert abs(g["x0"] - below - 0.5 * g["dx"]) < 1e-5 * g["dx"], "release point not at a cell centre"


def write_coupling(cfd, voidage, props, interpolation):
    body = " ".join(f"{k} {v};" for k, v in props.items())
    text = (sm.FOAM_HEADER % ("dictionary", "couplingProperties")
            + "// written by tools/sphere_comparison.py\n"
            "couplingInterval 10;\n"
            'demScript "../DEM/in.liggghts_run";\n'
            f"voidFractionModel {voidage};\n{voidage}Props {{ {body} }}\n"
            f"interpolationModel {interpolation};\n"
            "forceModels (ErgunWenYuDrag pressureGradient Archimedes);\n"
            "ErgunWenYuDragProps { switchFraction 0.8; newtonDragCoefficient 0.44; blendWidth 0; }\n")
    (cfd / "constant" / "couplingProperties").write_text(text)


class Base:
    """The settling-sphere tutorial prepared once (mesh + DEM restart), copied per case."""

    def __init__(self, work):
        self.work = Path(work)
        self.path = None

    def get(self):
        if self.path is None:
            self.path = sm.Bases(self.work).sphere()
        return self.path


def run_case(work, base, ddx, label, voidage, props, interpolation, width_d=WIDTH_D, dt=DT,
             end=END, timeout=900):
    """Builds, runs and measures one case; returns a dict (see measure())."""
    case = Path(work) / "cases" / label
    if case.exists():
        shutil.rmtree(case)
    case.parent.mkdir(parents=True, exist_ok=True)
    g = build_case(case, base.get(), ddx, width_d, dt, end)
    cfd = case / "CFD"
    write_coupling(cfd, voidage, props, interpolation)
    code, out, wall = sm.sh(["nice", "-n", "5", sm.SOLVER], cfd, timeout, log=cfd / "log.cfdDemPisoFoam")
    r = {"label": label, "ddx": ddx, "voidage": voidage, "interpolation": interpolation, "props": props,
         "width_d": width_d, "dt": dt, "cells": g["cells"], "wall_s": wall, "case": str(case)}
    if code != 0 or not re.search(r"^End\s*$", out, re.M):
        r.update(status="failed" if code is not None else "timeout", message=out[-1500:])
        return r
    r.update(measure(case))
    r["steps"] = len(re.findall(r"^Time = ", out, re.M))
    r["status"] = "completed"
    return r


def measure(case):
    sm.must([PYTHON, case / "postprocess.py", "--case", case, "--plateau-from", sm.fmt(PLATEAU_FROM)], case)
    s = json.loads((case / "results" / "summary.json").read_text())
    rows = [[float(x) for x in line.split()[:3]] for line in (case / "DEM" / "post" / "velocity.txt").read_text()
            .split("\n") if line.strip() and not line.startswith("#")]
    win = [(t, -vz) for t, _, vz in rows if t >= PLATEAU_FROM]
    n = len(win)
    tm = sum(t for t, _ in win) / n
    vm = sum(v for _, v in win) / n
    slope = sum((t - tm) * (v - vm) for t, v in win) / sum((t - tm) ** 2 for t, _ in win)
    v_sn = s["terminal_velocity_schiller_naumann_m_s"]
    out = {"v_t": s["terminal_velocity_measured_m_s"], "v_std": s["terminal_velocity_measured_std_m_s"],
           "v_sn": v_sn, "error": s["rel_error_vs_schiller_naumann"], "re": s["reynolds_number_measured"],
           "t95": s["time_to_95pct_s"], "fall_m": s["fall_distance_m"], "final_z_m": s["final_height_m"],
           "drift": slope * (win[-1][0] - win[0][0]) / v_sn, "execution_s": s["wall_time_s"]}
    out.update(particle_state(case))
    return out


def vtp_array(text, name):
    m = re.search(r'Name="%s"[^>]*>([^<]*)<' % re.escape(name), text)
    return [float(x) for x in m.group(1).split()]


def particle_state(case):
    """What the drag saw at the end: the fluid fraction and the fluid's vertical velocity at the
    sphere (the solver's particle VTP file of the last write time), and the terminal speed the
    drag law gives at that fluid fraction (Wen-Yu x alpha_f^-1.65, analytic.terminal_velocity)
    plus the fluid's own downward speed: the value the run should reach if nothing else acts."""
    folder = case / "CFD" / "postProcessing" / "cfdDemCoupling" / "particles"
    files = sorted(folder.glob("particles_*.vtp"), key=lambda p: float(p.stem.split("_", 1)[1]))
    if not files:
        return {}
    text = files[-1].read_text()
    alpha, uz = vtp_array(text, "fluidFraction")[0], vtp_array(text, "fluidVelocity")[2]
    return {"alpha_p": alpha, "u_fluid_z": uz, "v_drag_law": drag_law_slip(alpha) - uz}


def drag_law_slip(alpha, switch=0.8):
    """Slip speed at which ErgunWenYuDrag (docs/models.md) balances the buoyant weight at fluid
    fraction alpha: Wen-Yu above switch, Ergun (a w + b w^2 = (rho_p - rho_f) g) below."""
    if alpha >= switch:
        return analytic.terminal_velocity(D, RHO_P, RHO_F, NU * RHO_F, alpha_f=alpha)
    a = 150 * (1 - alpha) * NU * RHO_F / (alpha * D * D)
    b = 1.75 * RHO_F / D
    c = (RHO_P - RHO_F) * analytic.G
    return (-a + math.sqrt(a * a + 4 * b * c)) / (2 * b)


def replace_section(path, section):
    """Puts section between the markers in path (appended when the markers are missing; the rest
    of the file kept), with the block writer of the other tools."""
    sm.case_profile.replace_block(str(path), BEGIN, END_MARK, f"{BEGIN}\n{section.rstrip()}\n{END_MARK}")


def pct(x, spec="+.1f"):
    return "-" if x is None else format(100 * x, spec) + " %"


def table(results):
    lines = ["| d/dx | model | cells | v_t mm/s | error vs SN | drift | alpha_f at sphere | fluid u_z at sphere mm/s "
             "| drag-law v_t mm/s | Re | wall s | steps |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.get("status") != "completed":
            lines.append(f"| {r['ddx']:g} | {r['label']} | {r['cells']} | {r.get('status')} | - | - | - | - | - | - | "
                         f"{r['wall_s']:.0f} | - |")
            continue
        lines.append(f"| {r['ddx']:g} | {r['label'].split('@')[0]} | {r['cells']} | {1e3 * r['v_t']:.1f} | "
                     f"{pct(r['error'])} | {pct(r['drift'])} | {r.get('alpha_p', float('nan')):.4f} | "
                     f"{1e3 * r.get('u_fluid_z', float('nan')):.1f} | {1e3 * r.get('v_drag_law', float('nan')):.1f} | "
                     f"{r['re']:.0f} | {r['wall_s']:.0f} | {r['steps']} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ddx", nargs="+", type=float, default=[0.5, 1, 2, 3])
    ap.add_argument("--models", nargs="+", choices=sorted(MODELS), default=["centre", "divided", "diffusion"])
    ap.add_argument("--width", type=float, default=WIDTH_D, help="box width in diameters (default 20)")
    ap.add_argument("--markdown", help="file whose sphere-comparison section gets the table")
    ap.add_argument("--json", help="write the results as JSON")
    ap.add_argument("--keep", help="keep the run folders here (default: a temporary folder, removed)")
    ap.add_argument("--prepare", help="only write one ready-to-run case into this folder")
    a = ap.parse_args(argv)
    if a.prepare:
        if len(a.ddx) != 1 or len(a.models) != 1:
            sys.exit("sphere_comparison.py: --prepare needs exactly one --ddx and one --models")
        target = Path(a.prepare).resolve()
        if target.exists():
            sys.exit(f"sphere_comparison.py: {target} exists")
        with tempfile.TemporaryDirectory() as scratch:
            build_case(target, Base(scratch).get(), a.ddx[0], a.width)
        voidage, props, interp = MODELS[a.models[0]]
        write_coupling(target / "CFD", voidage, props, interp)
        print(f"prepared {target}: cd {target}/CFD && cfdDemPisoFoam; then REPO_ROOT={ROOT} {PYTHON} "
              f"{target}/postprocess.py --case {target} --plateau-from {PLATEAU_FROM:g}")
        return 0
    if not Path(sm.SOLVER).is_file():
        sys.exit(f"sphere_comparison.py: {sm.SOLVER} not built")
    work = Path(a.keep or tempfile.mkdtemp(prefix="sphere_comparison_")).resolve()
    base = Base(work)
    results, t0 = [], time.time()
    try:
        for ddx in a.ddx:
            for m in a.models:
                voidage, props, interp = MODELS[m]
                try:
                    r = run_case(work, base, ddx, f"{m}@{ddx:g}", voidage, props, interp, a.width)
                except Exception as e:  # noqa: BLE001 - a case that cannot be built is one failed row
                    r = {"label": f"{m}@{ddx:g}", "ddx": ddx, "cells": geometry(ddx, a.width)["cells"],
                         "wall_s": 0.0, "status": "setup failed", "message": repr(e)[-600:]}
                results.append(r)
                print(table([r]).split("\n")[-1] + ("\n" + r["message"] if r.get("message") else ""),
                      file=sys.stderr, flush=True)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    v_sn, re_sn, t_relax = reference()
    command = "tools/sphere_comparison.py " + " ".join(argv if argv is not None else sys.argv[1:])
    g = geometry(2.0, a.width)
    head = (f"## Settling sphere at d/dx = 0.5 .. 3\n\nMade by `{command.strip()}` on {time.strftime('%Y-%m-%d')} "
            f"({len(results)} runs in {time.time() - t0:.0f} s; 2 cores shared with other work, the solver under "
            f"`nice -n 5`: wall times are indicative). One sphere, d = {D * 1e3:g} mm, rho_p = {RHO_P:g} kg/m3, "
            f"in a fluid of rho_f = {RHO_F:g} kg/m3, nu = {NU:g} m2/s, released from rest; Schiller-Naumann "
            f"v_t = {v_sn * 1e3:.1f} mm/s (Re = {re_sn:.0f}, relaxation time {t_relax * 1e3:.0f} ms). Box "
            f"{a.width:g} d wide (d/L = {1 / a.width:.3f}: no wall correction applied) and {HEIGHT_D:g} d high, cubic "
            f"cells of dx = d/(d/dx) in a core of at least {CORE_D:g} d around the fall line, growing by <= "
            f"{MAX_RATIO:g} per cell towards the side walls outside it (at d/dx = 2: {g['nx']} x {g['nx']} x {g['nz']}"
            f" cells). deltaT {DT:g} s, {END:g} s simulated; v_t = mean settling speed over t >= {PLATEAU_FROM:g} s "
            f"(4 relaxation times); drift = change of the speed over that window (linear fit) / v_t(SN). Models: "
            f"`centre` + `cellValue`, `divided` + `cellValue`, `diffusion` + `sizeWeighted` with diffusionProps "
            f"{{ {' '.join(f'{k} {v};' for k, v in DIFFUSION.items())} }}. alpha_f and fluid u_z at sphere: what the drag used at "
            f"the end ({END:g} s, the solver's particle VTP file); drag-law v_t: the terminal slip speed that "
            f"`ErgunWenYuDrag` gives at that alpha_f (Wen-Yu alpha_f^-1.65 above 0.8, Ergun below), plus the fluid's own velocity. Wall s = the "
            f"solver process (LIGGGHTS start included); steps = CFD steps.\n\n")
    text = head + table(results) + "\n"
    print(text)
    if a.markdown:
        replace_section(a.markdown, text)
    if a.json:
        Path(a.json).write_text(json.dumps({"command": command, "results": results}, indent=1, default=str))
    return 0 if all(r.get("status") == "completed" for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
