"""Bad input is refused before the run starts, with a message that names the file, the keyword,
the bad value and the valid choices, and nothing is written into the case's time folders."""
import re
import subprocess
from pathlib import Path

import pytest

from conftest import SOLVER, run, coupling_rows


def edit(path, pattern, replacement):
    text = Path(path).read_text()
    new, count = re.subn(pattern, replacement, text, flags=re.MULTILINE)
    assert count == 1, f"pattern {pattern!r} not found once in {path}"
    Path(path).write_text(new)


def set_end_time(cfd, end_time):
    edit(cfd / "system" / "runControl", r"^endTime\s+[^;]+;", f"endTime {end_time};")


def refused(case):
    """Runs the solver expecting a refusal; returns its output."""
    cfd = case / "CFD"
    before = sorted(p.name for p in cfd.iterdir())
    code, out = run([str(SOLVER)], cwd=cfd, check=False, timeout=300)
    assert code != 0, f"the solver accepted bad input:\n{out[-3000:]}"
    after = sorted(p.name for p in cfd.iterdir() if p.name != "log.liggghts")
    new = [name for name in after if name not in before]
    assert not [n for n in new if re.fullmatch(r"[0-9.e+-]+", n)], f"time folders written: {new}"
    assert "FOAM FATAL" in out, out[-3000:]
    return out


COUPLING = "constant/couplingProperties"


@pytest.mark.parametrize(
    "keyword,pattern,replacement,expected",
    [
        ("voidFractionModel", r"^voidFractionModel\s+\w+;", "voidFractionModel centroid;",
         [r"Unknown voidFractionModel 'centroid'", r"centre"]),
        ("interpolationModel", r"^interpolationModel\s+\w+;", "interpolationModel nearest;",
         [r"Unknown interpolationModel 'nearest'", r"cellValue"]),
        ("forceModels", r"^forceModels\s+\([^)]*\);", "forceModels (ErgunWenYuDrag gidaspow);",
         [r"Unknown forceModels 'gidaspow'", r"ErgunWenYuDrag", r"pressureGradient", r"Archimedes"]),
        ("alphaMin", r"alphaMin\s+[^;]+;", "alphaMin 1.5;",
         [r"alphaMin", r"1\.5", r"\(0, 1\)", r"centreProps"]),
        ("alphaMin missing", r"alphaMin\s+[^;]+;", "",
         [r"alphaMin", r"centreProps"]),
        ("switchFraction", r"switchFraction\s+[^;]+;", "switchFraction -0.2;",
         [r"switch", r"-0\.2", r"ErgunWenYuDragProps"]),
        ("couplingInterval", r"^couplingInterval\s+\d+;", "couplingInterval 0;",
         [r"couplingInterval", r"\b0\b", r">= 1"]),
        ("voidfractionRate", r"^(forceModels\s+\([^)]*\);)", r"\1\nvoidfractionRate fast;",
         [r"Unknown voidfractionRate 'fast'", r"solidFlux", r"timeDerivative"]),
    ],
)
def test_bad_coupling_keyword_is_refused(bed_copy, keyword, pattern, replacement, expected):
    edit(bed_copy / "CFD" / COUPLING, pattern, replacement)
    out = refused(bed_copy)
    assert "couplingProperties" in out, out[-3000:]
    for text in expected:
        assert re.search(text, out), f"{keyword}: {text!r} not in the message:\n{out[-3000:]}"


@pytest.mark.parametrize(
    "case,pattern,replacement,expected",
    [
        # A misspelt keyword would leave its default in force without a word.
        ("misspelt top-level keyword", r"^(forceModels\s+\([^)]*\);)", r"\1\nvoidFractionRate none;",
         [r"Unknown keyword 'voidFractionRate'", r"voidfractionRate", r"couplingInterval"]),
        ("misspelt required keyword", r"^couplingInterval(\s+\d+;)", r"couplingIntervall\1",
         [r"Unknown keyword 'couplingIntervall'", r"couplingInterval"]),
        ("force listed twice", r"^forceModels\s+\(", "forceModels (ErgunWenYuDrag ",
         [r"lists ErgunWenYuDrag twice", r"Archimedes", r"pressureGradient"]),
        ("centreProps keyword", r"alphaMin\s+[^;]+;", "alphaMin 0.3; alphaMni 0.5;",
         [r"Unknown keyword 'alphaMni'", r"centreProps", r"alphaMin"]),
        ("ErgunWenYuDragProps keyword", r"switchFraction(\s+[^;]+;)", r"swichFraction\1",
         [r"Unknown keyword 'swichFraction'", r"ErgunWenYuDragProps", r"switchFraction",
          r"newtonDragCoefficient", r"blendWidth"]),
        ("virtualMassProps keyword", r"^forceModels\s+\(([^)]*)\);",
         r"forceModels (\1 virtualMass);\nvirtualMassProps { coeficient 0.7; }",
         [r"Unknown keyword 'coeficient'", r"virtualMassProps", r"coefficient"]),
        ("repeated class diameter", r"^(forceModels\s+\([^)]*\);)",
         r"\1\ndiagnostics { classDiameters (0.002 0.002); particleDensity 2500;"
         r" profileBinWidth 0.01; axisRadius 0.01; }",
         [r"classDiameters", r"lists 0.002 twice", r"diagnostics"]),
        ("profile times out of order", r"^(forceModels\s+\([^)]*\);)",
         r"\1\ndiagnostics { classDiameters (0.002); particleDensity 2500;"
         r" profileBinWidth 0.01; axisRadius 0.01; profileTimes (0.002 0.001); }",
         [r"profileTimes", r"entry 1 \(0.001 s\) is not after 0.002 s", r"increasing order"]),
        ("negative profile time", r"^(forceModels\s+\([^)]*\);)",
         r"\1\ndiagnostics { classDiameters (0.002); particleDensity 2500;"
         r" profileBinWidth 0.01; axisRadius 0.01; profileTimes (-1 0.001); }",
         [r"profileTimes", r"entry 0 \(-1 s\) is negative"]),
        ("diagnostics value", r"^(forceModels\s+\([^)]*\);)",
         r"\1\ndiagnostics { classDiameters (0.002); particleDensity 2500;"
         r" profileBinWidth 0; axisRadius 0.01; }",
         [r"profileBinWidth", r"\b0\b", r"diagnostics"]),
        ("demScript a folder", r'^demScript\s+"[^"]*";', 'demScript "../DEM";',
         [r"demScript", r"is a folder, not a file"]),
        # A missing required keyword: OpenFOAM's own message says only "not found".
        ("voidFractionModel missing", r"^voidFractionModel\s+\w+;", "",
         [r"Keyword voidFractionModel is missing", r"centre", r"divided", r"diffusion"]),
        ("interpolationModel missing", r"^interpolationModel\s+\w+;", "",
         [r"Keyword interpolationModel is missing", r"cellValue", r"sizeWeighted"]),
        ("forceModels missing", r"^forceModels\s+\([^)]*\);", "",
         [r"forceModels .* is missing or empty", r"ErgunWenYuDrag"]),
        ("centreProps missing", r"^centreProps\s*\{[^}]*\}", "",
         [r'Keyword alphaMin is missing from .*centreProps"?: give it a value in \(0, 1\)']),
    ],
)
def test_refused_before_the_dem_starts(bed_copy, case, pattern, replacement, expected):
    """Checked before LIGGGHTS starts, so the last run's DEM output (dumps, log) stays."""
    edit(bed_copy / "CFD" / COUPLING, pattern, replacement)
    out = refused(bed_copy)
    assert "couplingProperties" in out, out[-3000:]
    assert "LIGGGHTS (Version" not in out, f"{case}: refused only after LIGGGHTS started"
    for text in expected:
        assert re.search(text, out), f"{case}: {text!r} not in the message:\n{out[-3000:]}"


def test_props_whose_keys_all_have_defaults_may_be_left_out(bed_copy):
    edit(bed_copy / "CFD" / COUPLING, r"^ErgunWenYuDragProps\s*\{[^}]*\}", "")
    edit(bed_copy / "CFD" / COUPLING, r"^forceModels\s+\(([^)]*)\);", r"forceModels (\1 virtualMass);")
    code, out = run([str(SOLVER), "-checkCase"], cwd=bed_copy / "CFD", check=False, timeout=300)
    assert code == 0 and "Case check done" in out, out[-3000:]


def test_a_run_command_in_the_dem_script_is_refused(bed_copy):
    script = bed_copy / "DEM" / "in.liggghts_run"
    script.write_text(script.read_text() + "\nrun             100   # settle more\n")
    out = refused(bed_copy)
    assert "LIGGGHTS (Version" not in out, out[-3000:]
    assert re.search(r"in\.liggghts_run.*line \d+: 'run +100", out), out[-3000:]
    assert "remove the run command" in out, out[-3000:]


@pytest.mark.parametrize("entry,value", [("rho", "0"), ("nu", "-0.5")])
def test_non_positive_fluid_property_names_transport_properties(bed_copy, entry, value):
    edit(bed_copy / "CFD" / "constant" / "transportProperties", rf"^({entry}\s.*?)[-0-9.e+]+;",
         rf"\g<1>{value};")
    out = refused(bed_copy)
    assert re.search(rf"{entry} {re.escape(value)} in .*transportProperties must be > 0", out), \
        out[-3000:]


def test_an_error_of_liggghts_itself_reaches_the_log(bed_copy):
    """LIGGGHTS ends a run it refuses with MPI_Abort; its message used to stay in the stdout
    buffer, so a piped log showed only Open MPI's abort notice."""
    edit(bed_copy / "DEM" / "in.liggghts_run", r"bed\.restart", "nothing.restart")
    cfd = bed_copy / "CFD"
    before = sorted(p.name for p in cfd.iterdir())
    code, out = run([str(SOLVER)], cwd=cfd, check=False, timeout=300)
    assert code != 0, out[-3000:]
    assert re.search(r"ERROR.*Cannot open restart file .*nothing\.restart", out), out[-3000:]
    new = [p.name for p in cfd.iterdir() if p.name not in before]
    assert not [n for n in new if re.fullmatch(r"[0-9.e+-]+", n)], f"time folders written: {new}"


def test_a_negative_particle_density_is_refused(bed_copy):
    # LIGGGHTS itself runs with it; the case check reads the DEM script's variable.
    edit(bed_copy / "DEM" / "parameters.lmp", r"^variable rhop\s+equal\s+\S+", "variable rhop equal -2000")
    out = refused(bed_copy)
    assert re.search(r"particle density of the DEM script .* is -2000 kg/m3: it must be > 0", out), \
        out[-3000:]


def test_zero_dem_time_step_is_refused_with_a_message(bed_copy):
    # Before, the mismatch advice divided by it: a floating-point trap and no message.
    edit(bed_copy / "DEM" / "parameters.lmp", r"^variable dt\s+equal\s+\S+", "variable dt equal 0")
    # An earlier run's DEM log is kept: LIGGGHTS writes to the next free name.
    earlier = bed_copy / "CFD" / "log.liggghts"
    earlier.write_text("the earlier run's DEM log\n")
    out = refused(bed_copy)
    assert earlier.read_text() == "the earlier run's DEM log\n"
    assert "LIGGGHTS log: log.liggghts_1" in out, out[-3000:]
    assert "LIGGGHTS (Version" in (bed_copy / "CFD" / "log.liggghts_1").read_text()
    assert re.search(r"DEM timestep of .*in\.liggghts_run.*is 0 s: it must be > 0", out), out[-3000:]
    # The timestep is LIGGGHTS' to read, so this one comes after it started: the banner the
    # checks before the DEM starts look for.
    assert "LIGGGHTS (Version" in out


def test_mismatched_dem_and_cfd_time_steps_are_refused(bed_copy):
    # DEM dt 1e-5 s x 7 != CFD deltaT 1e-4 s
    edit(bed_copy / "CFD" / COUPLING, r"^couplingInterval\s+\d+;", "couplingInterval 7;")
    out = refused(bed_copy)
    assert "is not couplingInterval 7" in out, out[-3000:]
    assert re.search(r"Set couplingInterval to 10\b", out), out[-3000:]


def test_missing_dem_script_is_refused(bed_copy):
    edit(bed_copy / "CFD" / COUPLING, r'^demScript\s+"[^"]*";', 'demScript "../DEM/in.nothing";')
    out = refused(bed_copy)
    assert "in.nothing" in out and "demScript" in out, out[-3000:]


def test_zero_particles_run_without_crash(bed_copy):
    """A DEM side with no particles at all: the solver runs, counts zero, writes no NaN."""
    script = bed_copy / "DEM" / "in.liggghts_run"
    # delete_atoms needs an initialised run: set it up once, then empty the domain (an empty
    # domain needs atom sorting off in LIGGGHTS 3.8.0: "bin size = 0").
    script.write_text(script.read_text() + "\nrun 0\ndelete_atoms group all\natom_modify sort 0 0.0\n")
    set_end_time(bed_copy / "CFD", 0.005)
    run([str(SOLVER)], cwd=bed_copy / "CFD", timeout=300)
    rows = coupling_rows(bed_copy / "CFD")
    assert len(rows) == 50
    assert all(r["nParticles"] == 0 and r["nLost"] == 0 for r in rows)
    assert all(r["alphaMin"] == 1.0 for r in rows)


def test_particles_outside_the_mesh_are_counted_not_lost(bed_copy):
    """Shift the CFD mesh up by 5 mm: the bottom particles are outside it. The run goes on,
    the DEM keeps every particle, and the coupling log reports them as lost to the CFD."""
    cfd = bed_copy / "CFD"
    run(["transformPoints", "-translate", "(0 0 0.005)"], cwd=cfd)
    set_end_time(cfd, 0.005)
    code, out = run([str(SOLVER)], cwd=cfd, timeout=300)
    rows = coupling_rows(cfd)
    n0 = rows[0]["nParticles"]
    assert n0 > 1000
    assert all(r["nParticles"] == n0 for r in rows), "particle count changed"
    assert all(0 < r["nLost"] < n0 for r in rows), "particles below the mesh not reported"
    assert re.search(r"lost [1-9]\d*", out), "the progress line does not show lost particles"


def test_case_check_reports_and_writes_nothing(bed_copy):
    cfd = bed_copy / "CFD"
    before = sorted(p.name for p in cfd.rglob("*"))
    _, out = run([str(SOLVER), "-checkCase"], cwd=cfd, timeout=300)
    assert re.search(r"mesh: 768 cells", out), out[-3000:]
    assert re.search(r"d = 0\.002 m: \d{4} particles, d/dx = 0\.5\d+, voidage centre", out), out[-3000:]
    assert "Rayleigh times" in out and "memory estimate" in out
    # d/dx 0.57 is past what PCM supports: the warning names the better models.
    assert re.search(r"beyond what voidFractionModel centre supports .*use divided or diffusion", out)
    assert "no time step run" in out
    after = sorted(p.name for p in cfd.rglob("*") if p.name != "log.liggghts")
    assert after == before, f"-checkCase wrote {set(after) - set(before)}"


def test_voidfraction_must_be_fixed_where_fluid_enters(bed_copy):
    field = bed_copy / "CFD" / "0" / "voidfraction"
    edit(field, r"(inlet\s*\{\s*type\s+)fixedValue;", r"\1zeroGradient;")
    out = refused(bed_copy)
    assert re.search(r"Fluid enters through patch inlet but voidfraction there is zeroGradient", out), out[-3000:]
    assert "LIGGGHTS (Version" not in out, "refused only after LIGGGHTS started"


def test_voidfraction_boundary_values_are_checked_before_the_dem_starts(bed_copy):
    field = bed_copy / "CFD" / "0" / "voidfraction"
    edit(field, r"(inlet\s*\{\s*type\s+fixedValue;\s*value\s+)uniform 1;", r"\1uniform 1.5;")
    out = refused(bed_copy)
    assert re.search(r"voidfraction on patch inlet has values in \[1.5, 1.5\]: a fluid fraction must"
                     r" lie in \(0, 1\]", out), out[-3000:]
    assert "LIGGGHTS (Version" not in out, "refused only after LIGGGHTS started"


def test_all_particles_outside_the_mesh_is_refused(bed_copy):
    cfd = bed_copy / "CFD"
    run(["transformPoints", "-translate", "(0 0 1)"], cwd=cfd)
    out = refused(bed_copy)
    assert re.search(r"None of the \d+ particles lies inside the CFD mesh", out), out[-3000:]


@pytest.mark.parametrize(
    "props,expected",
    [
        ("alphaMin 0.3; bandwidth -1;", [r"bandwidth", r"-1"]),
        ("alphaMin 0.3; diffusionSteps 0;", [r"diffusionSteps", r"\b0\b"]),
        ("alphaMin 0.3; sizeRatioThreshold 11;", [r"sizeRatioThreshold", r"11", r"\(0, 10\]"]),
        ("alphaMin 0.3; form implicit;", [r"form", r"implicit", r"paper", r"conservative", r"perClass"]),
        ("alphaMin 0.3; bandwith 2;", [r"bandwith"]),
        ("bandwidth 2;", [r"alphaMin", r"diffusionProps"]),
    ],
)
def test_bad_diffusion_keyword_is_refused(bed_copy, props, expected):
    edit(bed_copy / "CFD" / COUPLING, r"^voidFractionModel\s+\w+;",
         f"voidFractionModel diffusion;\ndiffusionProps {{ {props} }}")
    out = refused(bed_copy)
    assert "diffusionProps" in out, out[-3000:]
    for text in expected:
        assert re.search(text, out), f"{text!r} not in the message:\n{out[-3000:]}"
