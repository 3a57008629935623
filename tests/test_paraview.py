"""The run's output opens in VTK's readers (the ones ParaView uses): the fluid fields through the
OpenFOAM reader, the particles with their fluid force through the legacy VTK reader and the
time-series file of tools/particles_series.py."""
import json

import pytest

from conftest import ROOT, SOLVER, coupling_rows, run
from test_bad_input import edit

vtk = pytest.importorskip("vtk")


@pytest.fixture(scope="module")
def short_run(prepared_bed, tmp_path_factory):
    import shutil
    from conftest import point_dem_scripts_at_repo
    case = tmp_path_factory.mktemp("paraview") / "bed"
    shutil.copytree(prepared_bed, case, symlinks=True)
    point_dem_scripts_at_repo(case)
    cfd = case / "CFD"
    edit(cfd / "system" / "runControl", r"^endTime\s+[^;]+;", "endTime 0.01;")
    edit(cfd / "system" / "runControl", r"^writeInterval\s+[^;]+;", "writeInterval 0.005;")
    edit(case / "DEM" / "parameters.lmp", r"^variable dumpEvery .*$", "variable dumpEvery equal 500")
    run([str(SOLVER)], cwd=cfd, timeout=600)
    run(["/usr/bin/python3", str(ROOT / "tools" / "particles_series.py"), "../DEM/post/bed", "--dt", "1e-5"],
        cwd=cfd)
    return case


def test_particles_open_with_their_fluid_force(short_run):
    series = json.loads((short_run / "DEM" / "post" / "bed.vtk.series").read_text())
    times = [f["time"] for f in series["files"]]
    assert times == pytest.approx([0.0, 0.005, 0.01])
    rows = {round(r["time"], 6): r for r in coupling_rows(short_run / "CFD")}
    reader = vtk.vtkPolyDataReader()
    reader.SetFileName(str(short_run / "DEM" / "post" / series["files"][-1]["name"]))
    reader.ReadAllScalarsOn()
    reader.ReadAllVectorsOn()
    reader.ReadAllFieldsOn()
    reader.Update()
    particles = reader.GetOutput()
    assert particles.GetNumberOfPoints() == rows[0.01]["nParticles"]
    data = particles.GetPointData()
    names = {data.GetArrayName(i) for i in range(data.GetNumberOfArrays())}
    assert {"v", "f", "radius", "f_dragforce[1-3]"} <= names
    force = data.GetArray("f_dragforce[1-3]")
    fz = sum(force.GetTuple3(i)[2] for i in range(force.GetNumberOfTuples()))
    # The fluid force acting during the DEM run that ends at t = 0.01 s was computed at the
    # previous CFD step (0.0099 s); the dump stores it as float32.
    assert fz == pytest.approx(rows[0.0099]["forceZ"], rel=1e-4)


def test_fluid_fields_open_in_the_openfoam_reader(short_run):
    cfd = short_run / "CFD"
    (cfd / "case.foam").write_text("")
    reader = vtk.vtkOpenFOAMReader()
    reader.SetFileName(str(cfd / "case.foam"))
    reader.UpdateInformation()
    reader.EnableAllCellArrays()
    times = reader.GetTimeValues()
    assert [times.GetValue(i) for i in range(times.GetNumberOfValues())] == pytest.approx([0, 0.005, 0.01])
    reader.UpdateTimeStep(0.01)
    reader.Update()
    internal = reader.GetOutput().GetBlock(0)
    assert internal.GetNumberOfCells() == 768
    cells = internal.GetCellData()
    for name in ("voidfraction", "U", "p", "Us", "Ksl"):
        assert cells.GetArray(name) is not None, name
    lo, hi = cells.GetArray("voidfraction").GetRange()
    row = {round(r["time"], 6): r for r in coupling_rows(cfd)}[0.01]
    assert lo == pytest.approx(row["alphaMin"], abs=1e-7) and hi <= 1.0
