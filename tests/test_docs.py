"""docs/models.md covers every keyword the OpenFOAM side reads from a dictionary."""
import re

from conftest import ROOT

READ = re.compile(r'\b(?:get|getOrDefault|lookupOrDefault|subDict|subOrEmptyDict|found|readIfPresent)'
                  r'(?:<[^>]*>)?\(\s*"(\w+)"')


def keywords_read_by_code():
    keys = {}
    for source in (ROOT / "openfoam-models").rglob("*.[CH]"):
        for key in READ.findall(source.read_text()):
            keys.setdefault(key, source.relative_to(ROOT))
    return keys


def test_the_code_reads_keywords():
    keys = keywords_read_by_code()
    # A few that must be there, so that the scan itself cannot silently find nothing.
    for key in ("couplingInterval", "demScript", "voidFractionModel", "alphaMin", "switchFraction"):
        assert key in keys


def test_every_keyword_is_documented():
    doc = (ROOT / "docs" / "models.md").read_text()
    missing = {k: str(f) for k, f in keywords_read_by_code().items() if f"`{k}`" not in doc}
    assert not missing, f"keywords read by the code but not in docs/models.md: {missing}"
