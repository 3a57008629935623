"""One 2 mm sphere (rho_p 2000) settling from rest in quiescent water, d/dx = 0.25: its terminal
velocity against the Schiller-Naumann balance, computed independently here. Serial and on two
MPI ranks; the two-rank mesh is split across the fall (decomposeParDict n (1 1 2)), so the sphere
moves from one rank's cells to the other's during the run."""
import math

import pytest

from conftest import allrun, coupling_rows


def schiller_naumann_terminal_velocity(d, rho_p, rho_f, mu, g=9.81):
    """Bisection on (rho_p - rho_f) V g = C_d (pi d^2/4) rho_f U^2 / 2,
    C_d = 24/Re (1 + 0.15 Re^0.687)."""
    weight = (rho_p - rho_f) * math.pi * d**3 / 6 * g

    def excess(u):
        re = rho_f * u * d / mu
        cd = 24 / re * (1 + 0.15 * re**0.687)
        return 0.5 * cd * rho_f * u * u * math.pi * d * d / 4 - weight

    lo, hi = 1e-6, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    case = tmp_path_factory.mktemp("sphere_serial")
    return case, allrun("settlingSphere", case)


@pytest.fixture(scope="module")
def parallel(tmp_path_factory):
    case = tmp_path_factory.mktemp("sphere_np2")
    return case, allrun("settlingSphere", case, "--np", "2")


def test_terminal_velocity_matches_schiller_naumann(serial):
    _, s = serial
    assert s["d_over_dx"] == pytest.approx(0.25, rel=1e-6)
    u_t = schiller_naumann_terminal_velocity(s["particle_diameter_m"], 2000.0, 1000.0, 1e-3)
    assert u_t == pytest.approx(0.2084, rel=2e-3)   # PAPER.md reference table: 208 mm/s
    assert s["terminal_velocity_schiller_naumann_m_s"] == pytest.approx(u_t, rel=1e-6)
    # Acceptance: within 3 %.
    assert abs(s["terminal_velocity_measured_m_s"]) == pytest.approx(u_t, rel=0.03)


def test_one_particle_momentum_balance_and_no_loss(serial):
    case, _ = serial
    rows = coupling_rows(case / "CFD")
    assert rows and all(r["nParticles"] == 1 and r["nLost"] == 0 for r in rows)
    assert max(r["momentumBalanceError"] for r in rows) < 1e-10


def test_two_ranks_agree_with_serial(serial, parallel):
    _, s = serial
    _, p = parallel
    # Acceptance: terminal velocity within 0.5 %.
    assert p["terminal_velocity_measured_m_s"] == pytest.approx(s["terminal_velocity_measured_m_s"],
                                                                rel=0.005)
