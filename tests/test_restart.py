"""A run stopped at a written time and continued from it (startFrom latestTime) gives the
uninterrupted run's coupling results: the DEM restart and the CFD fields are written at the same
instants, and nothing the first part wrote is overwritten."""
import re
import shutil

import pytest

from conftest import SOLVER, coupling_rows, csv_rows, point_dem_scripts_at_repo, run
from test_bad_input import edit


def set_times(cfd, end, write):
    edit(cfd / "system" / "runControl", r"^endTime\s+[^;]+;", f"endTime {end};")
    edit(cfd / "system" / "runControl", r"^writeInterval\s+[^;]+;", f"writeInterval {write};")


def inlet_pressure(cfd):
    rows = []
    for f in sorted((cfd / "postProcessing" / "inletAverages").glob("*/surfaceFieldValue.dat")):
        for line in f.read_text().splitlines():
            if line.strip() and not line.startswith("#"):
                t, p = line.split()[:2]
                rows.append((float(t), float(p)))
    return dict(rows)


@pytest.fixture(scope="module")
def runs(prepared_bed, tmp_path_factory):
    whole = tmp_path_factory.mktemp("whole") / "bed"
    split = tmp_path_factory.mktemp("split") / "bed"
    for case in (whole, split):
        shutil.copytree(prepared_bed, case, symlinks=True)
        point_dem_scripts_at_repo(case)
    set_times(whole / "CFD", 0.04, 0.02)
    run([str(SOLVER)], cwd=whole / "CFD")
    set_times(split / "CFD", 0.02, 0.02)
    run([str(SOLVER)], cwd=split / "CFD")
    first_part = (split / "CFD" / "postProcessing" / "cfdDemCoupling" / "0" / "coupling.csv").read_text()
    set_times(split / "CFD", 0.04, 0.02)
    edit(split / "CFD" / "system" / "controlDict", r"^startFrom\s+\w+;", "startFrom latestTime;")
    _, log = run([str(SOLVER)], cwd=split / "CFD")
    return whole / "CFD", split / "CFD", first_part, log


def test_continued_run_reads_the_dem_restart_of_its_start_time(runs):
    _, split, _, log = runs
    assert re.search(r"Continuing the DEM from .*liggghts\.restart\.0\.02", log)
    assert (split.parent / "DEM" / "restart" / "liggghts.restart.0.04").is_file()


def test_nothing_written_by_the_first_part_is_lost(runs):
    _, split, first_part, _ = runs
    folder = split / "postProcessing" / "cfdDemCoupling"
    assert (folder / "0" / "coupling.csv").read_text() == first_part
    assert (folder / "0.02" / "coupling.csv").is_file()


def test_continued_run_matches_the_uninterrupted_one(runs):
    whole, split, _, _ = runs
    a = {r["time"]: r for r in coupling_rows(whole)}
    b = {r["time"]: r for r in coupling_rows(split)}
    first = {r["time"]: r for r in csv_rows(split / "postProcessing" / "cfdDemCoupling" / "0" / "coupling.csv")}
    assert a[0.04]["nParticles"] == b[0.04]["nParticles"] == a[0.0001]["nParticles"]
    # Before the restart the two runs are the same computation, to the last digit.
    assert a[0.02]["dragZ"] == first[0.02]["dragZ"]
    # After it they start from the same state: the DEM restart carries the force and torque of
    # the last DEM step (with LIGGGHTS' backward-Euler drag increment, which a run set up from a
    # restart would otherwise lack), the pushed arrays come from the restart and the fields are
    # written with 17 digits (docs/models.md, "Continuing a run"). Measured: the bed drag within
    # 3e-6 at the first step after the restart (3.4e-4 without the stored forces) and 1e-4 at
    # the end, as the contact sums' round-off grows. Asserted: 1e-4 at the first step, 0.1 % at
    # the end, the inlet pressure averaged over the last 5 ms within 2 %.
    t1 = min(t for t in b if t > 0.02)
    assert b[t1]["dragZ"] == pytest.approx(a[t1]["dragZ"], rel=1e-4)
    assert b[0.04]["dragZ"] == pytest.approx(a[0.04]["dragZ"], rel=1e-3)
    pa, pb = inlet_pressure(whole), inlet_pressure(split)
    window = [t for t in pa if t > 0.035]
    mean_a = sum(pa[t] for t in window) / len(window)
    mean_b = sum(pb[t] for t in window) / len(window)
    assert mean_b == pytest.approx(mean_a, rel=0.02)
