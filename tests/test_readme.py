"""README.md is a one-page front door: at most 200 lines, no work-log words, its claims table is what `fluidbench
claims` makes of the committed result folders, its planner example is the example file, every docs page is linked."""

from __future__ import annotations

import re

import pytest

from tests import ROOT

README = ROOT / "README.md"
CLAIMS_COMMAND = ["results/suite", "--scaling", "results/scaling", "--dynamic", "results/dynamic",
                  "--dof", "results/dof"]
DIARY = re.compile(r"\b(UTC|today|tonight|yesterday|this (morning|evening|afternoon|session)|earlier today|"
                   r"issue \d+|session \d+|turn \d+|commit [0-9a-f]{7,})\b|\b\d{1,2}:\d{2}\b|\b20\d\d-\d\d-\d\d\b",
                   flags=re.IGNORECASE)


def _text() -> str:
    return README.read_text(encoding="utf-8")


def test_the_readme_is_one_page():
    assert len(_text().splitlines()) <= 200


@pytest.mark.parametrize("path", ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))])
def test_no_work_log_words(path):
    hits = [m.group(0) for m in DIARY.finditer((ROOT / path).read_text(encoding="utf-8"))]
    assert not hits, f"{path}: work-log words {hits[:5]}"


def test_the_claims_table_is_generated_from_the_committed_folders():
    from fluidbench.analysis.claims import claims_table, render_claims

    block = re.search(r"<!-- claims:begin \(generated: fluidbench claims (.*?);[^>]*-->\n(.*?)\n<!-- claims:end -->",
                      _text(), flags=re.DOTALL)
    assert block, "README.md has no generated claims block"
    assert block.group(1).split() == [*CLAIMS_COMMAND, "--format", "summary"]
    table = claims_table(ROOT / "results/suite", ROOT / "results/scaling", dynamic=ROOT / "results/dynamic",
                         dof=ROOT / "results/dof")
    assert block.group(2) == render_claims(table, "summary")


def test_the_readme_shows_the_example_planner_file_as_it_is():
    block = re.search(r"<!-- planner-example: docs/examples/detour_planner.py -->\n```python\n(.*?)```", _text(),
                      flags=re.DOTALL)
    assert block, "README.md has no planner-example block"
    assert block.group(1) == (ROOT / "docs/examples/detour_planner.py").read_text(encoding="utf-8")


def test_every_docs_page_is_linked_from_the_readme():
    linked = set(re.findall(r"\]\((docs/[^)#\s]+\.md)", _text()))
    assert {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")} <= linked


def test_the_quick_start_is_two_make_targets_and_ci_runs_the_test_one():
    block = _text().split("## Quick start", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    commands = [line.split("#")[0].strip() for line in block.strip().splitlines()]
    assert commands == ["make bench", "make test"]
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert "\nbench:" in makefile and "\ntest:" in makefile
    assert "make test" in (ROOT / ".ci/run").read_text(encoding="utf-8")
