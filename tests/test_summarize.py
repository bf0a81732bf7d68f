"""The README summary is copied from the result files, never typed: what it keeps and drops."""

from __future__ import annotations

from finite_screw.validation import summarize


def test_sections_keep_the_named_ones_and_demote_headings(tmp_path):
    (tmp_path / "benchmark.md").write_text(
        "# Core bench\n\nintro\n\n## Small batches: x\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "## Complications\n\n| c |\n\n## Torch CPU, y\n\nrow\n")
    (tmp_path / "benchmark_ik.md").write_text("# IK\n\n| t |\n|---|\n| 3 |\n\n## Environment\n\nsecret\n")
    text = summarize.render(tmp_path)
    assert text.startswith(summarize.START) and text.endswith(summarize.END)
    assert "### Core bench ([results/benchmark.md](results/benchmark.md))" in text
    assert "#### Small batches: x" in text and "| 1 | 2 |" in text and "#### Torch CPU, y" in text
    assert "Complications" not in text and "| c |" not in text and "intro" not in text
    # A file without kept headings contributes the part above its first "## ".
    assert "| 3 |" in text and "secret" not in text


def test_missing_files_are_left_out(tmp_path):
    assert summarize.render(tmp_path) == f"{summarize.START}\n## Latest results\n\n\n{summarize.END}"
