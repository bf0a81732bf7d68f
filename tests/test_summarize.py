"""results/README.md is copied from the result files, never typed: what it keeps and drops."""

from __future__ import annotations

from finite_screw.validation import summarize


def test_sections_keep_the_named_ones_and_demote_headings(tmp_path):
    (tmp_path / "benchmark.md").write_text(
        "# Core bench\n\nintro, run 2026-01-01 on a machine\n\n## Small batches: x\n\n| a | b |\n|---|---|\n"
        "| 1 | 2 |\n\n## Complications\n\n| c |\n\n## Torch CPU, y\n\nrow\n")
    (tmp_path / "benchmark_ik.md").write_text("# IK\n\n| t |\n|---|\n| 3 |\n\n## Environment\n\nsecret\n")
    text = summarize.render(tmp_path)
    assert text.startswith(summarize.TITLE + "\n")
    # Links are relative to results/, where the summary lives.
    assert "## Core bench ([benchmark.md](benchmark.md))" in text
    assert "### Small batches: x" in text and "| 1 | 2 |" in text and "### Torch CPU, y" in text
    assert "Complications" not in text and "| c |" not in text
    # The part above the first "## " states the run (date, machine): it is kept.
    assert "intro, run 2026-01-01 on a machine" in text
    # A file without kept headings contributes the part above its first "## " alone.
    assert "| 3 |" in text and "secret" not in text


def test_missing_files_are_left_out(tmp_path):
    assert summarize.render(tmp_path) == f"{summarize.TITLE}\n\n{summarize.PREAMBLE}\n\n\n"


def test_main_writes_results_readme_and_leaves_the_readme_alone(tmp_path):
    (tmp_path / "benchmark_ik.md").write_text("# IK\n\n| t |\n|---|\n| 3 |\n")
    assert summarize.main(["--results", str(tmp_path), "--no-figures"]) == 0
    assert "| 3 |" in (tmp_path / "README.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "benchmark_ik.md"]  # no temp file left
