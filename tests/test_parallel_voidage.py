"""Every voidage model gives the serial field on two MPI ranks (issue 3: to 1e-10), with the
particles of the 2 mm fluidised bed spread over both sub-domains, after one coupling step."""
import re
import shutil

import pytest

from conftest import SOLVER, point_dem_scripts_at_repo, run
from test_bad_input import edit

MODELS = {
    "centre": "",
    "divided": "dividedProps { alphaMin 0.3; }",
    "diffusion": "diffusionProps { alphaMin 0.3; bandwidth 1.5; sizeRatioThreshold 0.2; form conservative; }",
    "diffusion-paper": "diffusionProps { alphaMin 0.3; bandwidth 1.5; form paper; smoothExchange yes; }",
}


def internal_field(path):
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<scalar>\s+(\d+)\s*\(([^)]*)\)", text)
    if m:
        values = [float(v) for v in m.group(2).split()]
        assert len(values) == int(m.group(1))
        return values
    m = re.search(r"internalField\s+uniform\s+(\S+);", text)
    return [float(m.group(1))]


def one_step_case(prepared_bed, folder, model):
    case = folder / "bed"
    shutil.copytree(prepared_bed, case, symlinks=True)
    point_dem_scripts_at_repo(case)
    cfd = case / "CFD"
    name = model.split("-")[0]
    edit(cfd / "constant" / "couplingProperties", r"^voidFractionModel\s+\w+;",
         f"voidFractionModel {name};\n{MODELS[model]}")
    edit(cfd / "system" / "runControl", r"^endTime\s+[^;]+;", "endTime 0.0001;")
    edit(cfd / "system" / "runControl", r"^writeInterval\s+[^;]+;", "writeInterval 0.0001;")
    edit(cfd / "system" / "controlDict", r"^writePrecision\s+\d+;", "writePrecision 17;")
    return cfd


@pytest.mark.parametrize("model", sorted(MODELS))
def test_two_ranks_give_the_serial_voidage(prepared_bed, tmp_path, model):
    serial = one_step_case(prepared_bed, tmp_path / "serial", model)
    run([str(SOLVER)], cwd=serial, timeout=600)
    parallel = one_step_case(prepared_bed, tmp_path / "np2", model)
    run(["decomposePar", "-force"], cwd=parallel)
    run(["mpirun", "-np", "2", str(SOLVER), "-parallel"], cwd=parallel, timeout=600)
    run(["reconstructPar", "-latestTime"], cwd=parallel)
    a = internal_field(serial / "0.0001" / "voidfraction")
    b = internal_field(parallel / "0.0001" / "voidfraction")
    assert len(a) == len(b) == 768
    assert min(a) < 0.7, "the bed is not in the field"
    assert max(abs(x - y) for x, y in zip(a, b)) < 1e-10
