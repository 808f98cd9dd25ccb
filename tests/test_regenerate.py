"""The generated regions of README.md, docs/results.md and docs/performance.md are what their raw files under docs/runs/ give
(hicjax report --check), and a deliberate edit of one cited number inside a region is caught."""

import os
import shutil

from hicjax import regenerate

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DOCS = [os.path.join(ROOT, "README.md"), os.path.join(ROOT, "docs", "results.md"),
        os.path.join(ROOT, "docs", "performance.md")]


def test_every_generated_region_is_what_its_raw_tables_give_and_an_edit_is_caught(tmp_path):
    assert regenerate.update(DOCS, check=True, root=ROOT) == [], (
        "a generated region is stale: hicjax report --update README.md docs/results.md docs/performance.md")
    readme = [m["spec"] for m in regenerate.REGION.finditer(open(DOCS[0]).read())]
    assert any(s.startswith("bench ") for s in readme), "README's performance table stays generated"
    specs = [m["spec"] for m in regenerate.REGION.finditer(open(DOCS[1]).read())]
    assert any(s.startswith("contest ") for s in specs) and any(s.startswith("acceptance ") for s in specs), (
        "docs/results.md's cited tables stay generated")
    edited = tmp_path / "results.md"
    shutil.copyfile(DOCS[1], edited)
    text = edited.read_text()
    cited = "| base config | 1.434 [1.25, 1.62] |"
    assert text.count(cited) == 1, "the base config's held-out objective, in the contest's region"
    edited.write_text(text.replace(cited, "| base config | 1.433 [1.25, 1.62] |"))
    (changed,) = regenerate.update([str(edited)], check=True, root=ROOT)
    assert "contest docs/runs/2026-12-21-h100/tune_gpu-evaluation.json" in changed
    assert "1.433 [1.25" in edited.read_text(), "check writes nothing"
    regenerate.update([str(edited)], root=ROOT)
    assert regenerate.update([str(edited)], check=True, root=ROOT) == []


def test_a_region_without_its_end_is_refused_not_merged_with_the_next(tmp_path):
    doc = tmp_path / "doc.md"
    region = "<!-- generated: contest docs/runs/2026-12-21-h100/tune_gpu-evaluation.json -->\n"
    doc.write_text(region + "old\n\nhand-written text\n" + region + "old\n<!-- end generated -->\n")
    import pytest

    with pytest.raises(ValueError, match="has no '<!-- end generated -->'"):
        regenerate.update([str(doc)], root=ROOT)
    assert "hand-written text" in doc.read_text()


def test_a_bench_log_is_read_back_to_the_rows_it_printed():
    """Each row parsed from an older run's log prints (tables.bench_line) as the very line it came from."""
    from hicjax.study.tables import bench_line

    path = os.path.join(ROOT, "docs", "runs", "2026-12-21-h100", "bench-scale.log")
    lines = [ln.rstrip("\n") for ln in open(path) if "env-steps/s" in ln]
    rows = regenerate.bench_rows(path)
    assert len(rows) == len(lines) == 6
    assert [bench_line(r) for r in rows] == lines
