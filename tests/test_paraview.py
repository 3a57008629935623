"""The run's output opens in VTK's readers (the ones ParaView uses): the fluid fields through the
OpenFOAM reader; LIGGGHTS' particle dumps through the legacy VTK reader and the time-series file
of tools/particles_series.py; the solver's own particle files (fluid force, fluid velocity and
fluid fraction at each particle) through the XML PolyData reader and their .pvd series."""
import json

import pytest

from conftest import ROOT, SOLVER, coupling_rows, run
from test_bad_input import edit

vtk = pytest.importorskip("vtk")


def run_short_bed(prepared_bed, tmp_path_factory, name, end_time, write_interval):
    """A copy of the prepared bed run by the solver to end_time, written every write_interval."""
    import shutil
    from conftest import point_dem_scripts_at_repo
    case = tmp_path_factory.mktemp(name) / "bed"
    shutil.copytree(prepared_bed, case, symlinks=True)
    point_dem_scripts_at_repo(case)
    cfd = case / "CFD"
    edit(cfd / "system" / "runControl", r"^endTime\s+[^;]+;", f"endTime {end_time};")
    edit(cfd / "system" / "runControl", r"^writeInterval\s+[^;]+;", f"writeInterval {write_interval};")
    return case


@pytest.fixture(scope="module")
def short_run(prepared_bed, tmp_path_factory):
    case = run_short_bed(prepared_bed, tmp_path_factory, "paraview", 0.01, 0.005)
    cfd = case / "CFD"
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
    # f_dragforce is what the solver pushes besides the implicit drag Ksl (uf - v) that
    # LIGGGHTS evaluates itself (particleDrag implicitMixture): the total fluid force is in the
    # solver's own particle files (next test), not in this dump.


def test_particle_files_of_the_solver_hold_the_coupling_fields(short_run):
    import xml.etree.ElementTree as ET
    cfd = short_run / "CFD"
    folder = cfd / "postProcessing" / "cfdDemCoupling" / "particles"
    series = ET.parse(folder / "particles.pvd").getroot().find("Collection")
    files = {float(d.get("timestep")): d.get("file") for d in series}
    assert sorted(files) == pytest.approx([0.0, 0.005, 0.01])
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(folder / files[0.01]))
    reader.Update()
    particles = reader.GetOutput()
    row = {round(r["time"], 6): r for r in coupling_rows(cfd)}[0.01]
    n = particles.GetNumberOfPoints()
    assert n == row["nParticles"]
    data = particles.GetPointData()
    array = {name: data.GetArray(name) for name in
             ("id", "diameter", "sizeClass", "velocity", "fluidForce", "fluidVelocity",
              "fluidFraction", "processor")}
    assert all(a is not None and a.GetNumberOfTuples() == n for a in array.values()), array
    # Written from the step it belongs to, with 15 digits: the total fluid force is the log's.
    force = [array["fluidForce"].GetTuple3(i) for i in range(n)]
    for c, key in enumerate(("forceX", "forceY", "forceZ")):
        assert sum(f[c] for f in force) == pytest.approx(row[key], rel=1e-9, abs=1e-12)
    fraction = [array["fluidFraction"].GetValue(i) for i in range(n)]
    assert min(fraction) >= row["alphaMin"] - 1e-12 and max(fraction) <= 1.0
    assert {array["sizeClass"].GetValue(i) for i in range(n)} == {0}
    assert {array["processor"].GetValue(i) for i in range(n)} == {0}


@pytest.fixture(scope="module")
def every_step_run(prepared_bed, tmp_path_factory):
    case = run_short_bed(prepared_bed, tmp_path_factory, "paraview_steps", 0.002, 0.0001)
    run([str(SOLVER)], cwd=case / "CFD", timeout=600)
    return case


def test_particle_fluid_velocity_is_the_host_cell_value(every_step_run):
    # With cellValue interpolation the fluid velocity at a particle is U of the cell that holds
    # it, here found independently with VTK's cell locator on the OpenFOAM reader's mesh. The
    # force of the step that ends at t is computed before that step's fluid solve: from U of
    # the previous step, t - deltaT.
    cfd = every_step_run / "CFD"
    particles_file = cfd / "postProcessing" / "cfdDemCoupling" / "particles" / "particles_0.002.vtp"
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(particles_file))
    reader.Update()
    particles = reader.GetOutput()
    fluid_velocity = particles.GetPointData().GetArray("fluidVelocity")
    (cfd / "case.foam").write_text("")
    foam = vtk.vtkOpenFOAMReader()
    foam.SetFileName(str(cfd / "case.foam"))
    foam.UpdateInformation()
    foam.EnableAllCellArrays()
    foam.UpdateTimeStep(0.0019)
    foam.Update()
    mesh = foam.GetOutput().GetBlock(0)
    locator = vtk.vtkCellLocator()
    locator.SetDataSet(mesh)
    locator.BuildLocator()
    U = mesh.GetCellData().GetArray("U")
    values = set()
    for i in range(particles.GetNumberOfPoints()):
        cell = locator.FindCell(particles.GetPoint(i))
        assert cell >= 0
        # The OpenFOAM reader hands the field over as float32.
        assert fluid_velocity.GetTuple3(i) == pytest.approx(U.GetTuple3(cell), abs=1e-12, rel=1e-6)
        values.add(round(U.GetTuple3(cell)[2], 12))
    # A field that varies from cell to cell, or the check could not tell cells apart.
    assert len(values) > 20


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
