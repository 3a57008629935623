"""The paper's main case, CI-sized (tutorials/binarySegregation --ci: 1.5 m pipe, 1.2 s, the same
physics): fine 5 mm particles below coarse 10 mm ones, lifted by water at u0 = 1 m/s, with the
diffusion voidage. Asserts the qualitative findings a short run can show."""
import pytest

from conftest import allrun, coupling_rows


@pytest.fixture(scope="module")
def ci_run(tmp_path_factory):
    case = tmp_path_factory.mktemp("binary_ci")
    return case, allrun("binarySegregation", case, "--ci")


def test_the_fill_has_the_paper_counts_and_fraction(ci_run):
    _, s = ci_run
    assert s["checks"]["fill_within_5pct"]["pass"], s["fill"]


def test_fines_overtake_the_coarse_group(ci_run):
    _, s = ci_run
    c = s["checks"]["fines_overtake_coarse"]
    assert c["pass"], c


def test_contact_forces_rise_when_the_groups_meet(ci_run):
    _, s = ci_run
    c = s["checks"]["sigma_col_rises"]
    assert c["pass"], c


def test_particles_and_volume_are_conserved(ci_run):
    case, s = ci_run
    assert s["checks"]["particle_count_conserved_while_none_left"]["pass"]
    assert s["checks"]["volume_conserved"]["pass"], s["checks"]["volume_conserved"]
    for r in coupling_rows(case / "CFD"):
        assert r["nLost"] == 0
        held = r["fieldSolidVolume"] + r["clippedVolume"]
        assert held == pytest.approx(r["solidVolume"], rel=1e-9)


def test_the_dem_sampled_contact_force_is_written_and_close_to_the_step_average(ci_run):
    # sigmaColDem averages |f_c| over the DEM steps of each CFD step (fix contactForceDem);
    # sigmaCol takes |.| of the f_c the momentum balance leaves over the step. Only the first is
    # the contact force alone: the second also carries the balance's residual (with this case's
    # implicit drag, the drag the DEM applied less the one computed at the old velocity; it is
    # 0.3-4 at start-up while no particle touches another). So no ordering must hold. At d_f =
    # 5 mm contacts outlast a CFD step and the two agree closely: means over t/t_p >= 2 measured
    # 0.96 x sigmaCol (all, fine, coarse; 0.97-1.00 with the explicit drag). The bound 0.9 allows
    # 2.5 times that shortfall and fails a lost export (zeros). The upper bound 1.5 is a sanity
    # check, not a law: a weight or fluid force left in f_c adds about 2 (|m g| / buoyant weight)
    # per particle; the within-step cancellation it leaves room for raised the fines 1.28x at 2 mm.
    import math
    case, s = ci_run
    rows = coupling_rows(case / "CFD", "diagnostics.csv")
    for tag in ("0", "1", "all"):
        values = [r["sigmaColDem_" + tag] for r in rows]
        assert all(math.isfinite(v) and v >= 0 for v in values), tag
    dem = s["sigma_col_dem"]
    assert dem["mean_all"] >= 0.9 * s["sigma_col_mean_all"], (dem, s["sigma_col_mean_all"])
    assert dem["mean_all"] <= 1.5 * s["sigma_col_mean_all"], (dem, s["sigma_col_mean_all"])
    for c in ("fine", "coarse"):
        assert 0.9 * s["sigma_col_mean"][c] <= dem["mean"][c] <= 1.5 * s["sigma_col_mean"][c], \
            (c, dem, s["sigma_col_mean"])
