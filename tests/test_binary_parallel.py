"""The CI-sized binary pipe on two MPI ranks against the serial run (issue 6, item 4): the same
fill, 0.1 s (200 coupling steps), diffusion voidage with sizeWeighted interpolation. The
tutorial splits the pipe across its axis (decomposeParDict `simple`, 2 1 1: the plane x = 0), so
each rank holds half of both groups and particles cross the processor plane all the time; the
diffusion and the size-weighted stencils reach across it.

Tolerances: the first step is the same computation up to the order of the MPI sums (1e-9), the
second agrees to 1e-6 (the total force, a small difference of drag and pressure force, differs
by 1.2e-4 at the third); later LIGGGHTS' contact sums, ordered differently on two ranks, let the particle paths drift
apart as in any DEM run, so the diagnostics are compared as averages over the run (2 %), the
group fronts to 1 mm."""
import subprocess

import pytest

from conftest import ROOT, coupling_rows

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
        tolerance = 1e-9 if step == 0 else 1e-6
        for key in ("solidVolume", "fieldSolidVolume", "dragZ", "forceZ", "alphaMin"):
            assert b[key] == pytest.approx(a[key], rel=tolerance, abs=1e-15), (t, key)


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

    for key in ("sigmaPf_0", "sigmaPf_1", "sigmaCol_all", "wAxial_0", "wAxial_1"):
        assert mean(parallel, key) == pytest.approx(mean(serial, key), rel=0.02), key
    for key in ("front_0", "rear_0", "front_1", "rear_1"):
        assert parallel[-1][key] == pytest.approx(serial[-1][key], abs=1e-3), key
