"""The CI subset of the stress-test matrix (tools/stress_matrix.py --ci, issue 6 item 1): every
case completes or is refused before its first step with a message, writes no NaN/Inf, conserves
the particle volume in the voidage field to the stated tolerance, keeps every fluid fraction in
[alphaMin, 1], and meets its own expectation (for instance: the particle stays in the domain).

Volume tolerances (docs/robustness.md): the coupling log prints 12 significant digits, so
|fieldSolidVolume + clippedVolume - solidVolume| / solidVolume is resolved to about 1.5e-11
(tolerance 2e-11); the written fields (17 digits) are checked against N V_p to 1e-12, plus the
round-off of storing each occupied cell's solid volume as alpha_f (2 eps V_cell / V_particles,
3e-12 for one 0.4 mm sphere in an 8 mm cell). Both parts add 2 eps V_occupied / V_p.

Known findings are marked xfail(strict=True) with the finding they belong to: when the solver is
fixed the test XPASSes, which fails, so the mark (and docs/robustness.md) must be updated.
"""
import importlib.util

import pytest

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("stress_matrix", ROOT / "tools" / "stress_matrix.py")
sm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sm)

CI_CASES = [c for c in sm.CASES if c.ci]
CHECKS = ("completed", "finite", "volume", "fluid_fraction", "expectation")

# (case, check) -> finding in docs/robustness.md
KNOWN = {
    # None open in the CI subset: the four finding-1 cases (inlet-5ms-open, squeezed-centre,
    # dt-sphere-2tau, dt-sphere-10tau) pass since particleDrag implicitMixture.
}


def params():
    out = []
    for c in CI_CASES:
        for check in CHECKS:
            reason = KNOWN.get((c.name, check))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(c.name, check, marks=marks, id=f"{c.name}-{check}"))
    return out


@pytest.fixture(scope="session")
def ci_results(tmp_path_factory):
    work = tmp_path_factory.mktemp("stress_matrix")
    results, total, _ = sm.run_matrix(CI_CASES, work, timeout=600, progress=False)
    print(f"\nstress matrix CI subset: {len(results)} cases in {total:.0f} s\n" + sm.table(results))
    return {r["name"]: r for r in results}


def test_ci_subset_covers_every_group_and_two_ranks():
    assert {c.group for c in CI_CASES} == {c.group for c in sm.CASES}
    assert any(c.np == 2 for c in CI_CASES)


@pytest.mark.parametrize("name,check", params())
def test_stress_case(ci_results, name, check):
    r = ci_results[name]
    summary = f"{name}: {sm.notes(r)}"
    if check == "completed":
        assert r["status"] in ("completed", "refused"), summary + "\n" + r.get("message", "")
        if r["status"] == "refused":
            assert r.get("message"), f"{name} was refused without a FOAM FATAL message"
    elif check == "finite":
        assert r.get("nan", 0) == 0, summary
    elif check == "volume":
        if r["status"] == "refused":
            return
        assert r.get("vol_csv_ok", False), (
            f"{summary}: coupling-log volume error {r.get('vol_err_csv')} > {r.get('vol_tol_csv')}")
        if "vol_err_fields" in r:
            assert r["vol_err_fields"] <= r["vol_tol_fields"], (
                f"{summary}: field volume error {r['vol_err_fields']} > {r['vol_tol_fields']}")
    elif check == "fluid_fraction":
        if r["status"] == "refused":
            return
        assert "alpha_min" in r, f"{name}: no coupling-log rows"
        lo = min(r["alpha_min"], r.get("alpha_min_fields", 1.0))
        hi = max(r["alpha_max"], r.get("alpha_max_fields", 0.0))
        assert sm.ALPHA_MIN - 1e-12 <= lo and hi <= 1 + 1e-12, f"{summary}: [{lo}, {hi}]"
    elif check == "expectation":
        assert not r.get("expectation"), f"{summary}: {r['expectation']}"
