"""The paper's diagnostics (eq 21-22) on the fluidised bed: the DEM-step contact force
(sigmaColDem) is written by default, sampled every `contactForceSampleInterval` DEM steps, and left
out with `demStepContactForce no`, neither of which changes anything else the run writes; the
diagnostics dictionary refuses a keyword it does not know and a sample interval that does not
divide couplingInterval."""
import re
import shutil
from pathlib import Path

from conftest import ROOT, SOLVER, run, coupling_rows
from test_bad_input import COUPLING, refused, set_end_time

# The bed's particles (d = 2 mm, rho_p 2000 kg/m3) as one class; the bed is 28 mm wide.
DIAGNOSTICS = """
diagnostics
{{
    classDiameters  (0.002);
    particleDensity 2000;
    profileBinWidth 0.005;
    axisRadius      0.005;
    {extra}
}}
"""


def with_diagnostics(case, extra=""):
    path = Path(case) / "CFD" / COUPLING
    path.write_text(path.read_text() + DIAGNOSTICS.format(extra=extra))


def diagnose(case, extra):
    """Runs 20 steps of the bed with diagnostics; returns (solver output, diagnostics rows)."""
    with_diagnostics(case, extra)
    cfd = Path(case) / "CFD"
    set_end_time(cfd, 0.002)
    _, out = run([str(SOLVER)], cwd=cfd, timeout=300)
    return out, coupling_rows(cfd, "diagnostics.csv")


def test_the_dem_step_contact_force_can_be_left_out(bed_copy, tmp_path):
    other = tmp_path / "without"
    shutil.copytree(bed_copy, other, symlinks=True)
    out_default, default = diagnose(bed_copy, "")
    out_without, without = diagnose(other, "demStepContactForce no;")
    assert len(default) == len(without) == 20
    assert "sigmaColDem_all" in default[0] and "sigmaColDem_0" in default[0]
    assert not [k for k in without[0] if k.startswith("sigmaColDem")], list(without[0])
    assert "demStepContactForce off" in out_without and "demStepContactForce" not in out_default
    # The sample only reads the DEM's forces: every other column is the same to the bit.
    assert [{k: v for k, v in r.items() if not k.startswith("sigmaColDem")} for r in default] \
        == without
    # The bed touches from the start: the DEM-step contact force is there and positive.
    assert all(r["sigmaColDem_all"] > 0 for r in default[1:])


def test_sampling_every_five_dem_steps_keeps_the_contact_force(bed_copy, tmp_path):
    """The bed's couplingInterval is 10 DEM steps and its contacts outlast a coupling step (a
    packed bed), so two samples a step, at DEM steps 5 and 10 of each, give each step's mean
    |f_c| closely. Measured: sigmaColDem_all with 5 is 0.3-1.0 % below the every-step value in
    each of the 19 steps. The bed is still settling, its contact force falls 5 % a step at
    start-up and 1.6 % at the end of the run, and both samples lie in the later half of each
    window. The bound 2 % is twice the largest. A fix averaging the window of the step before
    would be a whole step off, 5 % in the first steps, and a lost export would give zeros."""
    other = tmp_path / "every5"
    shutil.copytree(bed_copy, other, symlinks=True)
    _, every_step = diagnose(bed_copy, "")
    out, every5 = diagnose(other, "contactForceSampleInterval 5;")
    assert "every 5 DEM steps (2 samples a coupling step)" in out, out[-3000:]
    assert len(every_step) == len(every5) == 20
    # Sampling only reads the DEM's forces: every other column is the same to the bit.
    assert [{k: v for k, v in r.items() if not k.startswith("sigmaColDem")} for r in every_step] \
        == [{k: v for k, v in r.items() if not k.startswith("sigmaColDem")} for r in every5]
    for one, five in zip(every_step[1:], every5[1:]):
        assert one["sigmaColDem_all"] > 0
        assert abs(five["sigmaColDem_all"] / one["sigmaColDem_all"] - 1) <= 0.02, (one, five)
    # The samples are not the every-step ones: the two runs must differ somewhere.
    assert any(a["sigmaColDem_all"] != b["sigmaColDem_all"] for a, b in zip(every_step, every5))


def test_a_sample_interval_that_does_not_divide_the_coupling_interval_is_refused(bed_copy):
    for value in ("3", "0", "-5"):
        with_diagnostics(bed_copy, f"contactForceSampleInterval {value};")
        out = refused(bed_copy)
        assert f"contactForceSampleInterval {value} in" in out, out[-3000:]
        assert "divides couplingInterval 10" in out and "Valid values: 1 2 5 10" in out, \
            out[-3000:]
        path = bed_copy / "CFD" / COUPLING
        path.write_text(path.read_text().split("\ndiagnostics\n")[0])


def test_unknown_diagnostics_keyword_is_refused(bed_copy):
    with_diagnostics(bed_copy, "profileTime (0.1);")
    out = refused(bed_copy)
    assert re.search(r"Unknown keyword 'profileTime' in .*diagnostics", out), out[-3000:]
    for valid in ("profileTimes", "classDiameters", "demStepContactForce",
                  "contactForceSampleInterval"):
        assert valid in out, f"{valid} not in the message:\n{out[-3000:]}"


def test_a_bad_switch_value_is_refused(bed_copy):
    with_diagnostics(bed_copy, "demStepContactForce maybe;")
    out = refused(bed_copy)
    assert "demStepContactForce" in out and "maybe" in out, out[-3000:]


def test_the_binary_tutorial_can_leave_the_dem_step_contact_force_out(tmp_path):
    """`setup_case.py --no-dem-contact-force` (Allrun passes it on) writes the switch into the
    diagnostics that OpenFOAM reads; the default call leaves the dictionary as committed."""
    setup = ROOT / "tutorials" / "binarySegregation" / "setup_case.py"
    answers = {}
    for name, flags in (("default", []), ("without", ["--no-dem-contact-force"])):
        case = tmp_path / name
        for folder in ("CFD/system", "CFD/constant", "CFD/0", "DEM"):
            (case / folder).mkdir(parents=True)
        run(["/usr/bin/python3", str(setup), "--ci", "--case", str(case)] + flags, cwd=tmp_path)
        props = case / "CFD" / "constant" / "couplingProperties"
        code, out = run(["foamDictionary", "-entry", "diagnostics/demStepContactForce", "-value",
                         str(props)], cwd=tmp_path, check=False)
        answers[name] = (code, out.strip().splitlines()[-1] if out.strip() else "")
    assert answers["without"] == (0, "no"), answers
    assert answers["default"][0] != 0, answers
