"""voidageAccuracyFoam end to end (issue 3, the accuracy tool on an OpenFOAM mesh through the
bridge): a small uniform blockMesh box with a jittered FCC packing at solid fraction 0.5 and
d/h = 2, checked against values computed here from the packing file alone. About 5 s."""
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run

sys.path.insert(0, str(ROOT / "tools"))
import voidage_accuracy_openfoam as vao  # noqa: E402  (the driver's case writer)

UTILITY = ROOT / "build" / "bin" / "voidageAccuracyFoam"
N, H = 12, 1e-3          # 12^3 cubic cells of 1 mm
D = 2 * H                # d/h = 2
PHI = 0.5
ALPHA_MIN = 0.01


def fcc_packing(seed=7):
    """A 4 x 4 x 4 FCC lattice filling the box (a = 3 h, nearest neighbours 1.06 d apart) with
    random vacancies down to solid fraction PHI, each sphere moved by at most 0.03 d: no two
    spheres overlap."""
    a = N * H / 4
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    grid = np.array([[i, j, l] for i in range(4) for j in range(4) for l in range(4)]) * a
    sites = (grid[:, None, :] + basis[None, :, :]).reshape(-1, 3) + 0.25 * a
    rng = np.random.default_rng(seed)
    keep = int(round(PHI * (N * H) ** 3 / (np.pi / 6 * D ** 3)))
    centres = sites[rng.permutation(len(sites))[:keep]]
    step = rng.normal(size=centres.shape)
    step *= (0.03 * D * rng.random(len(centres)) ** (1 / 3) / np.linalg.norm(step, axis=1))[:, None]
    return centres + step


def read_field(path):
    """internalField of an ascii volScalarField."""
    text = Path(path).read_text()
    body = text[text.index("internalField"):]
    if body.split()[1] == "uniform":
        return np.full(N ** 3, float(body.split()[2].rstrip(";")))
    start = body.index("(") + 1
    return np.array(body[start:body.index(")")].split(), dtype=float)


def quadrature(centres, m):
    """Sphere-cell overlap by an m^3 midpoint grid over each sphere's bounding cube, points
    outside the box dropped, each sphere scaled to its volume (cell index i + n (j + n k))."""
    r = D / 2
    u = -r + (np.arange(m) + 0.5) * (D / m)
    offsets = np.stack(np.meshgrid(u, u, u, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = offsets[np.sum(offsets ** 2, axis=1) < r * r]
    solid = np.zeros(N ** 3)
    for x in centres:
        p = x + offsets
        ijk = np.floor(p / H).astype(int)
        inside = np.all((ijk >= 0) & (ijk < N), axis=1)
        cells = ijk[inside] @ np.array([1, N, N * N])
        np.add.at(solid, cells, np.pi / 6 * D ** 3 / inside.sum())
    return solid / H ** 3


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    if not UTILITY.is_file():
        pytest.fail(f"{UTILITY} missing: make -C openfoam-models")
    case = tmp_path_factory.mktemp("voidage_accuracy")
    centres = fcc_packing()
    packing = case / "packing.dat"
    packing.write_text("# test packing: x y z radius (m)\n"
                       + "".join(f"{x!r} {y!r} {z!r} {D / 2!r}\n" for x, y, z in centres))
    # referenceCellSize pins the reference grid to m = 16 (d/(h/8) of the mesh's V^(1/3) may
    # round to 16 + 1 ulp, which ceil makes 17), as the driver does on the uniform box.
    vao.write_case(case, packing, N, H, extra="writeFields yes;\n", repeats=2,
                   reference_cell_size=H)
    run(["blockMesh"], case)
    _, log = run([UTILITY], case, timeout=120)
    rows = {r["configuration"]: r for r in
            vao.read_csv(case / "postProcessing" / "voidageAccuracy" / "results.csv")}
    return {"case": case, "centres": centres, "rows": rows, "log": log}


def test_every_model_conserves_the_particle_volume(result):
    assert set(result["rows"]) == {"centre", "divided", "diffusion", "diffusionPaper"}
    for name, r in result["rows"].items():
        assert float(r["conservation"]) <= 1e-12, name
        assert int(r["particles"]) == len(result["centres"]), name


def test_a_blockmesh_box_is_swept_as_a_grid(result):
    # The serial diffusion recognises the blockMesh box as an (i, j, k) grid and gathers its
    # sweeps by axis; the two-rank run below gives the same numbers.
    assert f"whole-mesh sweeps gathered by axis on the {N} x {N} x {N} grid of cells" \
        in result["log"]


def test_centre_is_host_cell_particle_volume_over_cell_volume(result):
    centres = result["centres"]
    ijk = np.floor(centres / H).astype(int)
    expected = np.zeros(N ** 3)
    np.add.at(expected, ijk @ np.array([1, N, N * N]), np.pi / 6 * D ** 3 / H ** 3)
    field = read_field(result["case"] / "0" / "solidFraction_centre")
    # The field is bounded (alpha_f >= alphaMin); max alpha_p is the value before bounding.
    np.testing.assert_allclose(field, np.minimum(expected, 1 - ALPHA_MIN), rtol=0, atol=1e-12)
    assert float(result["rows"]["centre"]["max_solid"]) == pytest.approx(expected.max(), rel=1e-12)


def test_reference_is_the_sphere_cell_overlap(result):
    exact = read_field(result["case"] / "0" / "exactSolidFraction")
    # Same definition (16^3 grid at d/h = 2, spacing min(d/16, h/8)), computed independently:
    # equal to round-off.
    same = quadrature(result["centres"], 16)
    assert np.max(np.abs(exact - same)) <= 1e-9
    # Against a 4x finer grid: the 16^3 midpoint rule misplaces up to half a layer of points
    # (3/(4 m) of V_p) at each cell face; measured 0.029 RMS in solid fraction here (0.032 on
    # the Rust tool's random packing at solid fraction 0.3, d/h 2), tolerance 0.06.
    fine = quadrature(result["centres"], 64)
    assert np.sqrt(np.mean((exact - fine) ** 2)) <= 0.06
    assert np.sum(exact) * H ** 3 == pytest.approx(len(result["centres"]) * np.pi / 6 * D ** 3,
                                                   rel=1e-12)


def test_reported_rms_is_that_of_the_written_fields(result):
    exact = read_field(result["case"] / "0" / "exactSolidFraction")
    interior = interior_mask()
    for name in ("divided", "diffusion"):
        solid = read_field(result["case"] / "0" / f"solidFraction_{name}")
        rms = np.sqrt(np.mean((solid[interior] - exact[interior]) ** 2))
        assert float(result["rows"][name]["rms_exact"]) == pytest.approx(rms, rel=1e-9), name
        assert int(result["rows"][name]["interior_cells"]) == interior.sum()


def satellite_offsets():
    """divided's 29 points in radii (rust-core/src/voidage/divided.rs, from its definition): the
    centre, then the 6 axis and 8 diagonal directions at (8/29)^(1/3) and, turned by 45 degrees
    about z, at (22/29)^(1/3)."""
    a = 1 / np.sqrt(3)
    axes = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    diagonals = [[sx * a, sy * a, sz * a] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]
    dirs = np.array(axes + diagonals, dtype=float)
    c = s = np.sqrt(0.5)
    turned = np.stack([c * dirs[:, 0] - s * dirs[:, 1], s * dirs[:, 0] + c * dirs[:, 1],
                       dirs[:, 2]], axis=1)
    return np.vstack([[0, 0, 0], (8 / 29) ** (1 / 3) * dirs, (22 / 29) ** (1 / 3) * turned])


def interior_mask(margin=2):
    """The cells at least max(d, h) = 2 cells from every wall."""
    idx = np.arange(N ** 3)
    i, j, k = idx % N, (idx // N) % N, idx // (N * N)
    return np.all([(a >= margin) & (a < N - margin) for a in (i, j, k)], axis=0)


def test_interior_peak_is_that_of_the_model_definitions(result):
    centres, rows = result["centres"], result["rows"]
    interior = interior_mask()
    cell = np.array([1, N, N * N])
    vp = np.pi / 6 * D ** 3 / H ** 3
    centre = np.zeros(N ** 3)
    np.add.at(centre, np.floor(centres / H).astype(int) @ cell, vp)
    # divided: V_p / 29 at each satellite point's cell; a point outside the box goes to the host
    # cell, which is then within d/2 of a wall, so never interior.
    points = (centres[:, None, :] + D / 2 * satellite_offsets()[None, :, :]).reshape(-1, 3)
    ijk = np.floor(points / H).astype(int)
    outside = np.any((ijk < 0) | (ijk >= N), axis=1)
    host = np.repeat(np.floor(centres / H).astype(int), 29, axis=0)
    ijk[outside] = host[outside]
    divided = np.zeros(N ** 3)
    np.add.at(divided, ijk @ cell, vp / 29)
    assert outside.any()  # the FCC lattice's outer spheres cross the walls
    for name, expected in (("centre", centre), ("divided", divided)):
        peak = float(rows[name]["max_solid_interior"])
        assert peak == pytest.approx(expected[interior].max(), rel=1e-12), name
        assert float(rows[name]["max_solid"]) == pytest.approx(expected.max(), rel=1e-12), name
    # Unclipped: the interior peaks of centre (a d/h = 2 sphere in one cell) and divided pass 1.
    assert float(rows["centre"]["max_solid_interior"]) == pytest.approx(vp, rel=1e-12)
    assert float(rows["divided"]["max_solid_interior"]) > 1
    # diffusion's is read from its bounded field, which stays below 1 - alphaMin here.
    for name in ("diffusion", "diffusionPaper"):
        field = read_field(result["case"] / "0" / f"solidFraction_{name}")
        assert float(rows[name]["max_solid_interior"]) == pytest.approx(field[interior].max(),
                                                                         rel=1e-9), name


def test_diffusion_keeps_coarse_particles_below_close_packing(result):
    rows = result["rows"]
    assert float(rows["centre"]["max_solid"]) > 1
    for name in ("diffusion", "diffusionPaper"):
        assert float(rows[name]["max_solid"]) <= 0.74, name
        # The kernel-filtered reference is much closer than the raw one.
        assert float(rows[name]["rms_filtered"]) < 0.5 * float(rows[name]["rms_exact"]), name


def test_bad_input_names_file_and_keyword(result, tmp_path):
    case = tmp_path / "bad"
    vao.write_case(case, tmp_path / "missing.dat", 4, H)
    run(["blockMesh"], case)
    code, log = run([UTILITY], case, check=False)
    assert code != 0 and "missing.dat" in log and "packingFile" in log
    vao.write_case(case, result["case"] / "packing.dat", 4, H, extra="repeat 3;\n")
    code, log = run([UTILITY], case, check=False)
    assert code != 0 and "Unknown keyword 'repeat'" in log and "voidageAccuracyDict" in log


def test_two_ranks_give_the_serial_numbers(result, tmp_path):
    case = tmp_path / "np2"
    shutil.copytree(result["case"], case, ignore=shutil.ignore_patterns("postProcessing", "0"))
    run(["decomposePar", "-force"], case)
    _, log = run(["mpirun", "-np", "2", UTILITY, "-parallel"], case, timeout=120)
    # decomposePar's simple split keeps each rank's cells in (i, j, k) order: a 6 x 12 x 12
    # grid on the master, gathered by axis with its processor faces added after.
    assert ("whole-mesh sweeps gathered by axis on this rank's 6 x 12 x 12 grid of cells, "
            "the processor faces added after") in log
    rows = {r["configuration"]: r for r in
            vao.read_csv(case / "postProcessing" / "voidageAccuracy" / "results.csv")}
    for name, serial in result["rows"].items():
        assert float(rows[name]["conservation"]) <= 1e-12, name
        for key in ("particles", "interior_cells", "clipped_cells"):
            assert rows[name][key] == serial[key], (name, key)
        for key in ("max_solid", "max_solid_interior", "rms_exact", "rms_filtered", "rms_nominal",
                    "rms_exact_nominal"):
            assert float(rows[name][key]) == pytest.approx(float(serial[key]), rel=1e-12, abs=1e-15), \
                (name, key)
