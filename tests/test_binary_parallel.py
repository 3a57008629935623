"""The CI-sized binary pipe on two MPI ranks against the serial run (issue 6, item 4): the same
fill, 0.1 s (200 coupling steps), diffusion voidage with sizeWeighted interpolation. The
tutorial splits the pipe across its axis (decomposeParDict `simple`, 2 1 1: the plane x = 0), so
each rank holds half of both groups and particles cross the processor plane all the time; the
diffusion and the size-weighted stencils reach across it.

Tolerances: the first step is the same computation up to the order of the MPI sums (1e-9). At
the second the drag agrees to 1e-6 and the total force, a small difference of drag and pressure
force, to 1e-5: the pressure solve's smoother sweeps each rank's cells apart, so the split run
converges to other round-off within the solver tolerance (measured 1.85e-6 with the GaussSeidel
smoother, 1.7e-7 with DICGaussSeidel; 1.2e-4 at the third step). Later LIGGGHTS' contact sums,
ordered differently on two ranks, let the particle paths drift apart as in any DEM run, so the
diagnostics are compared as averages over the run, each to a tolerance set by how far equally
valid runs spread (24 Dec: serial and two ranks, with either smoother, and the crossed split,
five runs): the fluid force on the coarse group, sigmaPf_1, and the contact force on all
particles, sigmaCol_all, spread over 5 % and 4 % (the serial runs with the two smoothers alone
differ by 2.3 % and 1.9 %), so 6 %; the fines' sigmaPf_0 and both groups' axial velocities over
about 0.1 %, so 0.5 %; the group fronts to 1 mm (measured 0.12 mm).

A third run splits the fluid mesh the other way (1 2 1, the plane y = 0) while LIGGGHTS keeps
its 2 by 1 by 1 grid, so about half the particles sit in one rank's fluid cells and in the other
rank's DEM: their forces, drag coefficients and fluid velocities reach LIGGGHTS only through the
hand-over's exchange between the ranks (liggghtsCoupling::push). Its first step must agree with
the serial run to round-off, its second to 2e-5 (the pressure solve on another partition)."""
import subprocess

import pytest

from conftest import ROOT, SOLVER, coupling_rows, run

END_TIME = "0.1"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for np in (1, 2):
        case = tmp_path_factory.mktemp(f"binary_np{np}")
        # --ci's qualitative assertions need the full 1.2 s (Allrun then exits 1 after the
        # post-processing); here only the solver's logs count.
        subprocess.run(["bash", str(ROOT / "tutorials" / "binarySegregation" / "Allrun"),
                        "--run-dir", str(case), "--ci", "--end-time", END_TIME, "--np", str(np)],
                       cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, timeout=1200)
        log = (case / "CFD" / "log.cfdDemPisoFoam").read_text()
        assert "\nEnd" in log, f"np {np}: the solver did not finish:\n{log[-3000:]}"
        out[np] = case / "CFD"
    case = tmp_path_factory.mktemp("binary_np2_crossed")
    run(["bash", str(ROOT / "tutorials" / "binarySegregation" / "Allrun"), "--run-dir", str(case),
         "--ci", "--end-time", END_TIME, "--np", "2", "--prepare-only"], cwd=ROOT)
    cfd = case / "CFD"
    decompose = cfd / "system" / "decomposeParDict"
    text = decompose.read_text()
    assert "(2 1 1)" in text
    decompose.write_text(text.replace("(2 1 1)", "(1 2 1)"))
    run(["decomposePar", "-force"], cwd=cfd, timeout=300)
    run(["mpirun", "-np", "2", str(SOLVER), "-parallel"], cwd=cfd, timeout=1200)
    out["crossed"] = cfd
    return out


def by_time(rows):
    return {round(r["time"], 6): r for r in rows}


def test_every_step_is_logged_by_both(runs):
    serial, parallel = (by_time(coupling_rows(runs[n])) for n in (1, 2))
    assert sorted(serial) == sorted(parallel)
    assert len(serial) >= 199


def test_the_first_steps_agree_to_round_off(runs):
    # Step 1 is the same computation up to the order of the MPI sums; from step 2 on the DEM's
    # contact sums, ordered differently on two ranks, enter (measured 2e-8 in the drag at step 2).
    serial, parallel = (by_time(coupling_rows(runs[n])) for n in (1, 2))
    for step, t in enumerate(sorted(serial)[:2]):
        a, b = serial[t], parallel[t]
        for key in ("solidVolume", "fieldSolidVolume", "dragZ", "forceZ", "alphaMin"):
            tolerance = 1e-9 if step == 0 else 1e-5 if key == "forceZ" else 1e-6
            assert b[key] == pytest.approx(a[key], rel=tolerance, abs=1e-15), (t, key)


def test_crossed_fluid_and_dem_splits_hand_the_forces_over(runs):
    # LIGGGHTS splits along x whatever the fluid mesh does: the splits do cross.
    assert "2 by 1 by 1 MPI processor grid" in (runs["crossed"] / "log.liggghts").read_text()
    serial, crossed = (by_time(coupling_rows(runs[n])) for n in (1, "crossed"))
    assert sorted(serial) == sorted(crossed)
    # The particles of step 1 have moved under the forces handed over at the start: with the
    # rows from the other rank left out (checked), step 1's total drag is off by 7.5 %. Step 2
    # (2e-5) also carries the pressure solve on another partition of the mesh, which converges
    # to other round-off (measured 3.3e-6 in forceZ, the small difference of drag and pressure
    # force).
    for step, t in enumerate(sorted(serial)[:2]):
        a, b = serial[t], crossed[t]
        tolerance = 1e-9 if step == 0 else 2e-5
        for key in ("solidVolume", "fieldSolidVolume", "dragZ", "forceZ", "alphaMin"):
            assert b[key] == pytest.approx(a[key], rel=tolerance, abs=1e-15), (t, key)
    for r in crossed.values():
        assert r["nLost"] == 0


def test_volume_is_held_on_both_ranks_every_step(runs):
    for n in (1, 2):
        for r in coupling_rows(runs[n]):
            assert r["nLost"] == 0
            held = r["fieldSolidVolume"] + r["clippedVolume"]
            assert held == pytest.approx(r["solidVolume"], rel=1e-9), (n, r["time"])


def test_diagnostics_agree_over_the_run(runs):
    serial, parallel = (coupling_rows(runs[n], "diagnostics.csv") for n in (1, 2))
    assert len(serial) == len(parallel)

    def mean(rows, key):
        return sum(r[key] for r in rows) / len(rows)

    tolerance_of = {"sigmaPf_0": 0.005, "sigmaPf_1": 0.06, "sigmaCol_all": 0.06,
                    "wAxial_0": 0.005, "wAxial_1": 0.005}
    for key, tolerance in tolerance_of.items():
        assert mean(parallel, key) == pytest.approx(mean(serial, key), rel=tolerance), key
    for key in ("front_0", "rear_0", "front_1", "rear_1"):
        assert parallel[-1][key] == pytest.approx(serial[-1][key], abs=1e-3), key
