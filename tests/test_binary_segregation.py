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
