"""Every voidage model gives the serial field on two MPI ranks (issue 3: to 1e-10), with the
particles of the 2 mm fluidised bed spread over both sub-domains, after one coupling step; and
on three ranks of an irregular split, whose processor faces run in every direction."""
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


def internal_vectors(path):
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<vector>\s+(\d+)\s*\((.*?)\n\)", text, re.S)
    return [tuple(map(float, v.split())) for v in re.findall(r"\(([^()]*)\)", m.group(2))]


def irregular_split(cfd, ranks):
    """decomposePar's manual method: blocks of about two cells coloured (i + j + k) mod ranks,
    so every rank's part is non-convex and most cells lie next to another rank."""
    run(["postProcess", "-func", "writeCellCentres", "-time", "0"], cwd=cfd)
    centres = internal_vectors(cfd / "0" / "C")
    for name in ("C", "Cx", "Cy", "Cz"):
        (cfd / "0" / name).unlink(missing_ok=True)
    low = [min(c[a] for c in centres) for a in range(3)]
    block = (max(c[2] for c in centres) - low[2]) / 12
    owner = [int(sum((c[a] - low[a]) // block for a in range(3))) % ranks for c in centres]
    (cfd / "constant" / "cellDecomposition").write_text(
        "FoamFile { version 2.0; format ascii; class labelList; object cellDecomposition; }\n"
        f"{len(owner)}\n(\n" + "\n".join(map(str, owner)) + "\n)\n")
    edit(cfd / "system" / "decomposeParDict", r"^numberOfSubdomains\s+\d+;", f"numberOfSubdomains {ranks};")
    edit(cfd / "system" / "decomposeParDict", r"^method\s+\w+;",
         'method manual;\nmanualCoeffs { dataFile "cellDecomposition"; }')
    return owner


@pytest.mark.parametrize("model", ["divided", "diffusion"])
def test_an_irregular_three_rank_split_gives_the_serial_voidage(prepared_bed, tmp_path, model):
    # divided's point walk used to stop at a processor face: a satellite point in a part of its
    # own rank reached past another rank's cells was found by no rank (0.036 off in alpha_f).
    cases = {}
    for name in ("serial", "np3"):
        cfd = one_step_case(prepared_bed, tmp_path / name, model)
        edit(cfd / "constant" / "couplingProperties", r"^interpolationModel\s+\w+;",
             "interpolationModel sizeWeighted;")
        cases[name] = cfd
    run([str(SOLVER)], cwd=cases["serial"], timeout=600)
    owner = irregular_split(cases["np3"], 3)
    assert min(owner.count(r) for r in range(3)) > 200
    run(["decomposePar", "-force"], cwd=cases["np3"])
    run(["mpirun", "--oversubscribe", "-np", "3", str(SOLVER), "-parallel"], cwd=cases["np3"], timeout=900)
    run(["reconstructPar", "-latestTime"], cwd=cases["np3"])
    a = internal_field(cases["serial"] / "0.0001" / "voidfraction")
    b = internal_field(cases["np3"] / "0.0001" / "voidfraction")
    assert len(a) == len(b) == 768 and min(a) < 0.7
    assert max(abs(x - y) for x, y in zip(a, b)) < 1e-10


def test_three_ranks_in_a_row_give_the_serial_voidage(prepared_bed, tmp_path):
    """simple (1 1 3): the middle rank has two processor patches, the others one. The start-up
    check of the voidfraction boundaries reduced over every patch, processor ones included, so
    the ranks' reductions paired up wrongly and the run hung (settlingSphere --np 3)."""
    serial = one_step_case(prepared_bed, tmp_path / "serial", "diffusion")
    run([str(SOLVER)], cwd=serial, timeout=600)
    stacked = one_step_case(prepared_bed, tmp_path / "np3", "diffusion")
    edit(stacked / "system" / "decomposeParDict", r"^numberOfSubdomains\s+\d+;", "numberOfSubdomains 3;")
    edit(stacked / "system" / "decomposeParDict", r"\bn\s+\(2 1 1\);", "n (1 1 3);")
    run(["decomposePar", "-force"], cwd=stacked)
    run(["mpirun", "--oversubscribe", "-np", "3", str(SOLVER), "-parallel"], cwd=stacked, timeout=300)
    run(["reconstructPar", "-latestTime"], cwd=stacked)
    a = internal_field(serial / "0.0001" / "voidfraction")
    b = internal_field(stacked / "0.0001" / "voidfraction")
    assert len(a) == len(b) == 768 and min(a) < 0.7
    assert max(abs(x - y) for x, y in zip(a, b)) < 1e-10
