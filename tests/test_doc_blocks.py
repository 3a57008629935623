"""The tools that write measured tables into docs/ replace only their marked block: the
hand-written text around it, and the blocks of other tools in the same file, stay as they were
(docs/robustness.md, docs/coupled-comparison.md, docs/performance.md)."""
import sys

from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import case_profile  # noqa: E402
import compare_voidage  # noqa: E402
import sphere_comparison  # noqa: E402
import stress_matrix  # noqa: E402

HAND_WRITTEN = "# Title\n\nfindings written by hand\n\n"
AFTER = "\n\n## Later section\nmore text by hand\n"


def test_the_stress_matrix_replaces_only_its_block(tmp_path):
    doc = tmp_path / "robustness.md"
    begin, end = stress_matrix.MARKDOWN_BEGIN, stress_matrix.MARKDOWN_END
    doc.write_text(HAND_WRITTEN + f"{begin}\nold table\n{end}" + AFTER)
    stress_matrix.write_markdown(doc, "new table")
    assert doc.read_text() == HAND_WRITTEN + f"{begin}\nnew table\n{end}" + AFTER


def test_the_stress_matrix_appends_to_a_file_without_markers_and_writes_a_new_one(tmp_path):
    doc = tmp_path / "notes.md"
    doc.write_text(HAND_WRITTEN)
    stress_matrix.write_markdown(doc, "table")
    begin, end = stress_matrix.MARKDOWN_BEGIN, stress_matrix.MARKDOWN_END
    assert doc.read_text() == HAND_WRITTEN.rstrip("\n") + f"\n\n{begin}\ntable\n{end}\n"
    fresh = tmp_path / "fresh.md"
    stress_matrix.write_markdown(fresh, "table")
    assert fresh.read_text() == f"{begin}\ntable\n{end}\n"


def test_the_bed_comparison_keeps_the_findings_and_the_sphere_section(tmp_path):
    """compare_voidage.py writes its table with case_profile.replace_block; the file it writes
    also holds the hand-written findings and sphere_comparison.py's section."""
    doc = tmp_path / "coupled-comparison.md"
    begin, end = compare_voidage.BEGIN, compare_voidage.END
    sphere = "<!-- sphere-comparison:begin -->\nsphere table\n<!-- sphere-comparison:end -->\n"
    doc.write_text(HAND_WRITTEN + f"{begin}\nold\n{end}\n\n## What it shows\nby hand\n\n" + sphere)
    case_profile.replace_block(str(doc), begin, end, f"{begin}\nnew\n{end}")
    assert doc.read_text() == (HAND_WRITTEN + f"{begin}\nnew\n{end}\n\n## What it shows\nby hand\n\n"
                               + sphere)


def test_the_sphere_comparison_replaces_only_its_section(tmp_path):
    """sphere_comparison.py writes below the bed comparison's block in the same file."""
    doc = tmp_path / "coupled-comparison.md"
    begin, end = sphere_comparison.BEGIN, sphere_comparison.END_MARK
    bed = f"{compare_voidage.BEGIN}\nbed table\n{compare_voidage.END}\n\n"
    doc.write_text(HAND_WRITTEN + bed + f"{begin}\nold\n{end}" + AFTER)
    sphere_comparison.replace_section(doc, "new sphere table\n\n")
    assert doc.read_text() == HAND_WRITTEN + bed + f"{begin}\nnew sphere table\n{end}" + AFTER


def test_the_committed_docs_hold_the_markers():
    """Without its markers a tool appends a second table instead of replacing the first."""
    robustness = (ROOT / "docs" / "robustness.md").read_text()
    assert robustness.count(stress_matrix.MARKDOWN_BEGIN) == 1
    assert robustness.count(stress_matrix.MARKDOWN_END) == 1
    comparison = (ROOT / "docs" / "coupled-comparison.md").read_text()
    assert comparison.count(compare_voidage.BEGIN) == 1
    assert comparison.count(compare_voidage.END) == 1
    assert comparison.count(sphere_comparison.BEGIN) == 1
    assert comparison.count(sphere_comparison.END_MARK) == 1
