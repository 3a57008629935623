"""The paper's validation case (section 1.4): a 15 mm bed of 2 mm spheres in a 27.6 mm pipe,
the inlet velocity ramped through fluidisation (the --short ramp: 0 -> 40 mm/s in 0.6 s).
Real OpenFOAM + LIGGGHTS runs, serial and on two MPI ranks."""
import math

import pytest

from conftest import allrun, coupling_rows


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    case = tmp_path_factory.mktemp("bed_serial")
    return case, allrun("fluidisedBed", case, "--short")


@pytest.fixture(scope="module")
def parallel(tmp_path_factory):
    case = tmp_path_factory.mktemp("bed_np2")
    return case, allrun("fluidisedBed", case, "--short", "--np", "2")


def test_plateau_pressure_drop_is_the_bed_buoyant_weight(serial):
    _, s = serial
    weight = (1 - s["bed_voidage"]) * (s["particle_density_kg_m3"] - s["fluid_density_kg_m3"]) \
        * 9.81 * s["bed_height_m"]
    assert s["bed_buoyant_weight_per_area_Pa"] == pytest.approx(weight, rel=1e-6)
    # Acceptance: within 5 % of the buoyant weight per area.
    assert s["plateau_pressure_drop_Pa"] == pytest.approx(weight, rel=0.05)


def test_fixed_bed_follows_ergun_at_the_bed_voidage(serial):
    _, s = serial
    # Mean relative deviation of the measured dp from Ergun (eq 18) for U < 0.8 u_mf: within 10 %.
    assert s["ergun_rel_error_below_umf"] < 0.10


def test_minimum_fluidisation_velocity_matches_ergun_intersection(serial):
    _, s = serial
    e, d = s["bed_voidage"], s["particle_diameter_m"]
    mu, rho, rho_p = s["fluid_viscosity_Pa_s"], s["fluid_density_kg_m3"], s["particle_density_kg_m3"]
    # Ergun dp/L at u_mf equals the buoyant weight per volume (1-e)(rho_p-rho)g: a quadratic in u.
    a = 1.75 * rho * (1 - e) / (e**3 * d)
    b = 150 * mu * (1 - e) ** 2 / (e**3 * d**2)
    c = -(1 - e) * (rho_p - rho) * 9.81
    u_ergun = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert s["u_mf_ergun_m_s"] == pytest.approx(u_ergun, rel=1e-6)
    # Acceptance: within 15 %.
    assert s["u_mf_measured_m_s"] == pytest.approx(u_ergun, rel=0.15)


def test_coupling_log_conserves_volume_momentum_and_particles(serial):
    case, s = serial
    rows = coupling_rows(case / "CFD")
    assert len(rows) == 6000
    n0 = rows[0]["nParticles"]
    assert n0 == s["particle_count"] > 1000
    for r in rows:
        assert r["nParticles"] == n0 and r["nLost"] == 0
        # Momentum given to the fluid = minus the fluid forces on the particles, every step.
        assert r["momentumBalanceError"] < 1e-10
        # Volume: the voidage field plus the clipped volume hold exactly the particle volume.
        held = r["fieldSolidVolume"] + r["clippedVolume"]
        assert held == pytest.approx(r["solidVolume"], rel=1e-12)
        assert 0.3 <= r["alphaMin"] <= r["alphaMax"] <= 1.0


def test_two_ranks_agree_with_serial(serial, parallel):
    _, s = serial
    _, p = parallel
    assert p["particle_count"] == s["particle_count"]
    # Acceptance: pressure drop within 1 %.
    assert p["plateau_pressure_drop_Pa"] == pytest.approx(s["plateau_pressure_drop_Pa"], rel=0.01)
    assert p["u_mf_measured_m_s"] == pytest.approx(s["u_mf_measured_m_s"], rel=0.05)
    assert p["pass"]["all"]
