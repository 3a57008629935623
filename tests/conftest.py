"""Shared fixtures of the end-to-end tests: real OpenFOAM v1912 + LIGGGHTS 3.8.0 runs of the
project's solver on the tutorials' cases, each in its own temporary run folder."""
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOLVER = ROOT / "build" / "bin" / "cfdDemPisoFoam"
PYTHON = "/usr/bin/python3"


def environment():
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    env["PATH"] = f"{SOLVER.parent}:{env['PATH']}"
    env["OMPI_ALLOW_RUN_AS_ROOT"] = "1"
    env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] = "1"
    env["REPO_ROOT"] = str(ROOT)
    return env


def run(cmd, cwd, timeout=1800, check=True):
    """Runs a command, returning (returncode, combined output); fails the test with the tail of
    the output when check is set and the command fails."""
    proc = subprocess.run(cmd, cwd=cwd, env=environment(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, errors="replace", timeout=timeout)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout[-4000:]}")
    return proc.returncode, proc.stdout


def allrun(tutorial, run_dir, *args):
    """Runs tutorials/<tutorial>/Allrun into run_dir and returns its results/summary.json."""
    run(["bash", str(ROOT / "tutorials" / tutorial / "Allrun"), "--run-dir", str(run_dir), *args],
        cwd=ROOT)
    return json.loads((Path(run_dir) / "results" / "summary.json").read_text())


def csv_rows(path):
    lines = Path(path).read_text().split("\n")
    header = lines[0].split(",")
    return [dict(zip(header, map(float, line.split(",")))) for line in lines[1:] if line.strip()]


def coupling_rows(case_cfd, name="coupling.csv"):
    """The solver's per-step log (coupling.csv or diagnostics.csv) of every start time, in time
    order, as a list of dicts of floats."""
    folder = Path(case_cfd) / "postProcessing" / "cfdDemCoupling"
    starts = sorted((p for p in folder.iterdir() if (p / name).is_file()), key=lambda p: float(p.name))
    return [row for start in starts for row in csv_rows(start / name)]


@pytest.fixture(scope="session")
def prepared_bed(tmp_path_factory):
    """A fluidised-bed case with mesh and DEM bed made, the coupled run not started."""
    case = tmp_path_factory.mktemp("prepared_bed")
    run(["bash", str(ROOT / "tutorials" / "fluidisedBed" / "Allrun"), "--run-dir", str(case),
         "--short", "--prepare-only"], cwd=ROOT)
    return case


@pytest.fixture
def bed_copy(prepared_bed, tmp_path):
    """A private copy of the prepared bed that a test may edit."""
    case = tmp_path / "bed"
    shutil.copytree(prepared_bed, case, symlinks=True)
    point_dem_scripts_at_repo(case)
    return case


def point_dem_scripts_at_repo(case):
    """The DEM parameters name liggghts-case/ by a path relative to the case; a copied case sits
    elsewhere, so point it at the repository's folder."""
    params = Path(case) / "DEM" / "parameters.lmp"
    lines = [f"variable lcase string {ROOT / 'liggghts-case'}" if l.startswith("variable lcase") else l
             for l in params.read_text().split("\n")]
    params.write_text("\n".join(lines))
