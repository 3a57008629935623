"""A settling sphere twice as large as the cells (d/dx = 2) with `diffusion` + `sizeWeighted`
(the diffusionProps docs/models.md recommends for d/dx > 1) reaches the Schiller-Naumann terminal
velocity within 5 % (issue 3, item 5). The case is the one of tools/sphere_comparison.py: d = 2 mm,
rho_p 1500 kg/m3 in a fluid of nu 2e-6 m2/s (Re 112), box 20 d wide (d/L = 0.05, no wall
correction), 40 368 cells, 280 CFD steps: about 35-60 s on the 2 shared cores."""
import importlib.util

import pytest

from conftest import ROOT
# Schiller-Naumann by bisection, independent of tutorials/common/analytic.py
from test_settling_sphere import schiller_naumann_terminal_velocity

_spec = importlib.util.spec_from_file_location("sphere_comparison", ROOT / "tools" / "sphere_comparison.py")
sc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sc)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    work = tmp_path_factory.mktemp("sphere_ddx2")
    voidage, props, interp = sc.MODELS["diffusion"]
    return sc.run_case(work, sc.Base(work), 2.0, "diffusion", voidage, props, interp)


def test_setup_is_the_stated_one(result):
    assert result["status"] == "completed", result.get("message")
    assert result["ddx"] == 2.0 and result["width_d"] == 20.0 and result["cells"] == 40368
    assert result["interpolation"] == "sizeWeighted"
    assert result["props"]["bandwidth"] == 1.5 and result["props"]["smoothExchange"] == "yes"
    v_sn = schiller_naumann_terminal_velocity(sc.D, sc.RHO_P, sc.RHO_F, sc.NU * sc.RHO_F)
    assert result["v_sn"] == pytest.approx(v_sn, rel=1e-6)
    assert 100 < v_sn * sc.D / sc.NU < 120                     # Re inside Schiller-Naumann's range
    assert result["final_z_m"] > 3 * sc.D                      # the sphere stayed clear of the bottom


def test_terminal_velocity_within_5_percent_of_schiller_naumann(result):
    assert result["status"] == "completed", result.get("message")
    assert abs(result["drift"]) < 0.01                         # a plateau, not still accelerating
    assert abs(result["error"]) < 0.05, f"v_t {result['v_t']:.4f} m/s, error {100 * result['error']:+.2f} %"
