"""The documentation in docs/ and README.md against the code: every column, flag, preset and problem field is
documented, the worked example loads, plans and equals the copy in the text, and no link leaves the repository."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fluidbench.analysis.episode_report import COLUMNS as EPISODE_SUMMARY_COLUMNS
from fluidbench.bench.episodes import EPISODE_COLUMNS
from fluidbench.bench.results import COLUMNS
from fluidbench.planning.registry import available_presets
from fluidbench.world.problem import load_problem
from fluidbench.world.scene import Box, Wall
from tests import ROOT

DOCS = ROOT / "docs"
EXAMPLE = DOCS / "examples" / "wall_and_box.toml"


def _text(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def _table_names(text: str) -> set[str]:
    """The `name` cells that start the rows of markdown tables."""
    return set(re.findall(r"^\| `([^`]+)` \|", text, flags=re.MULTILINE))


@pytest.mark.parametrize("column", COLUMNS)
def test_every_run_column_is_documented(column):
    assert column in _table_names(_text("results.md")), f"{column} has no row in docs/results.md"


@pytest.mark.parametrize("column", EPISODE_COLUMNS)
def test_every_episode_column_is_documented(column):
    assert column in _table_names(_text("results.md")), f"{column} has no row in docs/results.md"


@pytest.mark.parametrize("column", EPISODE_SUMMARY_COLUMNS)
def test_every_episode_summary_column_is_documented(column):
    section = _text("results.md").split("## Episode summaries", 1)[1]
    assert f"`{column}`" in section, f"{column} is not in the episode summary section of docs/results.md"


def test_results_doc_has_no_column_the_tables_lack():
    documented = {name for name in _table_names(_text("results.md")) if "." not in name and "/" not in name}
    files = {"runs.jsonl", "meta.json", "runs.parquet, runs.csv", "paths.parquet", "summary.md",
             "summary_by_query.md", "figures/", "claims.md", "arena.db", "runs", "checker", "success", "valid",
             "valid n"}
    assert documented - set(COLUMNS) - set(EPISODE_COLUMNS) - set(EPISODE_SUMMARY_COLUMNS) - files == set()


def test_every_preset_is_documented():
    names = _table_names(_text("planners.md"))
    assert set(available_presets()) <= names


def test_every_problem_field_is_documented():
    from fluidbench.world import problem

    names = _table_names(_text("problems.md"))
    motion = sorted({name for allowed, _ in problem._MOTION_FIELDS.values() for name in allowed})
    for fields in (problem._TOP_FIELDS, problem._ARM_FIELDS, problem._BOUNDS_FIELDS, problem._WALL_FIELDS,
                   problem._BOX_FIELDS, problem._QUERY_FIELDS, problem._RANDOM_FIELDS, problem._DYNAMICS_FIELDS,
                   motion):
        for field in fields:
            assert field in names or f"[{field}]" in names or f"[[{field}]]" in names, field


def test_the_worked_example_loads_as_documented():
    problem = load_problem(EXAMPLE)
    assert problem.name == "docs-example" and problem.family == "examples" and problem.dof == 3
    wall, box = problem.obstacles
    assert isinstance(wall, Wall) and wall.offset == pytest.approx(2.2)
    assert isinstance(box, Box) and box.size == (0.4, 0.6) and box.yaw == 0.2
    names = [q.name for q in problem.queries]
    assert names == ["up", "fold_left", "random-000", "random-001", "random-002", "random-003", "random-004"]
    assert problem.query("up").solvable is True and problem.query("fold_left").solvable is None
    # size is the FULL side length: a tip 0.15 m from the centre along the box's x axis is inside (half side 0.2 m),
    # one at 0.25 m is outside (it would be inside if size were half lengths)
    axis = np.array([np.cos(box.yaw), np.sin(box.yaw)])
    assert not problem.scene.is_valid(_tip_at(np.array(box.center) + 0.15 * axis))
    assert problem.scene.is_valid(_tip_at(np.array(box.center) + 0.25 * axis))


def _tip_at(point: np.ndarray) -> np.ndarray:
    """A configuration of the 1 m 3R arm with its tip at point: (phi - a, phi, phi + a), 1 + 2 cos a = |point|."""
    phi = float(np.arctan2(point[1], point[0]))
    a = float(np.arccos((np.hypot(*point) - 1.0) / 2.0))
    return np.array([phi - a, phi, phi + a])


def test_the_documented_toml_is_the_example_file():
    text = _text("problems.md")
    block = text.split("## A worked example", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    file_lines = [line for line in EXAMPLE.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    assert block.strip().splitlines() == file_lines
    assert tomllib.loads(block)["name"] == "docs-example"


def test_the_worked_example_plans(capsys):
    from fluidbench.cli import main

    assert main(["plan", str(EXAMPLE), "--planner", "rrtconnect", "--budget", "5"]) == 0
    out = capsys.readouterr().out
    assert "docs-example / up / rrtconnect" in out and "EXACT_SOLUTION" in out


def _links(path: Path) -> list[str]:
    return re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("doc", ["README.md", *sorted(f"docs/{p.name}" for p in DOCS.glob("*.md"))])
def test_links_stay_in_the_repository(doc):
    path = ROOT / doc
    text = path.read_text(encoding="utf-8")
    assert "../shared" not in text and "DESIGN.md" not in text
    for link in _links(path):
        if re.match(r"[a-z]+://", link):
            continue
        target = (path.parent / link).resolve()
        assert target.is_relative_to(ROOT) and target.exists(), f"{doc}: broken link {link}"


def _subcommands(parser) -> dict[str, object]:
    """'run' -> its parser, 'problems generate' -> its parser, ... for every leaf subcommand."""
    import argparse

    out: dict[str, object] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                nested = _subcommands(sub)
                out.update({f"{name} {k}": v for k, v in nested.items()} if nested else {name: sub})
    return out


def test_every_subcommand_and_flag_is_in_the_cli_doc():
    from fluidbench.cli import build_parser

    text = _text("cli.md")
    sections = {m.group(1): m.end() for m in re.finditer(r"^## `fluidbench ([a-z -]+)`$", text, flags=re.MULTILINE)}
    commands = _subcommands(build_parser())
    assert set(commands) <= set(sections), set(commands) - set(sections)
    ends = sorted(sections.values()) + [len(text)]
    for name, sub in commands.items():
        start = sections[name]
        section = text[start:next(e for e in ends if e > start)]
        for action in sub._actions:
            if action.dest == "help":
                continue
            for flag in action.option_strings or [action.dest.upper()]:
                assert f"`{flag}" in section, f"fluidbench {name}: {flag} is not in its section of docs/cli.md"


def test_the_rule_texts_in_the_docs_are_the_codes():
    """docs/cli.md's rules block is `fluidbench claims --rules`; docs/results.md's statistics rules are stats'."""
    from fluidbench.analysis import stats
    from fluidbench.analysis.claims import rules_markdown

    block = _text("cli.md").split("<!-- claims-rules:begin", 1)[1].split("-->", 1)[1]
    assert block.split("<!-- claims-rules:end -->", 1)[0].strip() == rules_markdown()
    rules = dict(re.findall(r"<!-- rule:([a-z ]+) -->(.*?)<!-- /rule -->", _text("results.md")))
    assert rules == {"times": stats.VALID_TIME_RULE, "time to valid": stats.CENSORED_RULE}


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading: lower case, punctuation but '-' and '_' dropped, spaces to '-'."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.DOTALL)
    return {_slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, flags=re.MULTILINE)}


def test_the_slug_rule_on_known_headings():
    assert _slug("`fluidbench claims`") == "fluidbench-claims"
    assert _slug("Moving obstacles: `[obstacles.motion]`") == "moving-obstacles-obstaclesmotion"
    assert _slug("Episode summaries (`fluidbench report` on a dynamic folder)") == \
        "episode-summaries-fluidbench-report-on-a-dynamic-folder"


@pytest.mark.parametrize("doc", ["README.md", *sorted(f"docs/{p.name}" for p in DOCS.glob("*.md"))])
def test_every_anchor_link_names_a_heading(doc):
    path = ROOT / doc
    for target, anchor in re.findall(r"\]\(([^)#\s]*)#([^)\s]+)\)", path.read_text(encoding="utf-8")):
        page = (path.parent / target).resolve() if target else path
        if page.suffix == ".md":
            assert anchor in _anchors(page), f"{doc}: link to {target or doc}#{anchor}: no such heading"


GENERATED = re.compile(r"<!-- ([\w-]+):begin \(generated: fluidbench (report [^;]*?); [^>]*-->\n(.*?)\n<!-- \1:end -->",
                       flags=re.DOTALL)
"""A table in README.md or docs/ printed by a side-effect-free `fluidbench report` command named in its marker."""


def _generated_blocks() -> list[tuple[str, str, str]]:
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return [(page.name, m.group(2), m.group(3)) for page in pages for m in GENERATED.finditer(page.read_text("utf-8"))]


def test_the_tier_and_links_tables_are_generated():
    assert {(page, command) for page, command, _ in _generated_blocks()} >= {
        ("README.md", "report results/families --format tiers"), ("README.md", "report results/dof --format links"),
        ("findings.md", "report results/families --format tiers --by family")}


@pytest.mark.parametrize("page, command, block", _generated_blocks(), ids=lambda v: str(v)[:60])
def test_a_generated_block_is_what_its_command_prints(page, command, block, capsys, monkeypatch):
    from fluidbench.cli import main

    monkeypatch.chdir(ROOT)
    assert main(command.split()) == 0
    assert capsys.readouterr().out.rstrip("\n") == block, f"{page}: regenerate with `fluidbench {command}`"
