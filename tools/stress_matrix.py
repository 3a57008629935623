#!/usr/bin/python3
"""Stress-test matrix of the coupled solver cfdDemPisoFoam (issue 6, item 1).

    tools/stress_matrix.py [--ci] [--only NAME[,NAME...]] [--list] [--keep DIR]
                           [--json FILE] [--markdown FILE] [--timeout S]

Builds every case in a temporary folder from the tutorials (settlingSphere for the one-particle
cases, fluidisedBed for the beds), edits the scratch copy (couplingProperties, controlDict or
runControl, blockMeshDict, 0/U, the DEM parameters and run script), runs cfdDemPisoFoam
(serial, or decomposePar + mpirun -np 2 ... -parallel) and prints a Markdown table:

  case, voidage model, completed (yes / refused up front with the message / crashed / timeout),
  min and max fluid fraction (coupling log, every step), max particle speed (a LIGGGHTS
  `compute reduce max` of the per-atom speed added to the scratch run script, every CFD step),
  NaN/Inf count (written fields, coupling log, DEM probe), volume conservation error
  (coupling log: max over steps of |fieldSolidVolume + clippedVolume - solidVolume| / solidVolume;
  fields: the same from the written voidfraction and cell volumes, 17 digits, at the write times),
  momentum balance (max momentumBalanceError), wall time, and notes.

--ci runs the CI subset (about 2-3 minutes on 2 cores); --only runs the named cases (a name
ending in * is a prefix); --list prints the case names. --keep DIR keeps the run folders in DIR
(default: a temporary folder that is removed). --json writes the results; --markdown FILE writes
the table between FILE's stress-matrix markers, keeping the text around them (docs/robustness.md).
Exit code: 0 when every case passes its invariants, 1 otherwise.

Invariants (column "ok"): completed, or refused before the first step with a FOAM FATAL message;
no NaN/Inf; volume error within the tolerance of its measurement (VOLUME_TOL_CSV for the
12-digit coupling log, volume_tol_fields() for the 17-digit fields); every fluid fraction in
[alphaMin, 1]; plus the case's own expectation (for instance: the particle stays in the domain).

Uses /usr/bin/python3 with the standard library and numpy only.
"""
import argparse
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOLVER = ROOT / "build" / "bin" / "cfdDemPisoFoam"
TUTORIALS = ROOT / "tutorials"
sys.path.insert(0, str(TUTORIALS / "common"))
import analytic  # noqa: E402
sys.path.insert(0, str(ROOT / "tools"))
import case_profile  # noqa: E402

ALPHA_MIN = 0.3
# The coupling log prints 12 significant digits: each of the three volumes carries a relative
# rounding error up to 5e-12, so |a + b - c| / c is resolved to about 1.5e-11.
VOLUME_TOL_CSV = 2e-11
# Relative rounding of one 12-significant-digit value of the coupling log.
LOG_DIGITS_RELATIVE = 5e-12
EPS = np.finfo(float).eps


def volume_tol_fields(occupied_volume, solid_volume):
    """Tolerance of the field-based volume check: 1e-12, plus the round-off of storing a cell's
    solid volume as alpha_f (one ulp of alpha_f ~ 1 per occupied cell: 2 eps V_c summed over the
    cells with alpha_f < 1, relative to the particle volume). A single 0.4 mm sphere in an 8 mm
    cell (d/dx = 0.05) cannot be resolved better than about 3e-12 this way."""
    return 1e-12 + 2 * EPS * occupied_volume / max(solid_volume, 1e-300)


# ----------------------------------------------------------------------------- running ----
def environment():
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    env["PATH"] = f"{SOLVER.parent}:{env['PATH']}"
    env["OMPI_ALLOW_RUN_AS_ROOT"] = "1"
    env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] = "1"
    env["REPO_ROOT"] = str(ROOT)
    # the 2 cores are shared with other work: let idle MPI ranks yield instead of busy-polling
    env.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")
    return env


def sh(cmd, cwd, timeout=600, log=None):
    """Runs cmd; returns (returncode, combined output, wall seconds). returncode None = timeout."""
    t0 = time.time()
    env = environment()
    env["PWD"] = str(Path(cwd).resolve())   # OpenFOAM warns at every call when PWD != cwd
    try:
        proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, errors="replace", timeout=timeout)
        code, out = proc.returncode, proc.stdout
    except subprocess.TimeoutExpired as e:
        code = None
        out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else (e.stdout or "")
    if log:
        Path(log).write_text(out)
    return code, out, time.time() - t0


def must(cmd, cwd, timeout=600, log=None):
    code, out, _ = sh(cmd, cwd, timeout, log)
    if code != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed in {cwd} ({code}):\n{out[-3000:]}")
    return out


# ----------------------------------------------------------------------------- editing ----
def sub(path, pattern, repl, count=1):
    path = Path(path)
    text = path.read_text()
    new, n = re.subn(pattern, repl, text, flags=re.M)
    if n < 1 or (count and n != count):
        raise RuntimeError(f"pattern {pattern!r} found {n} times in {path}")
    path.write_text(new)


def set_foam_entry(path, key, value):
    sub(path, rf"^{key}\s+[^;]*;.*$", f"{key} {value};")


def set_lmp_var(path, name, value):
    sub(path, rf"^variable\s+{name}\s+equal\s+.*$", f"variable {name} equal {value}")


def append(path, text):
    path = Path(path)
    path.write_text(path.read_text() + "\n" + text + "\n")


def fmt(x):
    return "%.17g" % x


FOAM_HEADER = """FoamFile
{
    version     2.0;
    format      ascii;
    class       %s;
    object      %s;
}
"""

DIFFUSION_PROPS = "{ alphaMin %g; bandwidth 1.5; sizeRatioThreshold 0.2; form conservative; smoothExchange yes; }"
# voidage model -> (props dictionary, interpolation model)
MODELS = {
    "centre": ("centreProps { alphaMin %g; }", "cellValue"),
    "divided": ("dividedProps { alphaMin %g; }", "cellValue"),
    "diffusion": ("diffusionProps " + DIFFUSION_PROPS, "sizeWeighted"),
}


def write_coupling(cfd, model, interval, blend=0.0, rate="solidFlux", interpolation=None):
    props, interp = MODELS[model]
    text = (FOAM_HEADER % ("dictionary", "couplingProperties")
            + f"// written by tools/stress_matrix.py\n"
            f"couplingInterval {interval};\n"
            f'demScript "../DEM/in.liggghts_run";\n'
            f"voidfractionRate {rate};\n"
            f"voidFractionModel {model};\n"
            + (props % ALPHA_MIN) + "\n"
            f"interpolationModel {interpolation or interp};\n"
            "forceModels (ErgunWenYuDrag pressureGradient Archimedes);\n"
            "ErgunWenYuDragProps { switchFraction 0.8; newtonDragCoefficient 0.44; "
            f"blendWidth {blend:g}; }}\n")
    (cfd / "constant" / "couplingProperties").write_text(text)


def set_time_control(case, kind, end, write, dt):
    cfd = case / "CFD"
    ctrl = cfd / "system" / "controlDict"
    if kind == "binary":
        # deltaT stays the tutorial's (runControl, = couplingInterval x the DEM step).
        set_foam_entry(cfd / "system" / "runControl", "endTime", fmt(end))
        set_foam_entry(cfd / "system" / "runControl", "writeInterval", fmt(write))
        set_foam_entry(ctrl, "writePrecision", "17")
        return
    if kind == "bed":
        set_foam_entry(cfd / "system" / "runControl", "endTime", fmt(end))
        set_foam_entry(cfd / "system" / "runControl", "writeInterval", fmt(write))
    else:
        set_foam_entry(ctrl, "endTime", fmt(end))
        set_foam_entry(ctrl, "writeInterval", fmt(write))
    set_foam_entry(ctrl, "deltaT", fmt(dt))
    set_foam_entry(ctrl, "writePrecision", "17")
    set_foam_entry(ctrl, "timePrecision", "8")


def probe_script(every):
    """LIGGGHTS lines appended to the scratch run script: per CFD step the time, the particle
    count, the largest particle speed and the mean centre height."""
    return f"""
# ---- stress_matrix.py probe: time, particle count, max speed, mean centre height
variable        smT equal time
variable        smN equal count(all)
variable        smSpeed atom sqrt(vx*vx+vy*vy+vz*vz)
compute         smVmax all reduce max v_smSpeed
compute         smZave all reduce ave z
variable        smVmax equal c_smVmax
variable        smZave equal c_smZave
fix             smProbe all print {every} "${{smT}} ${{smN}} ${{smVmax}} ${{smZave}}" file ../DEM/post/stress_probe.txt &
                screen no title "# time_s particles vmax_m_s zmean_m"
"""


def write_inlet(case, value_or_table, outlet_u="zeroGradient"):
    """0/U of the fluidised bed with a constant inlet velocity (float, m/s, +z) or a table
    [(t, uz), ...]."""
    if isinstance(value_or_table, (int, float)):
        inlet = f"type fixedValue; value uniform (0 0 {fmt(value_or_table)});"
    else:
        rows = "\n".join(f"            ({fmt(t)} (0 0 {fmt(u)}))" for t, u in value_or_table)
        inlet = f"type uniformFixedValue;\n        uniformValue table\n        (\n{rows}\n        );"
    text = (FOAM_HEADER % ("volVectorField", "U") + "dimensions [0 1 -1 0 0 0 0];\n"
            "internalField uniform (0 0 0);\nboundaryField\n{\n"
            f"    inlet\n    {{\n        {inlet}\n    }}\n"
            f"    outlet {{ type {outlet_u}; }}\n    wall {{ type noSlip; }}\n}}\n")
    (case / "CFD" / "0" / "U").write_text(text)


# ----------------------------------------------------------------------------- bases ----
class Bases:
    """Prepared tutorial cases (mesh + DEM state), built once per matrix run and copied per case."""

    def __init__(self, work):
        self.work = Path(work) / "bases"
        self.work.mkdir(parents=True, exist_ok=True)
        self.done = {}
        self.seconds = 0.0

    def _make(self, key, builder):
        if key not in self.done:
            t0 = time.time()
            path = self.work / key
            builder(path)
            self.done[key] = path
            self.seconds += time.time() - t0
        return self.done[key]

    def sphere(self):
        def build(path):
            must(["bash", TUTORIALS / "settlingSphere" / "Allrun", "--run-dir", path, "--prepare-only"], ROOT,
                 log=self.work / "sphere.log")
        return self._make("sphere", build)

    def bed(self, d_mm, friction=None):
        key = f"bed{d_mm:g}" + ("" if friction is None else f"_mu{friction:g}")

        def build(path):
            if friction is None:
                must(["bash", TUTORIALS / "fluidisedBed" / "Allrun", "--run-dir", path, "--short",
                      "--diameter", f"{d_mm:g}", "--prepare-only"], ROOT, timeout=1200,
                     log=self.work / f"{key}.log")
            else:
                shutil.copytree(self.bed(d_mm), path, symlinks=True)
                set_lmp_var(path / "DEM" / "parameters.lmp", "friction", fmt(friction))
                dem_init(path)
        return self._make(key, build)


def binary_case(u0):
    """The CI-sized binary pipe of tutorials/binarySegregation (1.5 m, 4050 particles of 5 and
    10 mm, d_c/dx 1.02, its own couplingProperties with diagnostics and virtual mass) at inlet
    velocity u0 (m/s); particles leave through the outlet and LIGGGHTS deletes them."""
    def prepare(case, bases):
        must(["bash", TUTORIALS / "binarySegregation" / "Allrun", "--run-dir", case, "--ci",
              "--u0", fmt(u0), "--prepare-only"], ROOT, timeout=1200, log=Path(str(case) + ".prepare.log"))
        # The tutorial writes binary fields; the NaN and volume checks read ASCII.
        set_foam_entry(case / "CFD" / "system" / "controlDict", "writeFormat", "ascii")
        return {"u_inlet": u0, "v_bound": 10 * max(u0, 0.25)}
    return prepare


def dem_init(case):
    for old in (case / "DEM" / "restart").glob("*"):
        old.unlink()
    must(["liggghts", "-in", "in.liggghts_init", "-log", "../DEM/post/log.liggghts_init"],
         case / "DEM", timeout=1200, log=case / "DEM" / "post" / "liggghts_init.out")


def bed_info(case):
    info = {}
    path = case / "DEM" / "post" / "bed_info.txt"
    if path.is_file():
        for line in path.read_text().split("\n"):
            parts = line.split()
            if len(parts) == 2:
                try:
                    info[parts[0]] = float(parts[1])
                except ValueError:
                    pass
    return info


def load_setup_module(case):
    """The fluidised bed's setup_case.py as a module (its mesh writer, with patchable constants)."""
    spec = importlib.util.spec_from_file_location(f"fb_setup_{abs(hash(str(case)))}", case / "setup_case.py")
    module = importlib.util.module_from_spec(spec)
    os.environ.setdefault("REPO_ROOT", str(ROOT))
    spec.loader.exec_module(module)
    return module


def remesh_bed(case, n_square, n_radial, n_z, height=None):
    """Rewrites the scratch bed's blockMeshDict with other cell counts (and optionally a shorter
    CFD domain: the DEM pipe and lid stay as they are) and runs blockMesh + checkMesh."""
    module = load_setup_module(case)
    module.N_SQUARE, module.N_RADIAL, module.N_Z = n_square, n_radial, n_z
    if height is not None:
        module.PIPE_HEIGHT = height
    (case / "CFD" / "system" / "blockMeshDict").write_text(
        module.block_mesh_dict(f"stress_matrix: {n_square} {n_radial} {n_z} height {height}"))
    mesh(case)


def mesh(case):
    cfd = case / "CFD"
    must(["blockMesh"], cfd, log=cfd / "log.blockMesh")
    _, out, _ = sh(["checkMesh"], cfd, log=cfd / "log.checkMesh")
    if "Mesh OK." not in out:
        raise RuntimeError(f"checkMesh failed for {case}:\n{out[-2000:]}")


def sphere_geometry(case, d, dx, lz=0.304, x0=None, y0=None, z0=None, nu=None):
    """Settling-sphere scratch case: sphere diameter d, cubic cells dx, box 24 mm x 24 mm x lz;
    the sphere at (x0, y0, z0) (default: the centre of the cell nearest to (12, 12, lz - 20) mm).
    Re-meshes and reruns the DEM init (one sphere)."""
    lx = 0.024
    nx, nz = int(round(lx / dx)), int(round(lz / dx))
    assert abs(nx * dx - lx) < 1e-12 and abs(nz * dx - lz) < 1e-12, (dx, lz)

    def centre(target):
        return (math.floor(target / dx) + 0.5) * dx

    x0 = centre(0.012 - 1e-9) if x0 is None else x0
    y0 = centre(0.012 - 1e-9) if y0 is None else y0
    z0 = centre(lz - 0.02) if z0 is None else z0
    bmd = case / "CFD" / "system" / "blockMeshDict"
    text = bmd.read_text()
    text = text.replace("0.304", fmt(lz))
    text = re.sub(r"hex \(0 1 2 3 4 5 6 7\) \(\d+ \d+ \d+\)", f"hex (0 1 2 3 4 5 6 7) ({nx} {nx} {nz})", text)
    bmd.write_text(text)
    params = case / "DEM" / "parameters.lmp"
    for name, value in (("d", d), ("r", d / 2), ("Lz", lz), ("dx", dx), ("x0", x0), ("y0", y0), ("z0", z0)):
        set_lmp_var(params, name, fmt(value))
    if nu is not None:
        set_foam_entry(case / "CFD" / "constant" / "transportProperties", "nu", fmt(nu))
    mesh(case)
    dem_init(case)


def write_cell_data(cfd, centres=False):
    must(["postProcess", "-func", "writeCellVolumes", "-time", "0"], cfd, log=cfd / "log.writeCellVolumes")
    if centres:
        must(["postProcess", "-func", "writeCellCentres", "-time", "0"], cfd, log=cfd / "log.writeCellCentres")


# ------------------------------------------------------------------------ reading fields ----
def internal_field(path, width=1):
    """internalField of an ascii OpenFOAM field as strings (scalar) or tuples of strings."""
    text = Path(path).read_text(errors="replace")
    m = re.search(r"internalField\s+nonuniform\s+List<(\w+)>\s*(\d+)\s*\(", text)
    if m:
        n = int(m.group(2))
        body = text[m.end():]
        if m.group(1) == "scalar":
            return body[: body.index(")")].split()[:n]
        values = re.findall(r"\(([^()]*)\)", body[: body.find(";")])[:n]
        return [tuple(v.split()) for v in values]
    m = re.search(r"internalField\s+uniform\s+([^;]+);", text)
    if m:
        return ["uniform", m.group(1).strip()]
    return []


def read_points(cfd):
    text = (cfd / "constant" / "polyMesh" / "points").read_text()
    m = re.search(r"^(\d+)\s*\(", text, flags=re.M)
    pts = re.findall(r"\(([^()]+)\)", text[m.end() - 1:])
    return [tuple(p.split()) for p in pts]


NAN_RE = re.compile(r"(?<![A-Za-z_])[-+]?(nan|inf|infinity)(?![A-Za-z_])", re.I)


def count_nonfinite(text):
    return len(NAN_RE.findall(text))


def time_dirs(folder):
    out = []
    for p in Path(folder).iterdir():
        if p.is_dir():
            try:
                out.append((float(p.name), p))
            except ValueError:
                pass
    return [p for _, p in sorted(out)]


def field_checks(cfd, np_ranks):
    """NaN/Inf tokens in every written field, and the field-based volume bookkeeping at each
    write time > 0: returns (nan count, [(time, fieldSolidVolume, occupied volume, alpha min, max)])."""
    roots = [cfd] if np_ranks == 1 else sorted(cfd.glob("processor*"))
    nans = 0
    per_time = {}
    for root in roots:
        volumes = internal_field(root / "0" / "V") if (root / "0" / "V").is_file() else None
        vol = np.array([float(v) for v in volumes]) if volumes and volumes[0] != "uniform" else None
        for tdir in time_dirs(root):
            for f in tdir.rglob("*"):
                if f.is_file():
                    nans += count_nonfinite(f.read_text(errors="replace"))
            if float(tdir.name) == 0 or vol is None or not (tdir / "voidfraction").is_file():
                continue
            raw = internal_field(tdir / "voidfraction")
            if raw and raw[0] == "uniform":
                alpha = np.full(len(vol), float(raw[1]))
            else:
                alpha = np.array([float(a) for a in raw])
            s = per_time.setdefault(tdir.name, [0.0, 0.0, 1.0, 0.0, 0, 0])
            s[0] += float(np.sum((1 - alpha) * vol))
            s[1] += float(np.sum(vol[alpha < 1]))
            s[2] = min(s[2], float(alpha.min()))
            s[3] = max(s[3], float(alpha.max()))
            s[4] += int(np.sum(alpha < 1))
            s[5] += int(np.sum(np.abs(alpha - 0.8) < 0.05))   # cells near the drag switch
    rows = [(float(t), *v) for t, v in per_time.items()]
    return nans, sorted(rows)


def mesh_volume(cfd, np_ranks):
    roots = [cfd] if np_ranks == 1 else sorted(cfd.glob("processor*"))
    total = 0.0
    for root in roots:
        v = internal_field(root / "0" / "V")
        total += sum(float(x) for x in v) if v and v[0] != "uniform" else 0.0
    return total


def csv_rows(cfd):
    folder = cfd / "postProcessing" / "cfdDemCoupling"
    rows, nans = [], 0
    if not folder.is_dir():
        return rows, nans
    for start in time_dirs(folder):
        for f in sorted(start.glob("coupling*.csv")):
            lines = f.read_text().strip().split("\n")
            nans += count_nonfinite("\n".join(lines[1:]))
            header = lines[0].split(",")
            for line in lines[1:]:
                if line.strip():
                    rows.append(dict(zip(header, (float(x) for x in line.split(",")))))
    return rows, nans


def probe_rows(case):
    path = case / "DEM" / "post" / "stress_probe.txt"
    rows, nans = [], 0
    if path.is_file():
        for line in path.read_text().split("\n"):
            if line.strip() and not line.startswith("#"):
                nans += count_nonfinite(line)
                try:
                    rows.append([float(x) for x in line.split()])
                except ValueError:
                    pass
    return rows, nans


def fatal_message(out):
    m = re.search(r"--> FOAM FATAL (IO )?ERROR[^\n]*\n(.*?)(\n\s*From |\nFOAM (parallel run )?exiting|$)", out, re.S)
    if not m:
        return ""
    msg = " ".join(line.strip() for line in m.group(2).split("\n") if line.strip())
    return msg[:400]


def crash_excerpt(out, lines=14):
    """The lines around the first sign of a crash (stack trace, FPE, LIGGGHTS ERROR), else the tail."""
    keep = [line for line in out.split("\n") if line.strip()]
    marks = [i for i, line in enumerate(keep) if re.search(
        r"^#0 |Segmentation fault|sigFpe::sigHandler|FOAM FATAL|^ERROR|ERROR:|MPI_ABORT|Aborted", line)]
    if not marks:
        return "\n".join(keep[-lines:])
    start = max(0, marks[0] - 4)
    return "\n".join(keep[start:start + lines])


# ------------------------------------------------------------------------------- cases ----
class Case:
    """One row of the matrix.

    kind     'sphere', 'bed' or 'binary' (which tutorial the case starts from)
    prepare  function(case_dir, bases) that copies/edits the scratch case; returns a dict of
             facts used by the notes (optional)
    expect   function(result) -> "" or a failure reason (the case's own expectation)
    """

    def __init__(self, name, group, kind, model, prepare, end, dt=1e-4, interval=10, write=None,
                 np_ranks=1, ci=False, blend=0.0, expect=None, note=None, interpolation=None, rate="solidFlux"):
        self.name, self.group, self.kind, self.model = name, group, kind, model
        self.prepare, self.end, self.dt, self.interval = prepare, end, dt, interval
        self.write = write or end / 2
        self.np, self.ci, self.blend = np_ranks, ci, blend
        self.expect, self.note = expect, note
        self.interpolation, self.rate = interpolation, rate


def copy_base(base, case):
    shutil.copytree(base, case, symlinks=True)
    for stale in ("stress_probe.txt",):
        p = case / "DEM" / "post" / stale
        if p.exists():
            p.unlink()
    return case


# ---- one particle (settling sphere) -------------------------------------------------------
SPHERE_DDX = {  # d/dx: (d, dx, box height)
    0.05: (0.4e-3, 8e-3, 0.304),
    0.25: (2e-3, 8e-3, 0.304),
    1: (4e-3, 4e-3, 0.096),
    2: (4e-3, 2e-3, 0.096),
    5: (10e-3, 2e-3, 0.096),
}


def sphere_case(d, dx, lz):
    def prepare(case, bases):
        copy_base(bases.sphere(), case)
        sphere_geometry(case, d, dx, lz)
        return {"d/dx": d / dx, "closed": 1, "v_bound": 5 * analytic.terminal_velocity(d)}
    return prepare


# ---- response time: a 94.9 um sphere in water has a Stokes time of 1 ms -----------------------
TAU_D = math.sqrt(18 * 1e-3 * 1e-3 / 2000.0)   # d with rho_p d^2 / (18 mu) = 1e-3 s


def response_case(ratio):
    def prepare(case, bases):
        copy_base(bases.sphere(), case)
        sphere_geometry(case, TAU_D, 8e-3, 0.304)
        return {"dt/tau": ratio}
    return prepare


def physically_bounded(result):
    """Default expectation: in a closed domain (no insertion, no open top) LIGGGHTS keeps every
    particle (a count that drops means particles were shot through the walls), and no particle
    is faster than v_bound (10 x the largest inlet speed or 0.25 m/s; 5 x the terminal velocity
    of a single sphere)."""
    if result.get("status") != "completed":
        return ""
    if result.get("closed") and result.get("n_min") is not None and result["n_min"] != result["n_max"]:
        return f"particles disappeared from a closed domain ({result['n_max']} -> {result['n_min']})"
    bound = result.get("v_bound")
    if bound and result.get("vmax", 0) > bound:
        return f"particle speed {result['vmax']:.3g} m/s > {bound:.3g} m/s"
    return ""


def stays_in_domain(result):
    """Expectation of the one-sphere cases: the sphere is still there at the end and its speed
    stays of the order of the terminal velocity."""
    if result.get("status") != "completed":
        return ""
    n_end = result.get("n_end")
    vt = result.get("v_terminal")
    if n_end is not None and n_end < 1:
        return "the sphere left the domain (LIGGGHTS deleted it)"
    if vt and result.get("vmax", 0) > 5 * vt:
        return f"particle speed {result['vmax']:.3g} m/s > 5 x the terminal {vt:.3g} m/s"
    return ""


# ---- beds ------------------------------------------------------------------------------------
def u_mf(d, eps=0.45, mu=1e-3):
    return analytic.u_mf_ergun(eps, d, mu=mu)


def bed_case(d_mm, mesh_counts=None, height=None, u_factor=0.5, friction=None, nu=None, inlet=None,
             dem_extra=None, open_top=False, outlet_u="zeroGradient", dem_parameters=None):
    """Fluidised-bed scratch case: prepared bed of d_mm, optionally re-meshed, inlet velocity
    u_factor x u_mf (Ergun at the bed's voidage) or an explicit inlet (value or table);
    dem_parameters overrides equal-style variables of DEM/parameters.lmp (e.g. youngs, dt)."""
    def prepare(case, bases):
        copy_base(bases.bed(d_mm, friction), case)
        facts = {}
        for name, value in (dem_parameters or {}).items():
            sub(case / "DEM" / "parameters.lmp", rf"^variable {name}\s+equal\s+\S+",
                f"variable {name} equal {fmt(value)}")
            facts[f"dem_{name}"] = value
        if mesh_counts:
            remesh_bed(case, *mesh_counts, height=height)
        info = bed_info(case)
        eps = info.get("bed_voidage", 0.45)
        mu = 1e-3
        if nu is not None:
            set_foam_entry(case / "CFD" / "constant" / "transportProperties", "nu", fmt(nu))
            mu = nu * 1000.0
        umf = u_mf(d_mm * 1e-3, eps, mu)
        facts.update(u_mf=umf, bed_voidage=eps, n_bed=info.get("particle_count"))
        value = inlet(umf) if callable(inlet) else (inlet if inlet is not None else u_factor * umf)
        write_inlet(case, value, outlet_u)
        u_in = abs(value) if isinstance(value, (int, float)) else max(abs(u) for _, u in value)
        facts.update(u_in_max=u_in, v_bound=10 * max(u_in, 0.25), closed=int(not open_top and not dem_extra))
        script = case / "DEM" / "in.liggghts_run"
        if open_top:
            # no lid: particles leave the DEM box (boundary f: LIGGGHTS deletes them) at its top,
            # 1 mm above the CFD outlet (change_box is refused after read_restart in 3.8.0), so
            # they are outside the CFD mesh (counted as lost) for that last millimetre
            sub(script, r"walls-pipe\.lmp", "walls-pipe-open.lmp")
        if dem_extra:
            append(script, dem_extra(case) if callable(dem_extra) else dem_extra)
        return facts
    return prepare


def insertion_lines(rate_per_s, n_total, zlo, zhi, start_step=None, every=100):
    """insert/rate/region of d-sized spheres in the pipe between zlo and zhi (m). The first
    insertion is at DEM step start_step (default: every); LIGGGHTS 3.8.0 silently never inserts
    with "start 0" once the solver's "run 0" has passed step 0."""
    start_step = every if start_step is None else start_step
    return f"""
# ---- stress_matrix.py: particles inserted during the run
fix             smPts all particletemplate/sphere 15485867 atom_type 1 density constant ${{rhop}} radius constant ${{r}}
fix             smPdd all particledistribution/discrete 32452867 1 smPts 1.0
region          smIns cylinder z 0.0 0.0 $(v_R-v_d) {fmt(zlo)} {fmt(zhi)} units box
fix             smInsert all insert/rate/region seed 49979693 distributiontemplate smPdd nparticles {n_total} &
                particlerate {rate_per_s} insert_every {every} start {start_step} overlapcheck yes vel constant 0 0 0 &
                region smIns ntry_mc 10000
"""


def pulsing(umf, period=0.1, lo=0.5, hi=8.0, end=0.3):
    """Inlet table: U_z oscillating between lo and hi x u_mf (triangle wave)."""
    rows, t = [], 0.0
    while t <= end + 1e-12:
        rows.append((t, lo * umf))
        rows.append((t + period / 2, hi * umf))
        t += period
    return rows


# ---- particles at special mesh positions -------------------------------------------------
def position_case(where, moving=False):
    """One 6 mm sphere (d/dx = 0.75) in the settling-sphere mesh, placed exactly (the decimal
    strings of the mesh files) on a cell centre, a face centre, a vertex, or the processor
    boundary of the 2-rank decomposition. Its velocity is set and its forces are zeroed, so the
    special coordinates stay exact at every step (moving: -0.05 m/s along z)."""
    def prepare(case, bases):
        copy_base(bases.sphere(), case)
        sphere_geometry(case, 6e-3, 8e-3, 0.304)
        cfd = case / "CFD"
        set_foam_entry(cfd / "system" / "controlDict", "writePrecision", "17")
        write_cell_data(cfd, centres=True)
        centres = internal_field(cfd / "0" / "C")
        pts = read_points(cfd)

        def nearest(values, target):
            return min(values, key=lambda v: sum((float(a) - b) ** 2 for a, b in zip(v, target)))

        cc = nearest(centres, (0.012, 0.012, 0.284))
        if where == "centre":
            x, y, z = cc
        elif where == "face":
            fx = nearest(pts, (0.008, 0.012, 0.284))[0]
            x, y, z = fx, cc[1], cc[2]
        elif where == "vertex":
            x, y, z = nearest(pts, (0.008, 0.008, 0.280))
        else:  # processor boundary: after the decomposition, the top plane of processor0
            must(["decomposePar", "-force"], cfd, log=cfd / "log.decomposePar")
            p0 = read_points(cfd / "processor0")
            p1 = read_points(cfd / "processor1")
            zs = set(p[2] for p in p0) & set(p[2] for p in p1)
            assert len(zs) == 1, zs
            zproc = zs.pop()
            if where == "proc-face":
                x, y, z = cc[0], cc[1], zproc
            else:
                v = nearest(pts, (0.008, 0.008, float(zproc)))
                x, y, z = v[0], v[1], zproc
        vz = "-0.05" if moving else "0.0"
        append(case / "DEM" / "in.liggghts_run", f"""
# ---- stress_matrix.py: sphere exactly at ({x}, {y}, {z}) ({where}), forces zeroed
set             atom 1 x {x} y {y} z {z}
velocity        all set 0.0 0.0 {vz} units box
fix             smHold all setforce 0.0 0.0 0.0
""")
        return {"position": f"({x}, {y}, {z})", "closed": 1, "v_bound": 0.5}
    return prepare


# ---------------------------------------------------------------------- the matrix itself ----
def build_matrix():
    cases = []
    ci_sphere = {("0.25", "centre"), ("2", "diffusion"), ("5", "divided"), ("0.05", "divided")}
    for ddx, (d, dx, lz) in SPHERE_DDX.items():
        for model in ("centre", "divided", "diffusion"):
            cases.append(Case(f"sphere-ddx{ddx:g}-{model}", "d/dx, one particle", "sphere", model,
                              sphere_case(d, dx, lz), end=0.03 if dx < 4e-3 else 0.05,
                              ci=(f"{ddx:g}", model) in ci_sphere))
    # packed beds: (d mm, mesh counts (square, radial, z), CFD height) -> nominal d/dx
    beds = [
        ("0.05", 1, (1, 1, 1), None),
        ("0.6", 2, None, None),
        ("1.1", 4, None, None),
        ("2.3", 4, (8, 4, 32), None),
        ("5", 4, (18, 9, 25), 0.02),
    ]
    ci_bed = {("0.6", "centre"), ("0.6", "divided"), ("1.1", "diffusion")}
    for ddx, d_mm, counts, height in beds:
        for model in ("centre", "divided", "diffusion"):
            cases.append(Case(f"bed-ddx{ddx}-{model}", "d/dx, packed bed", "bed", model,
                              bed_case(d_mm, counts, height, u_factor=0.5),
                              end=0.01 if ddx == "5" else 0.02 if d_mm == 1 else 0.05,
                              ci=(ddx, model) in ci_bed, note=f"d = {d_mm} mm, inlet 0.5 u_mf"))
    # dense and squeezed beds
    for model in ("centre", "diffusion"):
        cases.append(Case(f"dense-0.64-{model}", "dense bed", "bed", model,
                          bed_case(2, friction=0.0, u_factor=0.5), end=0.05, ci=model == "centre",
                          note="frictionless DEM fill, inlet 0.5 u_mf"))
        cases.append(Case(f"squeezed-{model}", "dense bed", "bed", model,
                          bed_case(2, friction=0.0, inlet=[(0, 0), (0.05, -1.0), (1, -1.0)]),
                          end=0.05, ci=model == "centre", note="downward flow, inlet 0 -> -1 m/s over 0.05 s"))
    cases.append(Case("squeezed-centre-dt2e-5", "dense bed", "bed", "centre",
                      bed_case(2, friction=0.0, inlet=[(0, 0), (0.05, -1.0), (1, -1.0)]),
                      end=0.04, dt=2e-5, interval=2, write=0.02, ci=True,
                      note="downward flow, inlet 0 -> -1 m/s over 0.05 s, CFD dt 2e-5 s"))
    # CFD step vs particle response time (one 94.9 um sphere in water, tau_Stokes = 1 ms)
    for ratio, interval in ((0.1, 10), (1, 100), (2, 200), (3, 300), (10, 1000)):
        cases.append(Case(f"dt-sphere-{ratio:g}tau", "dt / response time", "sphere", "centre",
                          response_case(ratio), end=0.1, dt=interval * 1e-5, interval=interval,
                          write=0.05, ci=ratio in (0.1, 2, 10), expect=stays_in_domain,
                          note=f"CFD dt = {ratio:g} tau_p"))
    # ... and a fluidised bed in a viscous liquid: nu 1e-4 (mu 0.1 Pa s); the bed's response time
    # is the Ergun one, tau_b = rho_p d^2 alpha_f / (150 alpha_s mu) = 0.44 ms at voidage 0.45
    # (the case check prints the Stokes time, 10x longer)
    for ratio, interval in ((0.1, 4), (1, 44), (10, 436)):
        cases.append(Case(f"dt-bed-{ratio:g}tau", "dt / response time", "bed", "centre",
                          bed_case(2, nu=1e-4, u_factor=2.0), end=0.1, dt=interval * 1e-5,
                          interval=interval, write=0.05, ci=False,
                          note=f"nu 1e-4, inlet 2 u_mf, CFD dt = {ratio:g} tau_Ergun(0.45)"))
    cases.append(Case("dt-bed-glycerol-dt1e-4", "dt / response time", "bed", "centre",
                      bed_case(2, nu=1e-3, u_factor=2.0), end=0.05, write=0.05,
                      note="nu 1e-3 (mu 1 Pa s), inlet 2 u_mf, tutorial dt 1e-4 s = 0.23 tau_Stokes "
                           "= 2.3 tau_Ergun(0.45)"))
    # high inlet velocity, outflow and deletion, insertion, zero particles
    cases.append(Case("inlet-5umf-lid", "inflow / outflow", "bed", "centre",
                      bed_case(2, u_factor=5.0), end=0.1, note="inlet 5 u_mf, closed lid"))
    cases.append(Case("inlet-10umf-lid", "inflow / outflow", "bed", "centre",
                      bed_case(2, u_factor=10.0), end=0.1, ci=True, note="inlet 10 u_mf, closed lid"))
    # The tutorial's soft material (E 5e6 Pa, for DEM dt 1e-5 s) lets the bed that the 5 m/s
    # inlet presses into the lid pass through it (Hertz overlap ~0.8 R at 13.7 m/s: a DEM contact
    # limit, robustness.md finding 6); 100x stiffer with a DEM step to match (Hertz time ~30 us).
    cases.append(Case("inlet-5ms-lid", "inflow / outflow", "bed", "diffusion",
                      bed_case(2, inlet=5.0, dem_parameters={"youngs": 5e8, "dt": 1e-6}),
                      end=0.05, interval=100,
                      note="inlet 5 m/s, closed lid; E 5e8 Pa, DEM dt 1e-6 s"))
    cases.append(Case("inlet-5ms-open", "inflow / outflow", "bed", "centre",
                      bed_case(2, inlet=5.0, open_top=True), end=0.05, ci=True,
                      note="inlet 5 m/s, open top: particles leave and are deleted"))
    cases.append(Case("inlet-5ms-open-dt1e-5", "inflow / outflow", "bed", "centre",
                      bed_case(2, inlet=5.0, open_top=True), end=0.03, dt=1e-5, interval=1, write=0.015, ci=True,
                      note="inlet 5 m/s, open top, CFD dt 1e-5 s"))
    cases.append(Case("binary-pipe-5ms", "inflow / outflow", "binary", "diffusion",
                      binary_case(5.0), end=0.4, write=0.1,
                      note="the CI binary pipe (1.5 m; diffusion, sizeWeighted, virtual mass) at u0 = 5 m/s: "
                           "both groups lifted through the pipe, particles leave at the outlet"))
    cases.append(Case("inlet-10umf-open-np2", "inflow / outflow", "bed", "divided",
                      bed_case(2, u_factor=10.0, open_top=True), end=0.05, np_ranks=2,
                      note="inlet 10 u_mf, open top, 2 ranks"))
    cases.append(Case("insert-during-run", "inflow / outflow", "bed", "divided",
                      bed_case(2, u_factor=0.5, dem_extra=insertion_lines(20000, 400, 0.03, 0.05)),
                      end=0.05, ci=True, note="400 particles inserted at 20000/s above the bed"))
    zero = ("run 0\ndelete_atoms group all\natom_modify sort 0 0.0\n"
            + insertion_lines(1000, 60, 0.002, 0.02, start_step=2000, every=2000))
    cases.append(Case("zero-then-insert-open", "inflow / outflow", "bed", "diffusion",
                      bed_case(2, inlet=1.0, open_top=True, dem_extra=zero), end=0.2, ci=True,
                      note="empty at start, 3 batches of 20 at 0.02, 0.04, 0.06 s, 1 m/s blows them out"))
    # particles exactly on special points (frozen; the face case moves along the face)
    for where, ranks, moving in (("centre", 1, False), ("face", 1, True), ("vertex", 1, False),
                                 ("proc-face", 2, False), ("proc-vertex", 2, False)):
        for model in ("centre", "divided", "diffusion"):
            cases.append(Case(f"pos-{where}-{model}", "exact positions", "sphere", model,
                              position_case(where, moving), end=0.02, write=0.01, np_ranks=ranks,
                              ci=(where, model) in {("vertex", "divided"), ("proc-face", "centre"),
                                                    ("proc-face", "divided"), ("centre", "diffusion")},
                              note="d/dx 0.75" + (", moving along the face" if moving else ", held")))
    # drag switch crossed repeatedly: pulsing loose bed
    for blend in (0.0, 0.1):
        cases.append(Case(f"switch-pulse-blend{blend:g}", "drag switch", "bed", "centre",
                          bed_case(2, inlet=lambda umf: pulsing(umf, 0.1, 0.5, 8.0, 0.3)), end=0.3,
                          blend=blend, note="inlet 0.5..8 u_mf, period 0.1 s"))
        cases.append(Case(f"switch-pulse-blend{blend:g}-short", "drag switch", "bed", "centre",
                          bed_case(2, inlet=lambda umf: pulsing(umf, 0.04, 0.5, 8.0, 0.08)), end=0.08,
                          blend=blend, ci=True, note="inlet 0.5..8 u_mf, period 0.04 s (CI)"))
    return cases


CASES = build_matrix()


# ------------------------------------------------------------------------------ one run ----
def run_case(c, work, bases, timeout):
    case = Path(work) / "cases" / c.name
    if case.exists():
        shutil.rmtree(case)
    case.parent.mkdir(parents=True, exist_ok=True)
    r = {"name": c.name, "group": c.group, "model": c.model, "np": c.np, "note": c.note or "",
         "interpolation": c.interpolation or MODELS[c.model][1], "blend": c.blend}
    t0 = time.time()
    try:
        facts = c.prepare(case, bases) or {}
        cfd = case / "CFD"
        if c.kind != "binary":  # the binary pipe keeps its tutorial's couplingProperties
            write_coupling(cfd, c.model, c.interval, c.blend, c.rate, c.interpolation)
        set_time_control(case, c.kind, c.end, c.write, c.dt)
        append(case / "DEM" / "in.liggghts_run", probe_script(c.interval))
        if not (cfd / "0" / "V").is_file():
            write_cell_data(cfd)
        if c.np > 1:
            for p in cfd.glob("processor*"):
                shutil.rmtree(p)
            must(["decomposePar", "-force"], cfd, log=cfd / "log.decomposePar")
    except Exception as e:  # noqa: BLE001 - a case that cannot be built is reported, not fatal
        r.update(status="setup failed", message=str(e)[-600:], wall=time.time() - t0)
        return r
    r["setup_s"] = time.time() - t0
    r.update({k: v for k, v in facts.items() if isinstance(v, (int, float, str))})
    cmd = [SOLVER] if c.np == 1 else ["mpirun", "-np", str(c.np), SOLVER, "-parallel"]
    code, out, wall = sh(cmd, cfd, timeout, log=cfd / "log.cfdDemPisoFoam")
    r["wall"] = wall
    rows, csv_nans = csv_rows(cfd)
    probe, probe_nans = probe_rows(case)
    fnans, fields = field_checks(cfd, c.np)
    r["nan"] = csv_nans + probe_nans + fnans
    r["steps"] = len(rows)
    m = re.search(r"d = \S+ m: \d+ particles, d/dx = ([0-9.eE+-]+)", out)
    if m:
        r["ddx"] = float(m.group(1))
    m = re.search(r"response time ([0-9.eE+-]+) s", out)
    if m:
        r["tau_stokes"] = float(m.group(1))
    warnings = sorted(set(re.findall(r"FOAM Warning.*?\n\s*(?:From [^\n]*\n\s*(?:in file[^\n]*\n\s*)?)?([^\n]+)", out)))
    r["warnings"] = [w.strip()[:200] for w in warnings]
    if code is None:
        r["status"] = "timeout"
        r["message"] = crash_excerpt(out)
    elif code != 0 and re.search(r"error while loading shared libraries", out) \
            and not rows:
        # the solver binary or its library is missing or being rebuilt: not a solver result
        r["status"] = "not run"
        r["message"] = out.strip()[-300:]
    elif code == 0 and re.search(r"^End\s*$", out, re.M):
        r["status"] = "completed"
    elif not rows and "FOAM FATAL" in out:
        r["status"] = "refused"
        r["message"] = fatal_message(out)
    else:
        r["status"] = "crashed"
        r["message"] = crash_excerpt(out)
        r["returncode"] = code
    if rows:
        col = lambda k: np.array([row[k] for row in rows])  # noqa: E731
        r["alpha_min"] = float(col("alphaMin").min())
        r["alpha_max"] = float(col("alphaMax").max())
        sv, fsv, cv = col("solidVolume"), col("fieldSolidVolume"), col("clippedVolume")
        has = sv > 0
        if has.any():
            err = np.abs(fsv + cv - sv)[has] / sv[has]
            # the occupied volume is known at the write times only: take the largest seen there
            # (or the whole mesh) for the alpha_f round-off part of the tolerance
            occ = max([f[2] for f in fields] + [0.0]) or mesh_volume(cfd, c.np)
            tol = VOLUME_TOL_CSV + 2 * EPS * occ / sv[has]
            r["vol_err_csv"] = float(err.max())
            r["vol_csv_ok"] = bool(np.all(err <= tol))
            r["vol_tol_csv"] = float(tol[np.argmax(err)])
        else:
            r["vol_err_csv"], r["vol_csv_ok"] = 0.0, True
        r["clipped_cells_max"] = int(col("clippedCells").max())
        r["max_solid_unclipped"] = float(col("maxSolidFractionUnclipped").max())
        r["mom_err"] = float(col("momentumBalanceError").max())
        n = col("nParticles")
        r["n_min"], r["n_max"], r["n_first"], r["n_last"] = int(n.min()), int(n.max()), int(n[0]), int(n[-1])
        r["lost_max"] = int(col("nLost").max())
        r["zero_steps"] = int(np.sum(n == 0))
        dz = col("dragZ")
        if len(dz) > 3 and np.mean(np.abs(dz)) > 0:
            # RMS step-to-step change of the total drag relative to its mean magnitude, and the
            # same of the second difference (insensitive to the smooth inlet ramp or pulse)
            r["drag_osc"] = float(np.sqrt(np.mean(np.diff(dz) ** 2)) / np.mean(np.abs(dz)))
            r["drag_jitter"] = float(np.sqrt(np.mean(np.diff(dz, 2) ** 2)) / np.mean(np.abs(dz)))
            r["drag_mean"] = float(np.mean(dz))
    if probe:
        pr = np.array(probe)
        v = pr[:, 2]
        r["vmax"] = float(max(v.max(), 0.0))
        r["n_end"] = int(pr[-1, 1])
        if c.kind == "bed" and "n_bed" in r:
            # bed solid fraction from the DEM: N V_p / (pi R^2 H), H = 2 x mean centre height
            dm = float(re.search(r"variable d\s+equal\s+(\S+)", (case / "DEM" / "parameters.lmp").read_text()).group(1))
            ok = pr[:, 1] > 0
            if ok.any():
                sf = pr[ok, 1] * math.pi * dm ** 3 / 6 / (math.pi * 0.0138 ** 2 * 2 * pr[ok, 3])
                r["bed_solid_fraction_max"] = float(sf.max())
                r["bed_solid_fraction_min"] = float(sf.min())
                r["bed_solid_fraction_first"] = float(sf[0])
    if c.kind == "sphere" and "d/dx" not in facts and "dt/tau" in facts:
        r["v_terminal"] = analytic.terminal_velocity(TAU_D)
    if fields:
        # One particle size (sphere, beds): the exact volume is located count x V_p; the binary
        # pipe's two sizes are checked against the log's solid volume (12 digits).
        params = (case / "DEM" / "parameters.lmp").read_text()
        m_r = re.search(r"^variable\s+r\s+equal\s+(\S+)", params, re.M)
        vp = 4.0 / 3.0 * math.pi * float(m_r.group(1)) ** 3 if m_r else None
        errs, tols = [], []
        near = [f[6] / f[5] for f in fields if f[5] > 0]
        if near:
            r["cells_near_switch"] = float(np.mean(near))
        for t, fsv, occ, amin, amax, _, _ in fields:
            row = min(rows, key=lambda rw: abs(rw["time"] - t)) if rows else None
            if row is None or abs(row["time"] - t) > 0.5 * c.dt:
                continue
            # the exact particle volume (the log prints 12 digits): located count x V_p
            sv = (row["nParticles"] - row["nLost"]) * vp if vp else row["solidVolume"]
            if sv > 0:
                errs.append(abs(fsv + row["clippedVolume"] - sv) / sv)
                # with the log's 12-digit solidVolume as the reference, its rounding counts too
                log_rounding = 0.0 if vp else LOG_DIGITS_RELATIVE
                tols.append(volume_tol_fields(occ, sv) + (row["clippedVolume"] / sv) * 1e-11
                            + log_rounding)
            r["alpha_min_fields"] = min(r.get("alpha_min_fields", 1.0), amin)
            r["alpha_max_fields"] = max(r.get("alpha_max_fields", 0.0), amax)
        if errs:
            r["vol_err_fields"] = max(errs)
            r["vol_tol_fields"] = max(tols)
    r["expectation"] = (c.expect or physically_bounded)(r)
    r["failures"] = invariant_failures(r)
    r["ok"] = not r["failures"]
    return r


def invariant_failures(r):
    f = []
    status = r.get("status")
    if status == "refused":
        if not r.get("message"):
            f.append("refused without a message")
        return f
    if status != "completed":
        f.append(status)
        return f
    if r.get("nan", 0) != 0:
        f.append(f"{r['nan']} NaN/Inf")
    if not r.get("vol_csv_ok", True):
        f.append(f"volume error {r['vol_err_csv']:.2g} (log)")
    if r.get("vol_err_fields", 0) > r.get("vol_tol_fields", 1e-12):
        f.append(f"volume error {r['vol_err_fields']:.2g} (fields)")
    lo = min(r.get("alpha_min", 1), r.get("alpha_min_fields", 1))
    hi = max(r.get("alpha_max", 0), r.get("alpha_max_fields", 0))
    if lo < ALPHA_MIN - 1e-12 or hi > 1 + 1e-12:
        f.append(f"fluid fraction [{lo:.4g}, {hi:.4g}] outside [{ALPHA_MIN}, 1]")
    if r.get("expectation"):
        f.append(r["expectation"])
    return f


# --------------------------------------------------------------------------- reporting ----
def g(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def notes(r):
    parts = []
    if r.get("note"):
        parts.append(r["note"])
    if "ddx" in r:
        parts.append(f"d/dx {r['ddx']:.3g}")
    if r.get("np", 1) > 1:
        parts.append(f"np {r['np']}")
    if r.get("n_min") is not None and (r["n_min"] != r["n_max"]):
        parts.append(f"N {r['n_first']}->{r['n_last']} (min {r['n_min']}, max {r['n_max']}, "
                     f"{r['zero_steps']} steps with 0)")
    elif r.get("n_max") is not None:
        parts.append(f"N {r['n_max']}")
    if r.get("lost_max"):
        parts.append(f"max lost {r['lost_max']}")
    if r.get("clipped_cells_max"):
        parts.append(f"clipped cells <= {r['clipped_cells_max']} (max solid unclipped {r['max_solid_unclipped']:.3g})")
    elif r.get("max_solid_unclipped") is not None:
        parts.append(f"max solid fraction {r['max_solid_unclipped']:.3g}")
    if "bed_solid_fraction_max" in r and r.get("closed"):
        parts.append(f"bed solid fraction {r['bed_solid_fraction_first']:.3f} (range "
                     f"{r['bed_solid_fraction_min']:.3f}..{r['bed_solid_fraction_max']:.3f})")
    if "drag_osc" in r and r["group"] == "drag switch":
        parts.append(f"blend {r['blend']:g}: drag oscillation {r['drag_osc']:.3g}, jitter {r['drag_jitter']:.3g}, "
                     f"mean dragZ {r['drag_mean']:.3g} N")
        if "cells_near_switch" in r:
            parts.append(f"{100 * r['cells_near_switch']:.0f} % of occupied cells within 0.05 of alpha 0.8")
    if "dt/tau" in r and "tau_stokes" in r:
        parts.append(f"tau_Stokes {r['tau_stokes']:.3g} s")
    if r.get("failures"):
        parts.append("**" + "; ".join(r["failures"]) + "**")
    if r.get("status") in ("refused", "crashed", "timeout", "setup failed", "not run") and r.get("message"):
        parts.append("message: " + r["message"].replace("\n", " / ").replace("|", "/")[:300])
    return "; ".join(parts)


def table(results):
    lines = ["| case | voidage / interp. | completed | fluid fraction min / max | max particle speed m/s | "
             "NaN/Inf | volume error (log / fields) | momentum balance | wall s | ok | notes |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        status = {"completed": "yes", "refused": "refused up front"}.get(r.get("status"), r.get("status"))
        vol = f"{g(r.get('vol_err_csv'), '.1e')} / {g(r.get('vol_err_fields'), '.1e')}"
        lines.append(
            f"| {r['name']} | {r['model']} / {r['interpolation']} | {status} | "
            f"{g(r.get('alpha_min'), '.4f')} / {g(r.get('alpha_max'), '.4f')} | {g(r.get('vmax'))} | "
            f"{r.get('nan', '-')} | {vol} | {g(r.get('mom_err'), '.1e')} | {g(r.get('wall'), '.1f')} | "
            f"{'yes' if r.get('ok') else 'NO'} | {notes(r)} |")
    return "\n".join(lines)


def select(args):
    cases = [c for c in CASES if c.ci] if args.ci else list(CASES)
    if args.only:
        wanted = [w.strip() for w in args.only.split(",") if w.strip()]
        chosen = []
        for c in CASES:
            if any(c.name == w or (w.endswith("*") and c.name.startswith(w[:-1])) for w in wanted):
                chosen.append(c)
        missing = [w for w in wanted if not any(c.name == w or (w.endswith("*") and c.name.startswith(w[:-1]))
                                                for c in CASES)]
        if missing:
            sys.exit(f"stress_matrix.py: unknown case(s) {missing}; --list shows them")
        cases = [c for c in chosen if c in cases] if args.ci else chosen
    return cases


def run_matrix(cases, work=None, timeout=900, progress=True):
    """Runs the cases (list of Case) and returns (results, total wall seconds, setup seconds)."""
    own = work is None
    work = Path(work or tempfile.mkdtemp(prefix="stress_matrix_"))
    work.mkdir(parents=True, exist_ok=True)
    bases = Bases(work)
    results = []
    t0 = time.time()
    try:
        for i, c in enumerate(cases):
            try:
                r = run_case(c, work, bases, timeout)
            except Exception as e:  # noqa: BLE001 - a tool error is one failed row, not the end
                r = {"name": c.name, "group": c.group, "model": c.model, "np": c.np, "note": c.note,
                     "interpolation": c.interpolation or MODELS[c.model][1], "status": "tool error",
                     "message": repr(e)[-400:], "failures": ["tool error"], "ok": False}
            results.append(r)
            if progress:
                print(f"[{i + 1}/{len(cases)}] {c.name}: {r.get('status')} "
                      f"{'ok' if r.get('ok') else 'FAIL ' + '; '.join(r.get('failures', []))} "
                      f"({r.get('wall', 0):.1f} s)", file=sys.stderr, flush=True)
    finally:
        if own:
            shutil.rmtree(work, ignore_errors=True)
    return results, time.time() - t0, bases.seconds


MARKDOWN_BEGIN, MARKDOWN_END = "<!-- stress-matrix:begin -->", "<!-- stress-matrix:end -->"


def write_markdown(path, table_text):
    """Writes the table between the stress-matrix markers of `path`, keeping the hand-written
    text around them (docs/robustness.md), with the block writer the profiling tools use."""
    block = f"{MARKDOWN_BEGIN}\n{table_text}\n{MARKDOWN_END}"
    case_profile.replace_block(str(path), MARKDOWN_BEGIN, MARKDOWN_END, block)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ci", action="store_true", help="the CI subset")
    ap.add_argument("--only", help="comma-separated case names (NAME* = prefix)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--keep", help="run folder to keep (default: a temporary folder, removed)")
    ap.add_argument("--json", help="write the results as JSON")
    ap.add_argument("--markdown", help="write the table (with the command and date) to this file")
    ap.add_argument("--timeout", type=float, default=900, help="per-case solver timeout, s")
    args = ap.parse_args(argv)
    if args.list:
        for c in CASES:
            print(f"{c.name:34s} {'ci ' if c.ci else '   '} {c.group}: {c.note or ''}")
        return 0
    if not SOLVER.is_file():
        sys.exit(f"stress_matrix.py: {SOLVER} not built (bash scripts/setup.sh)")
    cases = select(args)
    results, total, setup = run_matrix(cases, args.keep, args.timeout)
    text = table(results)
    command = "tools/stress_matrix.py " + " ".join(argv if argv is not None else sys.argv[1:])
    head = (f"Command: `{command.strip()}`, {time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores "
            f"(shared with other work), {len(results)} cases in {total:.0f} s "
            f"(of which {setup:.0f} s preparing the tutorial bases).")
    print(head + "\n\n" + text)
    if args.markdown:
        write_markdown(Path(args.markdown), head + "\n\n" + text)
    if args.json:
        Path(args.json).write_text(json.dumps({"command": command, "total_s": total, "setup_s": setup,
                                               "results": results}, indent=1, default=str))
    return 0 if all(r.get("ok") for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
